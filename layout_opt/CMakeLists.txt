# NLopt is private: its exceptions never cross this library's boundary.
wirepose_add_library(layout_opt
  DEPS wirepose::estimator wirepose::simulator
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${NLOPT_CXX_LIBRARY})
target_include_directories(layout_opt PRIVATE ${NLOPT_CXX_INCLUDE_DIR})
