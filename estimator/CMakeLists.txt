wirepose_add_library(estimator
  DEPS wirepose::common Eigen3::Eigen Ceres::ceres
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
