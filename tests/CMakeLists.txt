# Every tests/<module>/<unit>_test.cc is one GoogleTest binary; its tests are
# registered with CTest one by one.
find_package(GTest REQUIRED)
include(GoogleTest)

function(wirepose_add_test src)
  get_filename_component(name ${src} NAME_WE)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(module ${dir} NAME)
  set(target ${module}_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE wirepose::estimator wirepose::io wirepose::simulator
                        wirepose::realdata wirepose::calibration wirepose::layout_opt GTest::gtest GTest::gtest_main
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(${target} PRIVATE
    WIREPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    WIREPOSE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                       DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*_test.cc)
foreach(src ${test_sources})
  wirepose_add_test(${src})
endforeach()

# Shell-level tests of the apps and scripts: tests/<module>/<name>_test.sh,
# run with the build's bin directory as $1 and the source root as $2.
file(GLOB script_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*_test.sh)
foreach(src ${script_tests})
  get_filename_component(name ${src} NAME_WE)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(module ${dir} NAME)
  add_test(NAME ${module}.${name} COMMAND bash ${src}
           ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR})
endforeach()

if(WIREPOSE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
