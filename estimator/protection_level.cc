#include "estimator/protection_level.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/pose2.h"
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
  chi2_.assign(n_max + 1, std::numeric_limits<double>::quiet_NaN());
  for (int dof = 1; dof <= n_max; ++dof)
    chi2_[dof] = ChiSquareUpperQuantile(false_alarm_probability, dof);
  // With dual-fault pairs: up to N + 1 + N (N - 1) / 2 hypotheses.
  const int h_max = n_max + 1 + n_max * (n_max - 1) / 2;
  k_md_h_.assign(h_max + 1, std::numeric_limits<double>::quiet_NaN());
  k_md1_h_.assign(h_max + 1, std::numeric_limits<double>::quiet_NaN());
  for (int h = 1; h <= h_max; ++h) {
    k_md_h_[h] = std::sqrt(-2.0 * std::log(integrity_risk / h));
    k_md1_h_[h] = NormalUpperQuantile(integrity_risk / (2.0 * h));
  }
}

double ProtectionLevel::KMd(int n, int hypotheses) const {
  return hypotheses > 0 && hypotheses < static_cast<int>(k_md_h_.size()) ? k_md_h_[hypotheses]
                                                                         : k_md_[n];
}

double ProtectionLevel::KMd1(int n, int hypotheses) const {
  return hypotheses > 0 && hypotheses < static_cast<int>(k_md1_h_.size()) ? k_md1_h_[hypotheses]
                                                                          : k_md1_[n];
}

namespace {

// min over c with c^T G c <= R^2 of |d - U c|^2 in the metric W (U: 3 x 2,
// G >= 0 symmetric 2 x 2): the unconstrained minimum if it is inside, else
// the boundary point where (U^T W U + mu G) c = U^T W d (mu >= 0 found by
// bisection on c^T G c = R^2, which decreases with mu). Directions where G is
// 0 are unconstrained.
double EllipseMinimum(const Eigen::Vector3d& d, const Eigen::Matrix<double, 3, 2>& U,
                      const Eigen::Matrix2d& G, double R2, const Eigen::Matrix3d& W) {
  const Eigen::Matrix2d H = U.transpose() * W * U;
  const Eigen::Vector2d g = U.transpose() * W * d;
  auto value = [&](const Eigen::Vector2d& c) {
    const Eigen::Vector3d r = d - U * c;
    return r.dot(W * r);
  };
  auto solve = [&](double mu) -> Eigen::Vector2d {
    const Eigen::Matrix2d K = H + mu * G;
    const double det = K.determinant();
    if (!(std::abs(det) > 1e-300)) return Eigen::Vector2d::Zero();
    Eigen::Matrix2d inv;
    inv << K(1, 1), -K(0, 1), -K(1, 0), K(0, 0);
    return inv * g / det;
  };
  const double scale = std::max(1e-300, H.trace());
  Eigen::Vector2d c = solve(1e-12 * scale);  // a tiny ridge: H may be singular
  if (c.dot(G * c) <= R2) return value(c);
  double lo = 0.0, hi = scale;
  for (int it = 0; it < 60 && solve(hi).dot(G * solve(hi)) > R2; ++it) hi *= 10.0;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (solve(mid).dot(G * solve(mid)) > R2) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return value(solve(hi));
}

}  // namespace

ProtectionLevel::DualFaultBound ProtectionLevel::ComputeDualFault(
    const Eigen::MatrixXd& A_rows, const Eigen::VectorXd& e, const std::vector<uint8_t>& candidates,
    const std::vector<uint8_t>& used, const Eigen::Matrix3d& P0, int hypotheses,
    const PredictionCheck* prediction) const {
  DualFaultBound b;
  const int n_all = static_cast<int>(candidates.size());
  int n = 0;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  double ee = 0.0;
  for (int i = 0; i < n_all; ++i) {
    if (!candidates[i]) continue;
    ++n;
    const Eigen::Vector3d a = A_rows.row(i).transpose();
    I += a * a.transpose();
    g += a * e[i];
    ee += e[i] * e[i];
  }
  if (n < 5) return b;
  const double k_md = KMd(n, hypotheses), k_md1 = KMd1(n, hypotheses);
  for (int j = 0; j < n_all; ++j) {
    if (!candidates[j]) continue;
    const Eigen::Vector3d aj = A_rows.row(j).transpose();
    for (int k = j + 1; k < n_all; ++k) {
      if (!candidates[k]) continue;
      ++b.pairs;
      const Eigen::Vector3d ak = A_rows.row(k).transpose();
      const Eigen::Matrix3d I_F = I - aj * aj.transpose() - ak * ak.transpose();
      const Eigen::Vector3d g_F = g - aj * e[j] - ak * e[k];
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I_F);
      const Eigen::Vector3d ev = es.eigenvalues();
      if (!(ev.minCoeff() > 1e-12 * std::max(1.0, ev.maxCoeff()))) {
        ++b.unbounded_pairs;  // the rest does not fix the pose: the layout cannot bound it
        continue;
      }
      const Eigen::Matrix3d P_F =
          es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
      const Eigen::Vector3d delta = P_F * g_F;
      // The rest's own chi-square (linearised): sum e^2 - g^T I^-1 g.
      const int dof = n - 2 - 3;
      if (dof >= 1 && dof < static_cast<int>(chi2_.size())) {
        const double chi2 = ee - e[j] * e[j] - e[k] * e[k] - g_F.dot(delta);
        if (chi2 > chi2_[dof]) {  // rejected: the rest is not fault-free
          ++b.ruled_out;
          continue;
        }
      }
      if (prediction != nullptr) {
        // What a fault on j and k could have fed into a track that followed
        // the fit with both in (as if used): a bias c on them moves it by
        // U c (U = P' [a_j a_k]) and the tests miss it while its parity
        // c^T G c (G = the parity projector on j, k) stays within
        // (detection)^2; combinations the parity cannot see (two faults that
        // conspire) are unbounded.
        Eigen::Matrix3d I_u = Eigen::Matrix3d::Zero();
        for (int i = 0; i < n_all; ++i) {
          if (!(used[i] || i == j || i == k)) continue;
          const Eigen::Vector3d a = A_rows.row(i).transpose();
          I_u += a * a.transpose();
        }
        const Eigen::Matrix3d P_u = I_u.inverse();
        Eigen::Matrix<double, 3, 2> U;
        U.col(0) = P_u * aj;
        U.col(1) = P_u * ak;
        Eigen::Matrix2d G;
        G(0, 0) = 1.0 - aj.dot(U.col(0));
        G(1, 1) = 1.0 - ak.dot(U.col(1));
        G(0, 1) = G(1, 0) = -aj.dot(U.col(1));
        Eigen::Vector3d d = delta - prediction->offset;
        d[2] = WrapAngle(d[2]);
        const Eigen::Matrix3d W = (P_F + prediction->covariance).inverse();
        const double R2 = prediction->detection * prediction->detection;
        if (EllipseMinimum(d, U, G, R2, W) > prediction->threshold) {
          ++b.ruled_out;
          continue;  // the truth cannot be where this pair's rest puts it
        }
      }
      b.hpl = std::max(b.hpl, delta.head<2>().norm() + k_md * MaxPositionSigma(P_F));
      b.heading_pl_rad = std::max(b.heading_pl_rad,
                                  std::abs(delta[2]) + k_md1 * std::sqrt(std::max(0.0, P_F(2, 2))));
    }
  }
  return b;
}

ProtectionLevelResult ProtectionLevel::Compute(const Eigen::MatrixXd& A_rows,
                                               const std::vector<uint8_t>& used,
                                               const Eigen::Matrix3d& P0, const Eigen::VectorXd& e,
                                               bool fault_already_excluded, int hypotheses) const {
  ProtectionLevelResult r;
  int n = 0;
  for (size_t i = 0; i < used.size(); ++i) n += used[i] ? 1 : 0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (n < 3 || n >= static_cast<int>(k_md_.size())) {
    r.hpl = kInf;
    r.heading_pl_rad = kInf;
    return r;
  }
  const double k_md = KMd(n, hypotheses), k_fa = k_fa_[n], k_md1 = KMd1(n, hypotheses);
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
