wirepose_add_library(calibration
  DEPS wirepose::estimator wirepose::io Ceres::ceres
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
