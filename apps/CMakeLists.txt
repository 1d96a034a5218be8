# One .cc per binary: flags, logging, a library call, a report.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
foreach(src ${app_sources})
  get_filename_component(app ${src} NAME_WE)
  add_executable(${app} ${src})
  target_link_libraries(${app} PRIVATE wirepose::estimator wirepose::io wirepose::simulator
                        wirepose::realdata wirepose::calibration wirepose::layout_opt wirepose::field
                        gflags glog::glog)
  install(TARGETS ${app} EXPORT wireposeTargets
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
