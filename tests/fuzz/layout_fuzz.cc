// libFuzzer target: ParseLayoutJson, LayoutToJson and the estimator on any
// layout it accepts (properties in tests/fuzz/fuzz_bodies.h; docs/FUZZING.md).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/fuzz/fuzz_bodies.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string problem = wirepose::fuzz::FuzzLayout(text);
  if (!problem.empty()) {
    std::fprintf(stderr, "layout_fuzz: property violated: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
