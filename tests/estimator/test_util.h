// Helpers shared by the tests: paths into the source tree and small layouts.
#ifndef WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_
#define WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_

#include <string>

#include "estimator/layout.h"

namespace wirepose {
namespace testing_util {

inline std::string SourcePath(const std::string& relative) {
  return std::string(WIREPOSE_SOURCE_DIR) + "/" + relative;
}

inline Layout NominalLayout() {
  Layout layout;
  Status s = LoadLayout(SourcePath("data/layouts/ic9254_nominal.json"), &layout);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return layout;
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_
