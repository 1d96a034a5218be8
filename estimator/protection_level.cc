#include "estimator/protection_level.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/statistics.h"

namespace wirepose {

double MaxPositionSigma(const Eigen::Matrix3d& P) {
  // Largest eigenvalue of [[a, b], [b, c]] in closed form.
  const double a = P(0, 0), b = 0.5 * (P(0, 1) + P(1, 0)), c = P(1, 1);
  const double lmax = 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  return std::sqrt(std::max(0.0, lmax));
}

ProtectionLevel::ProtectionLevel(double false_alarm_probability, double integrity_risk,
                                 int max_transducers) {
  const int n_max = std::max(3, max_transducers);
  k_fa_.assign(n_max + 1, std::numeric_limits<double>::quiet_NaN());
  k_md_.assign(n_max + 1, std::numeric_limits<double>::quiet_NaN());
  k_md1_.assign(n_max + 1, std::numeric_limits<double>::quiet_NaN());
  for (int n = 1; n <= n_max; ++n) {
    k_fa_[n] = NormalUpperQuantile(false_alarm_probability / (2.0 * n));
    k_md_[n] = std::sqrt(-2.0 * std::log(integrity_risk / (n + 1.0)));
    k_md1_[n] = NormalUpperQuantile(integrity_risk / (2.0 * (n + 1.0)));
  }
}

ProtectionLevelResult ProtectionLevel::Compute(const Eigen::MatrixXd& A_rows,
                                               const std::vector<uint8_t>& used,
                                               const Eigen::Matrix3d& P0, const Eigen::VectorXd& e,
                                               bool fault_already_excluded) const {
  ProtectionLevelResult r;
  int n = 0;
  for (size_t i = 0; i < used.size(); ++i) n += used[i] ? 1 : 0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (n < 3 || n >= static_cast<int>(k_md_.size())) {
    r.hpl = kInf;
    r.heading_pl_rad = kInf;
    return r;
  }
  const double k_md = k_md_[n], k_fa = k_fa_[n], k_md1 = k_md1_[n];
  const double sigma0 = MaxPositionSigma(P0);
  const double sigma0_h = std::sqrt(std::max(0.0, P0(2, 2)));
  if (n == 3) {
    r.hpl = fault_already_excluded ? k_md * sigma0 : kInf;
    r.heading_pl_rad = fault_already_excluded ? k_md1 * sigma0_h : kInf;
    return r;
  }
  double hpl = k_md * sigma0;
  double heading_pl = k_md1 * sigma0_h;
  for (int i = 0; i < static_cast<int>(used.size()); ++i) {
    if (!used[i]) continue;
    const Eigen::Vector3d a = A_rows.row(i).transpose();
    const Eigen::Vector3d Pa = P0 * a;
    const double redundancy = 1.0 - a.dot(Pa);
    if (!(redundancy > 1e-9)) {
      r.hpl = kInf;
      r.heading_pl_rad = kInf;
      return r;
    }
    // Sherman-Morrison: P_i = (I0 - a a^T)^-1 = P0 + P0 a a^T P0 / (1 - a^T P0 a).
    const Eigen::Matrix3d dP = Pa * Pa.transpose() / redundancy;  // P_i - P0
    const Eigen::Matrix3d Pi = P0 + dP;
    const Eigen::Vector3d delta = -(Pi * a) * e[i];
    const double sigma_ss = MaxPositionSigma(dP);
    const double T = k_fa * sigma_ss;
    const double sep = delta.head<2>().norm();
    const double ratio = T > 0 ? sep / T : 0.0;
    if (ratio > r.worst_ratio) {
      r.worst_ratio = ratio;
      r.worst = i;
    }
    if (sep > T) r.separation_alarm = true;
    // Heading: the bound below holds only if this test passes too.
    const double T_h = k_fa * std::sqrt(std::max(0.0, dP(2, 2)));
    if (std::abs(delta[2]) > T_h) r.separation_alarm = true;
    hpl = std::max(hpl, T + k_md * MaxPositionSigma(Pi));
    heading_pl = std::max(heading_pl, T_h + k_md1 * std::sqrt(std::max(0.0, Pi(2, 2))));
  }
  r.hpl = hpl;
  r.heading_pl_rad = heading_pl;
  return r;
}

}  // namespace wirepose
