# The Python binding: the extension wirepose._wirepose (module.cc, tools.cc)
# and the pure-Python package around it, assembled in build/python/wirepose/ so
# that PYTHONPATH=build/python python3 -c "import wirepose" works, and installed
# where the interpreter finds packages (WIREPOSE_PYTHON_INSTALL_DIR). The
# top-level CMakeLists.txt has already found pybind11 and a Python with NumPy
# (Python_EXECUTABLE).
set(WIREPOSE_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/wirepose)

pybind11_add_module(wirepose_python MODULE module.cc tools.cc)
target_link_libraries(wirepose_python PRIVATE wirepose::io wirepose::simulator
                      wirepose::calibration wirepose::layout_opt)
target_include_directories(wirepose_python PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(wirepose_python PROPERTIES
  OUTPUT_NAME _wirepose
  LIBRARY_OUTPUT_DIRECTORY ${WIREPOSE_PYTHON_PACKAGE_DIR})

# The pure-Python files, copied at configure time (an edit re-runs CMake).
set(WIREPOSE_PYTHON_FILES __init__.py __init__.pyi _wirepose.pyi py.typed)
foreach(f ${WIREPOSE_PYTHON_FILES})
  configure_file(wirepose/${f} ${WIREPOSE_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
endforeach()

# Install: WIREPOSE_PYTHON_INSTALL_DIR, relative to the prefix, is the
# interpreter's platlib relative to its base (sysconfig). Debian's default
# scheme puts /usr/local/lib/python3.X/dist-packages there: the same relative
# path under any prefix, so --prefix /usr/local (the default) and --prefix
# /usr both land on Debian's sys.path.
if(NOT DEFINED WIREPOSE_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
      "import os, sysconfig; p = os.path.relpath(sysconfig.get_path('platlib'), sysconfig.get_config_var('platbase')); print(p[len('local/'):] if p.startswith('local/') else p)"
    OUTPUT_VARIABLE _wirepose_platlib OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0 OR _wirepose_platlib STREQUAL "")
    set(_wirepose_platlib
        lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
  endif()
  set(WIREPOSE_PYTHON_INSTALL_DIR ${_wirepose_platlib} CACHE STRING
      "where cmake --install puts the wirepose Python package (relative: to the prefix)")
endif()
message(STATUS "wirepose Python package: ${Python_EXECUTABLE}, installs into "
               "<prefix>/${WIREPOSE_PYTHON_INSTALL_DIR}/wirepose")
install(TARGETS wirepose_python LIBRARY DESTINATION ${WIREPOSE_PYTHON_INSTALL_DIR}/wirepose)
foreach(f ${WIREPOSE_PYTHON_FILES})
  install(FILES wirepose/${f} DESTINATION ${WIREPOSE_PYTHON_INSTALL_DIR}/wirepose)
endforeach()
