#include "estimator/full_pose_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "estimator/cable_model.h"

namespace wirepose {
namespace {

constexpr const char* kStateName[6] = {"x", "y", "z", "roll", "pitch", "heading"};

// The attachments' largest distance from the machine-frame origin: the
// length that turns an angle into a displacement (at least 1 layout unit).
double LeverArm(const Layout& layout) {
  double r = 1.0;
  for (const Attachment& a : layout.attachments) r = std::max(r, a.xyz_machine.norm());
  return r;
}

// Whitened rows and residuals of every cable at `pose`; chi2 over `used`.
// The model of cable_model.h's PredictReadings3 with the rotation and its
// derivatives computed once per pose instead of once per cable (the fit's
// hot loop): q = p + R b, d = |q - a|, dd/dpose = u^T [I, dR/droll b,
// dR/dpitch b, dR/dheading b], u = (q - a) / d (full_pose_fit_test checks it
// against PredictReadings3).
double Linearize(const Layout& layout, const Eigen::VectorXd& readings,
                 const std::vector<uint8_t>& used, const Pose3& pose, Eigen::MatrixXd* A,
                 Eigen::VectorXd* e, Eigen::VectorXd* predicted) {
  const int n = layout.num_transducers();
  A->resize(n, 6);
  predicted->resize(n);
  const double cr = std::cos(pose.roll_rad), sr = std::sin(pose.roll_rad);
  const double cp = std::cos(pose.pitch_rad), sp = std::sin(pose.pitch_rad);
  const double ch = std::cos(pose.heading_rad), sh = std::sin(pose.heading_rad);
  Eigen::Matrix3d rz, ry, rx, drz, dry, drx;
  rz << ch, -sh, 0, sh, ch, 0, 0, 0, 1;
  ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  drz << -sh, -ch, 0, ch, -sh, 0, 0, 0, 0;
  dry << -sp, 0, cp, 0, 0, 0, -cp, 0, -sp;
  drx << 0, 0, 0, 0, -sr, -cr, 0, cr, -sr;
  const Eigen::Matrix3d R = rz * ry * rx;
  const Eigen::Matrix3d R_roll = rz * ry * drx;
  const Eigen::Matrix3d R_pitch = rz * dry * rx;
  const Eigen::Matrix3d R_heading = drz * ry * rx;
  const Eigen::Vector3d p(pose.x, pose.y, pose.z);
  for (int i = 0; i < n; ++i) {
    const Transducer& t = layout.transducers[i];
    const Eigen::Vector3d& b = layout.AttachmentOf(i);
    const Eigen::Vector3d v = p + R * b - layout.AnchorOf(i);
    const double d = v.norm();
    (*predicted)[i] = (d - t.zero_length) / t.scale;
    if (d > 0) {
      const Eigen::Vector3d u = v / d;
      A->row(i) << u[0], u[1], u[2], u.dot(R_roll * b), u.dot(R_pitch * b), u.dot(R_heading * b);
      A->row(i) /= t.scale;
    } else {
      A->row(i).setZero();
    }
  }
  e->resize(n);
  double chi2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double sigma = layout.transducers[i].sigma;
    A->row(i) /= sigma;
    (*e)[i] = std::isfinite(readings[i]) ? (readings[i] - (*predicted)[i]) / sigma
                                         : std::numeric_limits<double>::quiet_NaN();
    if (used[i]) chi2 += (*e)[i] * (*e)[i];
  }
  return chi2;
}

void Normal(const FullPoseFit& f, const std::vector<uint8_t>& used, Matrix6d* H,
            Pose3::Vector6d* g) {
  H->setZero();
  g->setZero();
  for (int i = 0; i < f.A.rows(); ++i) {
    if (!used[i]) continue;
    const Eigen::Matrix<double, 1, 6> a = f.A.row(i);
    H->noalias() += a.transpose() * a;
    g->noalias() += a.transpose() * f.e[i];
  }
}

}  // namespace

Matrix6d FullPoseInformation(const Layout& layout, const Pose3& pose,
                             const std::vector<uint8_t>& used) {
  FullPoseFit scratch;
  Matrix6d info;
  FullPoseInformation(layout, pose, used, &scratch, &info);
  return info;
}

void FullPoseInformation(const Layout& layout, const Pose3& pose, const std::vector<uint8_t>& used,
                         FullPoseFit* scratch, Matrix6d* information) {
  PredictReadings3(layout, pose, &scratch->trial_predicted, &scratch->trial_A);
  information->setZero();
  for (int i = 0; i < layout.num_transducers(); ++i) {
    if (!used[i]) continue;
    const Eigen::Matrix<double, 1, 6> a = scratch->trial_A.row(i) / layout.transducers[i].sigma;
    information->noalias() += a.transpose() * a;
  }
}

bool FullPoseIdentifiable(const Layout& layout, const Matrix6d& information,
                          const FullPoseFitOptions& options, Matrix6d* covariance,
                          std::string* reason, bool* full_rank_out) {
  // States scaled to length: angles times the lever arm, so that the
  // eigenvectors compare displacements of the attachments.
  const double lever = LeverArm(layout);
  Pose3::Vector6d scale;
  scale << 1, 1, 1, lever, lever, lever;
  const Matrix6d S = scale.cwiseInverse().asDiagonal();
  const Matrix6d scaled = S * information * S;
  // Fast path (the usual case): an LDLT inverse whose condition bound
  // tr(I) tr(I^-1) >= lambda_max / lambda_min is below the rank limit and
  // whose sigmas are within the limits; the eigen decomposition only for a
  // refusal's reason.
  if (information.allFinite()) {
    const Eigen::LDLT<Matrix6d> ldlt(scaled);
    if (ldlt.info() == Eigen::Success && (ldlt.vectorD().array() > 0).all()) {
      const Matrix6d P = ldlt.solve(Matrix6d::Identity());
      if (P.allFinite() && P.trace() * scaled.trace() < 1e12) {
        const Matrix6d cov = S * P * S;
        bool within = true;
        for (int k = 0; k < 6; ++k) {
          const double limit = k < 3 ? options.max_position_sigma : options.max_angle_sigma_rad;
          within = within && std::sqrt(std::max(0.0, cov(k, k))) <= limit;
        }
        if (within) {
          if (covariance) *covariance = 0.5 * (cov + cov.transpose());
          if (full_rank_out) *full_rank_out = true;
          return true;
        }
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(scaled);
  const Pose3::Vector6d lambda = es.eigenvalues();
  char buf[256];
  auto weak_direction = [&](std::string* out) {
    const Pose3::Vector6d v = es.eigenvectors().col(0);
    int order[6] = {0, 1, 2, 3, 4, 5};
    std::sort(order, order + 6, [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]); });
    const double sign = v[order[0]] < 0 ? -1.0 : 1.0;
    out->append(": weak direction");
    for (int k = 0; k < 6; ++k) {
      const double c = sign * v[order[k]];
      if (k > 0 && std::abs(c) < 0.1) break;
      std::snprintf(buf, sizeof(buf), "%s %.2g %s", k == 0 ? "" : (c < 0 ? " -" : " +"),
                    k == 0 ? c : std::abs(c), kStateName[order[k]]);
      out->append(buf);
    }
  };
  const bool finite = information.allFinite();
  const bool full_rank = finite && lambda[5] > 0 && lambda[0] > 1e-12 * lambda[5];
  if (full_rank_out) *full_rank_out = full_rank;
  if (!full_rank) {
    if (covariance) covariance->setZero();
    if (reason) {
      reason->assign("full pose not identifiable: the cables' information is singular");
      if (finite) weak_direction(reason);
    }
    return false;
  }
  const Matrix6d P =
      es.eigenvectors() * lambda.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  const Matrix6d cov = S * P * S;  // back to layout units and radians
  if (covariance) *covariance = cov;
  int worst = -1;
  double worst_ratio = 1.0;
  for (int k = 0; k < 6; ++k) {
    const double limit = k < 3 ? options.max_position_sigma : options.max_angle_sigma_rad;
    const double ratio = std::sqrt(std::max(0.0, cov(k, k))) / limit;
    if (!(ratio <= worst_ratio)) {
      worst_ratio = ratio;
      worst = k;
    }
  }
  if (worst < 0) return true;
  if (reason) {
    const double sigma = std::sqrt(std::max(0.0, cov(worst, worst)));
    if (worst < 3) {
      std::snprintf(buf, sizeof(buf), "full pose not identifiable: %s sigma %.3g > %.3g",
                    kStateName[worst], sigma, options.max_position_sigma);
    } else {
      std::snprintf(buf, sizeof(buf), "full pose not identifiable: %s sigma %.3g deg > %.3g",
                    kStateName[worst], RadToDeg(sigma), RadToDeg(options.max_angle_sigma_rad));
    }
    reason->assign(buf);
    weak_direction(reason);
  }
  return false;
}

void FitFullPose(const Layout& layout, const Eigen::VectorXd& readings,
                 const std::vector<uint8_t>& used, const Pose3& start,
                 const FullPoseFitOptions& options, FullPoseFit* out) {
  const int n = layout.num_transducers();
  out->converged = false;
  out->identifiable = false;
  out->reason.clear();
  out->covariance.setZero();
  out->information.setZero();
  out->chi2 = std::numeric_limits<double>::quiet_NaN();
  out->e.resize(n);
  out->m = 0;
  for (int i = 0; i < n; ++i) {
    if (used[i] && std::isfinite(readings[i])) ++out->m;
  }
  out->pose = start;
  if (out->m < 6) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "only %d usable readings (6 needed for the full pose)", out->m);
    out->reason.assign(buf);
    return;
  }
  for (int i = 0; i < n; ++i) {
    if (used[i] && !std::isfinite(readings[i])) {
      out->reason.assign("a used reading is not finite");
      return;
    }
  }
  Pose3::Vector6d x = start.ToVector();
  double chi2 = Linearize(layout, readings, used, start, &out->A, &out->e, &out->predicted);
  double mu = 1e-3;
  Matrix6d H;
  Pose3::Vector6d g;
  bool done = false;
  for (int it = 0; it < options.max_iterations && std::isfinite(chi2); ++it) {
    Normal(*out, used, &H, &g);
    Matrix6d D = H;
    D.diagonal() *= (1.0 + mu);
    const Pose3::Vector6d dx = D.ldlt().solve(g);
    if (!dx.allFinite()) break;
    Pose3::Vector6d trial = x + dx;
    trial[kPoseHeading] = WrapAngle(trial[kPoseHeading]);
    const Pose3 trial_pose = Pose3::FromVector(trial);
    // Keep the current linearisation unless the step helps.
    const double trial_chi2 = Linearize(layout, readings, used, trial_pose, &out->trial_A,
                                        &out->trial_e, &out->trial_predicted);
    if (std::isfinite(trial_chi2) && trial_chi2 <= chi2) {
      const double decrease = chi2 - trial_chi2;
      x = trial;
      chi2 = trial_chi2;
      out->A.swap(out->trial_A);
      out->e.swap(out->trial_e);
      out->predicted.swap(out->trial_predicted);
      mu = std::max(1e-9, mu * 0.1);
      const double size = std::max(1.0, x.head<3>().norm());
      if ((dx.head<3>().norm() <= 1e-10 * size && dx.tail<3>().norm() <= 1e-10) ||
          decrease <= 1e-12 * (1.0 + chi2)) {
        done = true;
        break;
      }
    } else {
      mu *= 10.0;
      if (mu > 1e12) {
        done = true;  // no step reduces chi2: at the minimum within rounding
        break;
      }
    }
  }
  out->pose = Pose3::FromVector(x);
  out->chi2 = chi2;
  if (!std::isfinite(chi2)) {
    out->reason.assign("the full-pose fit did not converge");
    return;
  }
  Normal(*out, used, &out->information, &g);
  bool full_rank = false;
  const bool identifiable = FullPoseIdentifiable(layout, out->information, options,
                                                 &out->covariance, &out->reason, &full_rank);
  if (!done) {
    // A geometry that does not determine the pose is the likelier cause:
    // say so when the information where the fit stopped shows it.
    if (identifiable) out->reason.assign("the full-pose fit did not converge");
    out->covariance.setZero();
    return;
  }
  out->converged = full_rank;
  out->identifiable = identifiable;
}

}  // namespace wirepose
