# libFuzzer targets for the input parsers (docs/FUZZING.md). Configured only
# with -DWIREPOSE_BUILD_FUZZERS=ON and clang:
#   CXX=clang++ cmake -S . -B build-fuzz -DWIREPOSE_BUILD_FUZZERS=ON
#   cmake --build build-fuzz --target layout_fuzz readings_fuzz
# Every tests/fuzz/<name>_fuzz.cc is one fuzzer binary <build>/bin/<name>_fuzz.
# The wirepose libraries are instrumented too (coverage and sanitizers), so
# the fuzzers see into the parsers and the estimator they drive.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "WIREPOSE_BUILD_FUZZERS needs clang (CXX=clang++); fuzzers not built")
  return()
endif()

set(WIREPOSE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
foreach(lib estimator calibration layout_opt)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE ${WIREPOSE_SANITIZE_FLAGS} -fsanitize=fuzzer-no-link)
    target_link_options(${lib} INTERFACE -fsanitize=address,undefined)
  endif()
endforeach()

file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${WIREPOSE_SANITIZE_FLAGS} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE wirepose::estimator wirepose::io)
  target_compile_definitions(${name} PRIVATE
    WIREPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
