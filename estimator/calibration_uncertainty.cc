#include "estimator/calibration_uncertainty.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/cable_model.h"
#include "estimator/protection_level.h"
#include "estimator/statistics.h"

namespace wirepose {
namespace {

double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

double DistanceOutsideHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  const size_t n = hull.size();
  if (n == 0) return 0.0;
  if (n == 1) return (p - hull[0]).norm();
  if (n == 2) return SegmentDistance(p, hull[0], hull[1]);
  bool inside = true;  // counter-clockwise: left of (or on) every edge
  double d = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d& a = hull[k];
    const Eigen::Vector2d& b = hull[(k + 1) % n];
    const double cross = (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
    if (cross < 0) inside = false;
    d = std::min(d, SegmentDistance(p, a, b));
  }
  return inside ? 0.0 : d;
}

bool OutsideCalibrationRegion(const CalibrationRegion& region, const Pose2& pose,
                              double position_tolerance, double heading_tolerance_deg) {
  if (DistanceOutsideHull(region.hull, pose.Translation()) > position_tolerance) return true;
  const double arc = region.heading_to_deg - region.heading_from_deg;
  if (arc >= 360.0) return false;
  double delta = std::fmod(RadToDeg(pose.heading_rad) - region.heading_from_deg, 360.0);
  if (delta < 0) delta += 360.0;
  // Inside the arc [0, arc], or within the tolerance of either end.
  return !(delta <= arc + heading_tolerance_deg || delta >= 360.0 - heading_tolerance_deg);
}

void ReadingParameterJacobian(const Layout& layout, const Pose2& pose,
                              const std::vector<LayoutParameter>& parameters, Eigen::MatrixXd* B) {
  const int n = layout.num_transducers();
  const int p = static_cast<int>(parameters.size());
  B->resize(n, p);
  B->setZero();
  const double c = std::cos(pose.heading_rad), s = std::sin(pose.heading_rad);
  for (int i = 0; i < n; ++i) {
    const Transducer& t = layout.transducers[i];
    const Eigen::Vector3d& a = layout.anchors[t.anchor].xyz_local;
    const Eigen::Vector3d& b = layout.attachments[t.attachment].xyz_machine;
    const Eigen::Vector3d q(pose.x + c * b.x() - s * b.y(), pose.y + s * b.x() + c * b.y(), b.z());
    const Eigen::Vector3d delta = q - a;
    const double d_geometric = delta.norm();
    if (!(d_geometric > 0)) continue;
    const Eigen::Vector3d u = delta / d_geometric;
    // The bearing bias (cable_model.h) and its derivative along q (a moves
    // it the other way); its terms' own derivatives are cos(2 psi), sin(2 psi).
    // Without a bias, the geometry's alone.
    const Attachment& m = layout.attachments[t.attachment];
    Eigen::Vector3d ub = u;  // dd/dq
    double d = d_geometric;
    if (m.has_bearing_bias()) {
      double jb[3] = {0.0, 0.0, 0.0};
      const double dqx = -s * b.x() - c * b.y(), dqy = c * b.x() - s * b.y();
      d += AddBearingBias(m.bearing_bias, -delta.x(), -delta.y(), c, s, dqx, dqy, jb);
      ub += Eigen::Vector3d(jb[0], jb[1], 0.0);
    }
    // d q / d b = Rz(heading): ub^T Rz.
    const Eigen::Vector3d u_machine(ub.x() * c + ub.y() * s, -ub.x() * s + ub.y() * c, ub.z());
    for (int j = 0; j < p; ++j) {
      const LayoutParameter& q_param = parameters[j];
      double v = 0.0;
      switch (q_param.kind) {
        case LayoutParameter::Kind::kAnchor:
          if (q_param.index == t.anchor) v = -ub[q_param.axis];
          break;
        case LayoutParameter::Kind::kBearingBias:
          // The term's own derivative: cos(2 psi) or sin(2 psi), the bias of
          // a unit term.
          if (q_param.index == t.attachment)
            v = AddBearingBias(
                q_param.axis == 0 ? Eigen::Vector2d(1.0, 0.0) : Eigen::Vector2d(0.0, 1.0),
                -delta.x(), -delta.y(), c, s, 0.0, 0.0, nullptr);
          break;
        case LayoutParameter::Kind::kAttachment:
          if (q_param.index == t.attachment) v = u_machine[q_param.axis];
          break;
        case LayoutParameter::Kind::kZeroLength:
          if (q_param.index == i) v = -1.0;
          break;
        case LayoutParameter::Kind::kScale:
          if (q_param.index == i) v = -(d - t.zero_length) / t.scale;
          break;
        case LayoutParameter::Kind::kTimeOffset:
          break;
      }
      (*B)(i, j) = v / t.scale;
    }
  }
}

CalibrationProtectionTerms CalibrationProtection(const Eigen::Matrix3d& P_cal, int num_used,
                                                 double integrity_risk) {
  CalibrationProtectionTerms terms;
  if (num_used < 1 || !(integrity_risk > 0 && integrity_risk < 1)) return terms;
  // protection_level.h: K_md = sqrt(-2 ln(p / (N + 1))), K1 = Q^-1(p / (2 (N + 1))).
  const double k_md = std::sqrt(-2.0 * std::log(integrity_risk / (num_used + 1.0)));
  const double k1 = NormalUpperQuantile(integrity_risk / (2.0 * (num_used + 1.0)));
  terms.position = k_md * MaxPositionSigma(P_cal);
  terms.heading_rad = k1 * std::sqrt(std::max(0.0, P_cal(2, 2)));
  return terms;
}

CalibrationUncertainty::CalibrationUncertainty(const Layout& layout) : layout_(layout) {
  if (layout.calibration_covariance) {
    const CalibrationCovariance& c = *layout.calibration_covariance;
    for (const std::string& name : c.parameters) {
      LayoutParameter p;
      // ValidateLayout guarantees the names resolve; one that does not is left out.
      if (ParseLayoutParameterName(layout, name, &p)) parameters_.push_back(p);
    }
    if (parameters_.size() == c.parameters.size() &&
        c.matrix.rows() == static_cast<Eigen::Index>(parameters_.size())) {
      covariance_ = c.matrix;
      num_parameters_ = static_cast<int>(parameters_.size());
    } else {
      parameters_.clear();
    }
  }
  has_region_ = layout.calibration_region.has_value();
  const int n = layout.num_transducers();
  B_.resize(n, num_parameters_);
  A_.resize(n, 3);
  G_.resize(3, num_parameters_);
  AtB_.resize(3, num_parameters_);
  GP_.resize(3, num_parameters_);
  C_.setZero(n, n);
  S_.setZero(n, n);
  K_.setZero(n, 3);
  CA_.setZero(n, 3);
  KT_.setZero(3, n);
  power_v_.setZero(n);
  power_w_.setZero(n);
  // The parameters each reading depends on (B's non-zero columns).
  reaches_.assign(n, {});
  for (int j = 0; j < num_parameters_; ++j) {
    const LayoutParameter& q = parameters_[j];
    for (int i = 0; i < n; ++i) {
      const Transducer& t = layout_.transducers[i];
      const bool reaches = (q.kind == LayoutParameter::Kind::kAnchor && q.index == t.anchor) ||
                           ((q.kind == LayoutParameter::Kind::kAttachment ||
                             q.kind == LayoutParameter::Kind::kBearingBias) &&
                            q.index == t.attachment) ||
                           ((q.kind == LayoutParameter::Kind::kZeroLength ||
                             q.kind == LayoutParameter::Kind::kScale) &&
                            q.index == i);
      if (reaches) reaches_[i].push_back(j);
    }
  }
}

bool CalibrationUncertainty::Whitened(const Pose2& pose, const std::vector<uint8_t>& used,
                                      Eigen::Matrix3d* N_inv) {
  const int n = layout_.num_transducers();
  if (static_cast<int>(used.size()) != n) return false;
  // Whitened A and B of the cables used (unused rows zero).
  ReadingParameterJacobian(layout_, pose, parameters_, &B_);
  Eigen::RowVector3d J;
  for (int i = 0; i < n; ++i) {
    const Transducer& t = layout_.transducers[i];
    if (!used[i]) {
      A_.row(i).setZero();
      B_.row(i).setZero();
      continue;
    }
    CableDistance(layout_, i, pose, &J);
    A_.row(i) = J / (t.scale * t.sigma);
    B_.row(i) /= t.sigma;
  }
  const Eigen::Matrix3d N = A_.transpose() * A_;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(N);
  const double max_eig = es.eigenvalues().maxCoeff();
  if (!(max_eig > 0) || !(es.eigenvalues().minCoeff() > 1e-12 * max_eig)) return false;
  *N_inv = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
           es.eigenvectors().transpose();
  return true;
}

bool CalibrationUncertainty::PoseCovariance(const Pose2& pose, const std::vector<uint8_t>& used,
                                            const Eigen::Vector3d* velocity,
                                            Eigen::Matrix3d* covariance, Eigen::MatrixXd* gain) {
  covariance->setZero();
  if (gain != nullptr) gain->setZero(3, num_parameters_);
  Eigen::Matrix3d N_inv;
  if (!Whitened(pose, used, &N_inv)) return false;
  if (num_parameters_ == 0) return true;
  AtB_.noalias() = A_.transpose() * B_;
  G_.noalias() = -N_inv * AtB_;
  for (int j = 0; j < num_parameters_; ++j)
    if (parameters_[j].kind == LayoutParameter::Kind::kTimeOffset)
      G_.col(j) = velocity != nullptr ? *velocity : Eigen::Vector3d::Zero();
  GP_.noalias() = G_ * covariance_;
  covariance->noalias() = GP_ * G_.transpose();
  *covariance = 0.5 * (*covariance + covariance->transpose());
  if (gain != nullptr) *gain = G_;
  return true;
}

double CalibrationUncertainty::ResidualVarianceMax(const Pose2& pose,
                                                   const std::vector<uint8_t>& used,
                                                   Eigen::VectorXd* diagonal) {
  if (diagonal != nullptr) diagonal->setZero();
  if (num_parameters_ == 0) return 0.0;
  Eigen::Matrix3d N_inv;
  if (!Whitened(pose, used, &N_inv)) return 0.0;
  const int n = layout_.num_transducers();
  // C = B_w P_params B_w^T from each reading's few parameters (its anchor,
  // attachment, zero length, scale): B_w is sparse, P_params dense.
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= i; ++j) {
      double c = 0.0;
      if (used[i] && used[j])
        for (int a : reaches_[i])
          for (int b : reaches_[j]) c += B_(i, a) * covariance_(a, b) * B_(j, b);
      C_(i, j) = C_(j, i) = c;
    }
  }
  // S = M C M^T, M = I - A N^-1 A^T: with K = A N^-1 and CA = C A,
  //   S = C - K CA^T - CA K^T + K (A^T CA) K^T.
  K_.noalias() = A_ * N_inv;
  CA_.noalias() = C_ * A_;
  const Eigen::Matrix3d AtCA = A_.transpose() * CA_;
  KT_.noalias() = AtCA * K_.transpose();
  S_ = C_;
  S_.noalias() -= K_ * CA_.transpose();
  S_.noalias() -= CA_ * K_.transpose();
  S_.noalias() += K_ * KT_;
  if (diagonal != nullptr && diagonal->size() == n) *diagonal = S_.diagonal().cwiseMax(0.0);
  // lambda_max by power iteration from the last sample's eigenvector (the
  // pose moves little between samples); at least the largest diagonal
  // element, at most the trace (both bounds of lambda_max).
  const double trace = std::max(0.0, S_.trace());
  if (!(trace > 0)) return 0.0;
  double lambda = S_.diagonal().maxCoeff();
  power_v_ += Eigen::VectorXd::Constant(n, 1e-3);  // never orthogonal to the top one
  for (int k = 0; k < 8; ++k) {
    const double norm = power_v_.norm();
    if (!(norm > 0)) break;
    power_v_ /= norm;
    power_w_.noalias() = S_ * power_v_;
    lambda = std::max(lambda, power_v_.dot(power_w_));
    power_v_ = power_w_;
  }
  const double norm = power_v_.norm();
  if (norm > 0) power_v_ /= norm;
  return std::min(lambda, trace);
}

bool CalibrationUncertainty::Outside(const Pose2& pose, double position_tolerance,
                                     double heading_tolerance_deg) const {
  if (!has_region_) return false;
  return OutsideCalibrationRegion(*layout_.calibration_region, pose, position_tolerance,
                                  heading_tolerance_deg);
}

}  // namespace wirepose
