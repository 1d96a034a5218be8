# A user's project: finds an installed wirepose and links its targets.
cmake_minimum_required(VERSION 3.16)
project(wirepose_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(wirepose REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE wirepose::estimator wirepose::calibration
                      wirepose::layout_opt)
