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
                        wirepose::realdata wirepose::calibration wirepose::layout_opt wirepose::field
                        GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json
                        ${WIREPOSE_MODBUS_LIBRARY} ${WIREPOSE_MOSQUITTO_LIBRARY})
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

# The Python binding's tests (tests/python/test_*.py, pytest), one CTest test
# per file, run by the binding's interpreter against build/python.
if(WIREPOSE_BUILD_PYTHON)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest"
                  RESULT_VARIABLE _pytest_rc OUTPUT_QUIET ERROR_QUIET)
  if(_pytest_rc EQUAL 0)
    file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
    foreach(src ${python_tests})
      get_filename_component(name ${src} NAME_WE)
      # Each file its own --basetemp: pytest numbers its temporary
      # directories per user and removes the older ones, so sessions run
      # side by side (ctest -j) can delete each other's tmp_path.
      add_test(NAME python.${name}
               COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                       --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest_${name} ${src})
      set_tests_properties(python.${name} PROPERTIES ENVIRONMENT
        "PYTHONPATH=${CMAKE_BINARY_DIR}/python;WIREPOSE_BIN_DIR=${CMAKE_RUNTIME_OUTPUT_DIRECTORY};WIREPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
    endforeach()
  else()
    message(STATUS "pytest not found for ${Python_EXECUTABLE}: tests/python not run")
  endif()
endif()
