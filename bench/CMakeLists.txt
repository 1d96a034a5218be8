# Every bench/<name>_bench.cc is one Google Benchmark binary (bin/<name>_bench).
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE wirepose::estimator wirepose::io wirepose::simulator
                        wirepose::realdata wirepose::calibration wirepose::layout_opt benchmark::benchmark gflags glog::glog)
  target_compile_definitions(${name} PRIVATE WIREPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# Report generators that are plain programs (bench/<name>_report.cc).
file(GLOB report_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_report.cc)
foreach(src ${report_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE wirepose::estimator wirepose::io wirepose::simulator
                        wirepose::realdata wirepose::calibration wirepose::layout_opt wirepose::field
                        ${WIREPOSE_MODBUS_LIBRARY} ${WIREPOSE_MOSQUITTO_LIBRARY} gflags glog::glog)
  target_compile_definitions(${name} PRIVATE WIREPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
