// Helpers of the calibration tests that read a GeometricCalibrationResult.
#ifndef WIREPOSE_TESTS_CALIBRATION_CALIBRATION_RESULT_H_
#define WIREPOSE_TESTS_CALIBRATION_CALIBRATION_RESULT_H_

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "calibration/geometric_calibration.h"

namespace wirepose {
namespace testing_util {

// The parameter of that name ("T3.zero_length"), or null and a test failure.
inline const CalibratedParameter* FindParameter(const GeometricCalibrationResult& r,
                                                const std::string& name) {
  for (const CalibratedParameter& p : r.parameters)
    if (p.name == name) return &p;
  ADD_FAILURE() << "no parameter " << name;
  return nullptr;
}

// Options solving `list`, without the std-dev limit (to compare, not refuse).
inline GeometricCalibrationOptions SolveWithoutLimit(const std::string& list) {
  GeometricCalibrationOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(list, &o.solve).ok());
  o.max_std_dev_sigmas = std::numeric_limits<double>::infinity();
  return o;
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_CALIBRATION_CALIBRATION_RESULT_H_
