#include "estimator/covariance_model.h"

#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "estimator/cable_model.h"

namespace wirepose {

PoseCovarianceResult PoseCovarianceFromJacobian(const Eigen::MatrixXd& J,
                                                const Eigen::VectorXd& sigma) {
  PoseCovarianceResult r;
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (int i = 0; i < J.rows(); ++i) {
    const Eigen::RowVector3d row = J.row(i) / sigma[i];
    info += row.transpose() * row;
  }
  r.information = info;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(info);
  const Eigen::Vector3d ev = es.eigenvalues();
  const double max_ev = ev.maxCoeff();
  if (!(ev.minCoeff() > 1e-12 * std::max(1.0, max_ev)) || !std::isfinite(max_ev)) {
    r.condition_number = std::numeric_limits<double>::infinity();
    return r;
  }
  r.condition_number = max_ev / ev.minCoeff();
  r.covariance = es.eigenvectors() * ev.cwiseInverse().asDiagonal() *
                 es.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es2(r.covariance.topLeftCorner<2, 2>());
  r.position_bound_2sigma = 2.0 * std::sqrt(std::max(0.0, es2.eigenvalues().maxCoeff()));
  r.heading_bound_2sigma_rad = 2.0 * std::sqrt(std::max(0.0, r.covariance(2, 2)));
  r.ok = true;
  return r;
}

PoseCovarianceResult PoseCovariance(const Layout& layout, const Pose2& pose,
                                    const std::vector<bool>* used, double sigma_scale) {
  Eigen::VectorXd readings;
  Eigen::MatrixXd J_all;
  PredictReadings(layout, pose, &readings, &J_all);
  int m = 0;
  for (int i = 0; i < layout.num_transducers(); ++i)
    if (used == nullptr || (*used)[i]) ++m;
  Eigen::MatrixXd J(m, 3);
  Eigen::VectorXd sigma(m);
  int k = 0;
  for (int i = 0; i < layout.num_transducers(); ++i) {
    if (used != nullptr && !(*used)[i]) continue;
    J.row(k) = J_all.row(i);
    sigma[k] = layout.transducers[i].sigma * sigma_scale;
    ++k;
  }
  return PoseCovarianceFromJacobian(J, sigma);
}

}  // namespace wirepose
