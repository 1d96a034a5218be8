#include "estimator/internal/exclusion_monitor.h"

#include <algorithm>
#include <cmath>

#include "estimator/internal/message.h"

namespace wirepose {
namespace internal {

ExclusionMonitor::ExclusionMonitor(const Layout& layout)
    : layout_(layout), n_(layout.num_transducers()) {
  watched_.assign(n_, 0);
  since_t_.assign(n_, 0.0);
  residual0_.assign(n_, 0.0);
  residual_var0_.assign(n_, 0.0);
  reading0_.assign(n_, 0.0);
}

void ExclusionMonitor::Clear() {
  std::fill(watched_.begin(), watched_.end(), 0);
  num_watched_ = 0;
  reopened_ = false;
  reopened_cable_ = -1;
}

void ExclusionMonitor::Start(double t, const Eigen::VectorXd& readings, const CableFit& fit,
                             const std::vector<uint8_t>& isolated) {
  for (int i = 0; i < n_; ++i) {
    if (!isolated[i] || !std::isfinite(readings[i]) || watched_[i]) continue;
    const double sigma = layout_.transducers[i].sigma;
    const Eigen::Vector3d a = fit.lin.A.row(i).transpose();
    watched_[i] = 1;
    ++num_watched_;
    since_t_[i] = t;
    residual0_[i] = readings[i] - fit.lin.predicted[i];
    residual_var0_[i] = sigma * sigma * (1.0 + a.dot(fit.covariance * a));
    reading0_[i] = readings[i];
  }
}

bool ExclusionMonitor::Explained(double t, const Eigen::VectorXd& readings, const CableFit& fit,
                                 const std::vector<uint8_t>& used, double w_threshold,
                                 std::string* message) {
  for (int i = 0; i < n_ && !reopened_; ++i) {
    if (!watched_[i]) continue;
    if (used[i]) {  // readmitted: nothing to explain
      watched_[i] = 0;
      --num_watched_;
      continue;
    }
    if (!std::isfinite(readings[i])) continue;  // no reading: nothing to compare
    const double sigma = layout_.transducers[i].sigma;
    const Eigen::Vector3d a = fit.lin.A.row(i).transpose();
    const double residual = readings[i] - fit.lin.predicted[i];
    const double var = sigma * sigma * (1.0 + a.dot(fit.covariance * a));
    const bool constant_error =
        std::abs(residual - residual0_[i]) <= w_threshold * std::sqrt(var + residual_var0_[i]);
    const bool frozen =
        std::abs(readings[i] - reading0_[i]) <= w_threshold * std::sqrt(2.0) * sigma;
    if (constant_error || frozen) continue;
    reopened_ = true;
    reopened_cable_ = i;
    reopened_t_ = t;
  }
  if (!reopened_) return true;
  const int i = reopened_cable_;
  FormatMessage(message,
                "%s, left out since %.1f s with three cables remaining, changed in a way its "
                "exclusion does not explain (since %.1f s; residual now %.3g %s): the "
                "three-cable pose cannot be verified",
                layout_.transducers[i].id.c_str(), since_t_[i], reopened_t_,
                readings[i] - fit.lin.predicted[i], LengthUnitName(layout_.units));
  return false;
}

}  // namespace internal
}  // namespace wirepose
