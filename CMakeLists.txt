# wirepose: pose of a machine from the lengths of cables tied to it.
cmake_minimum_required(VERSION 3.16)
project(wirepose VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(WIREPOSE_BUILD_TESTS "Build the tests" ON)
option(WIREPOSE_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
option(WIREPOSE_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(WIREPOSE_BUILD_PYTHON
  "Build the Python binding (pybind11, Python 3 with NumPy; off with a message when missing)" ON)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(gflags REQUIRED)
find_package(glog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Debian ships two NLoptConfig.cmake files (C and C++ API) under the same
# package name; the C++ API library is found directly instead.
find_path(NLOPT_CXX_INCLUDE_DIR nlopt.hpp REQUIRED)
find_library(NLOPT_CXX_LIBRARY nlopt_cxx REQUIRED)

add_compile_options(-Wall -Wextra)

# wirepose_add_library(<name> [DEPS ...]): one library per module folder, all
# sources of the folder (and of its internal/ subfolder), alias wirepose::<name>.
function(wirepose_add_library name)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
       ${CMAKE_CURRENT_SOURCE_DIR}/internal/*.cc)
  if(NOT srcs)  # a module that has only headers so far
    set(srcs ${PROJECT_SOURCE_DIR}/common/internal/empty_module.cc)
  endif()
  add_library(${name} ${srcs})
  add_library(wirepose::${name} ALIAS ${name})
  set_target_properties(${name} PROPERTIES OUTPUT_NAME wirepose_${name}
                                           EXPORT_NAME ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/wirepose>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  install(TARGETS ${name} EXPORT wireposeTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/wirepose/${name}
          FILES_MATCHING PATTERN "*.h" PATTERN "internal" EXCLUDE)
endfunction()

add_subdirectory(common)
add_subdirectory(estimator)
add_subdirectory(io)
add_subdirectory(simulator)
add_subdirectory(realdata)
add_subdirectory(calibration)
add_subdirectory(layout_opt)
add_subdirectory(field)
add_subdirectory(apps)

# The Python binding (python/, docs/PYTHON.md). Debian's /usr/bin/python3 is
# the one with python3-numpy; a python3 first on PATH (pyenv, a venv) may lack
# NumPy, so it is preferred unless -DPython_EXECUTABLE says otherwise.
if(WIREPOSE_BUILD_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the binding")
  endif()
  find_package(Python 3 COMPONENTS Interpreter Development.Module)
  set(_wirepose_python_missing "")
  if(Python_FOUND)
    execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy"
                    RESULT_VARIABLE _numpy_rc OUTPUT_QUIET ERROR_QUIET)
    if(NOT _numpy_rc EQUAL 0)
      set(_wirepose_python_missing "NumPy for ${Python_EXECUTABLE}")
    endif()
    find_package(pybind11 CONFIG)
    if(NOT pybind11_FOUND)
      set(_wirepose_python_missing "pybind11 (Debian pybind11-dev)")
    endif()
  else()
    set(_wirepose_python_missing "a Python 3 interpreter with its headers (python3-dev)")
  endif()
  if(_wirepose_python_missing STREQUAL "")
    add_subdirectory(python)
  else()
    message(STATUS "Python binding not built: no ${_wirepose_python_missing}")
    set(WIREPOSE_BUILD_PYTHON OFF)
  endif()
endif()

if(WIREPOSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WIREPOSE_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is not built")
  endif()
endif()

# Package export: find_package(wirepose) gives wirepose::estimator, ...
include(CMakePackageConfigHelpers)
install(EXPORT wireposeTargets NAMESPACE wirepose::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirepose)
file(WRITE ${CMAKE_BINARY_DIR}/wireposeConfig.cmake.in [=[
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.3 NO_MODULE)
find_dependency(Ceres)
find_dependency(gflags)
find_dependency(glog)
find_dependency(nlohmann_json 3)
include("${CMAKE_CURRENT_LIST_DIR}/wireposeTargets.cmake")
]=])
configure_package_config_file(${CMAKE_BINARY_DIR}/wireposeConfig.cmake.in
  ${CMAKE_BINARY_DIR}/wireposeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirepose)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/wireposeConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/wireposeConfig.cmake
              ${CMAKE_BINARY_DIR}/wireposeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirepose)
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wirepose)
