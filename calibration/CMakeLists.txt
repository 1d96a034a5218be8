wirepose_add_library(calibration
  DEPS wirepose::estimator wirepose::io wirepose::layout_opt Ceres::ceres
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
