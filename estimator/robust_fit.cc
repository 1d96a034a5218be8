#include "estimator/robust_fit.h"

#include <ceres/loss_function.h>
#include <ceres/tiny_solver.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "estimator/cable_model.h"

namespace wirepose {

const char* RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "none";
}

bool ParseRobustLoss(const std::string& name, RobustLoss* loss) {
  for (RobustLoss l : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
    if (name == RobustLossName(l)) {
      *loss = l;
      return true;
    }
  }
  return false;
}

void EvaluateRobustLoss(RobustLoss loss, double scale, double s, double out[3]) {
  switch (loss) {
    case RobustLoss::kHuber:
      ceres::HuberLoss(scale).Evaluate(s, out);
      return;
    case RobustLoss::kCauchy:
      ceres::CauchyLoss(scale).Evaluate(s, out);
      return;
    case RobustLoss::kNone:
      break;
  }
  out[0] = s;
  out[1] = 1.0;
  out[2] = 0.0;
}

namespace internal {

// The layout's geometry arranged for evaluation, and the evaluation cache: the
// heading's cosine and sine and each attachment's local position (and its
// derivative along the heading) computed once per pose, not once per cable
// (the UWB layout has 24 cables on 3 attachments). Every expression keeps the
// operand order of CableDistance (cable_model.cc), so the distances and
// Jacobians are bit-identical to it.
class PoseGeometry {
 public:
  void Init(const Layout& layout) {
    n = layout.num_transducers();
    const int num_attachments = static_cast<int>(layout.attachments.size());
    slot_of.assign(n, 0);
    ax.assign(n, 0.0);
    ay.assign(n, 0.0);
    dz2.assign(n, 0.0);
    bx.assign(num_attachments, 0.0);
    by.assign(num_attachments, 0.0);
    bias.assign(num_attachments, Eigen::Vector2d::Zero());
    has_bias.assign(num_attachments, 0);
    for (int k = 0; k < num_attachments; ++k) {
      bx[k] = layout.attachments[k].xyz_machine[0];
      by[k] = layout.attachments[k].xyz_machine[1];
      bias[k] = layout.attachments[k].bearing_bias;
      has_bias[k] = layout.attachments[k].has_bearing_bias();
    }
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& a = layout.AnchorOf(i);
      const Eigen::Vector3d& b = layout.AttachmentOf(i);
      slot_of[i] = layout.transducers[i].attachment;
      ax[i] = a[0];
      ay[i] = a[1];
      const double dz = b[2] - a[2];
      dz2[i] = dz * dz;
    }
    px.assign(num_attachments, 0.0);
    py.assign(num_attachments, 0.0);
    dpx.assign(num_attachments, 0.0);
    dpy.assign(num_attachments, 0.0);
    valid = false;
  }

  // Makes (x, y, heading) the current pose (a no-op when it already is).
  void SetPose(double x, double y, double heading) {
    if (valid && Same(x, x_) && Same(y, y_) && Same(heading, h_)) return;
    const double c = std::cos(heading), s = std::sin(heading);
    c_ = c;
    s_ = s;
    for (size_t k = 0; k < bx.size(); ++k) {
      px[k] = x + c * bx[k] - s * by[k];
      py[k] = y + s * bx[k] + c * by[k];
      // d(p)/d(heading) = R'(heading) * b.
      dpx[k] = -s * bx[k] - c * by[k];
      dpy[k] = c * bx[k] - s * by[k];
    }
    x_ = x;
    y_ = y;
    h_ = heading;
    valid = true;
  }

  // Cable distance of transducer i at the current pose (with its
  // attachment's bearing bias, cable_model.h); J (3 values, may be null) its
  // derivative along (x, y, heading), zero at d == 0; h (6 values, may be
  // null; needs J) its second derivatives xx, xy, xh, yy, yh, hh.
  double Distance(int i, double* J, double* h = nullptr) const {
    const double d = GeometricDistance(i, J, h);
    const int k = slot_of[i];
    if (!has_bias[k]) return d;
    return d + AddBearingBias(bias[k], -(px[k] - ax[i]), -(py[k] - ay[i]), c_, s_, dpx[k], dpy[k],
                              J, h);
  }

  // The distance alone (CableDistance's).
  double GeometricDistance(int i, double* J, double* h) const {
    const int k = slot_of[i];
    const double dx = px[k] - ax[i];
    const double dy = py[k] - ay[i];
    const double d = std::sqrt(dx * dx + dy * dy + dz2[i]);
    if (J != nullptr) {
      if (d > 0) {
        J[0] = dx / d;
        J[1] = dy / d;
        J[2] = (dx * dpx[k] + dy * dpy[k]) / d;
      } else {
        J[0] = J[1] = J[2] = 0.0;
      }
    }
    if (h != nullptr) {
      if (d > 0) {
        // (M^T M - J J^T + (u . d2u/dheading2) e_h e_h^T) / d with u the
        // horizontal cable vector, M = du/d(x, y, heading) = [I | R' b] and
        // d2u/dheading2 = -R b = (-dpy, dpx).
        const double inv_d = 1.0 / d;
        h[0] = (1.0 - J[0] * J[0]) * inv_d;
        h[1] = -J[0] * J[1] * inv_d;
        h[2] = (dpx[k] - J[0] * J[2]) * inv_d;
        h[3] = (1.0 - J[1] * J[1]) * inv_d;
        h[4] = (dpy[k] - J[1] * J[2]) * inv_d;
        h[5] =
            (dpx[k] * dpx[k] + dpy[k] * dpy[k] - J[2] * J[2] - dx * dpy[k] + dy * dpx[k]) * inv_d;
      } else {
        for (int q = 0; q < 6; ++q) h[q] = 0.0;
      }
    }
    return d;
  }

  int n = 0;

 private:
  static bool Same(double a, double b) {
    uint64_t ua, ub;
    std::memcpy(&ua, &a, sizeof(ua));
    std::memcpy(&ub, &b, sizeof(ub));
    return ua == ub;
  }

  std::vector<int> slot_of;  // transducer -> attachment
  std::vector<double> ax, ay, dz2;
  std::vector<double> bx, by;
  std::vector<Eigen::Vector2d> bias;  // by attachment (layout.h)
  std::vector<uint8_t> has_bias;
  std::vector<double> px, py, dpx, dpy;  // by attachment, at the current pose
  bool valid = false;
  double x_ = 0.0, y_ = 0.0, h_ = 0.0, c_ = 1.0, s_ = 0.0;
};

// The cost functor ceres::TinySolver minimises: n whitened cable residuals
// (zero for unused rows) and three prior rows (zero without a prior), so one
// solver sized once serves every subset.
struct CableCostFunctor {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 3 };

  int n = 0;
  PoseGeometry* geometry = nullptr;
  const std::vector<double>* inv_sigma_scale = nullptr;  // 1 / (sigma scale)
  const std::vector<double>* zero_length = nullptr;
  const std::vector<double>* scale = nullptr;
  const Eigen::VectorXd* readings = nullptr;
  const std::vector<uint8_t>* used = nullptr;
  const RobustFit::Prior* prior = nullptr;

  int NumResiduals() const { return n + 3; }

  bool operator()(const double* x, double* residuals, double* jacobian) const {
    const int rows = n + 3;
    geometry->SetPose(x[0], x[1], x[2]);
    double J[3];
    for (int i = 0; i < n; ++i) {
      if (!(*used)[i]) {
        residuals[i] = 0.0;
        if (jacobian) jacobian[i] = jacobian[rows + i] = jacobian[2 * rows + i] = 0.0;
        continue;
      }
      const double d = geometry->Distance(i, jacobian ? J : nullptr);
      const double inv = (*inv_sigma_scale)[i];
      residuals[i] = (d - (*zero_length)[i] - (*scale)[i] * (*readings)[i]) * inv;
      if (jacobian) {
        jacobian[i] = J[0] * inv;
        jacobian[rows + i] = J[1] * inv;
        jacobian[2 * rows + i] = J[2] * inv;
      }
    }
    for (int k = 0; k < 3; ++k) {
      const int row = n + k;
      if (prior == nullptr) {
        residuals[row] = 0.0;
        if (jacobian) jacobian[row] = jacobian[rows + row] = jacobian[2 * rows + row] = 0.0;
        continue;
      }
      const Eigen::Vector3d delta(x[0] - prior->pose.x, x[1] - prior->pose.y,
                                  WrapAngle(x[2] - prior->pose.heading_rad));
      residuals[row] = prior->sqrt_information.row(k).dot(delta);
      if (jacobian) {
        jacobian[row] = prior->sqrt_information(k, 0);
        jacobian[rows + row] = prior->sqrt_information(k, 1);
        jacobian[2 * rows + row] = prior->sqrt_information(k, 2);
      }
    }
    return std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]);
  }
};

class RobustFitSolver {
 public:
  PoseGeometry geometry;
  std::vector<double> inv_sigma_scale;  // 1 / (sigma scale), by transducer
  CableCostFunctor functor;
  ceres::TinySolver<CableCostFunctor> solver;
  // Cached loss object (rebuilt only when the loss or its scale changes).
  std::unique_ptr<ceres::LossFunction> loss;
  RobustLoss loss_kind = RobustLoss::kNone;
  double loss_scale = -1.0;

  const ceres::LossFunction* LossFor(const RobustFit::Options& options) {
    if (options.loss == RobustLoss::kNone) return nullptr;
    if (!loss || loss_kind != options.loss || loss_scale != options.loss_scale_sigmas) {
      loss_kind = options.loss;
      loss_scale = options.loss_scale_sigmas;
      if (options.loss == RobustLoss::kHuber) {
        loss.reset(new ceres::HuberLoss(loss_scale));
      } else {
        loss.reset(new ceres::CauchyLoss(loss_scale));
      }
    }
    return loss.get();
  }
};

}  // namespace internal

void RobustFit::SetAttachments(const Layout& layout) {
  for (int i = 0; i < n_; ++i) attachment_machine_[i] = layout.AttachmentOf(i);
  solver_->geometry.Init(layout);
}

RobustFit::RobustFit(const Layout& layout)
    : n_(layout.num_transducers()), solver_(new internal::RobustFitSolver) {
  for (int i = 0; i < n_; ++i) {
    anchor_local_.push_back(layout.AnchorOf(i));
    attachment_machine_.push_back(layout.AttachmentOf(i));
    sigma_.push_back(layout.transducers[i].sigma);
    zero_length_.push_back(layout.transducers[i].zero_length);
    scale_.push_back(layout.transducers[i].scale);
  }
  solver_->geometry.Init(layout);
  for (int i = 0; i < n_; ++i) solver_->inv_sigma_scale.push_back(1.0 / (sigma_[i] * scale_[i]));
  internal::CableCostFunctor& f = solver_->functor;
  f.n = n_;
  f.geometry = &solver_->geometry;
  f.inv_sigma_scale = &solver_->inv_sigma_scale;
  f.zero_length = &zero_length_;
  f.scale = &scale_;
  auto& o = solver_->solver.options;
  // Residuals are in sigmas: stop on a tiny gradient or step; the cost-change
  // stop (absolute, on 2 x cost) hands over to the Newton polish below once
  // the chi-square changes by less than 1e-9.
  o.gradient_tolerance = 1e-11;
  o.parameter_tolerance = 1e-13;
  o.function_tolerance = 1e-9;
  o.cost_threshold = 1e-26;
  o.initial_trust_region_radius = 1e4;
}

RobustFit::~RobustFit() = default;

double RobustFit::PredictReading(int i, const Pose2& pose, Eigen::RowVector3d* J) const {
  internal::PoseGeometry& geometry = solver_->geometry;
  geometry.SetPose(pose.x, pose.y, pose.heading_rad);
  double j[3];
  const double d = geometry.Distance(i, J != nullptr ? j : nullptr);
  if (J != nullptr) {
    *J << j[0], j[1], j[2];
    *J /= scale_[i];
  }
  return (d - zero_length_[i]) / scale_[i];
}

double RobustFit::Chi2(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                       const Pose2& pose) const {
  double chi2 = 0.0;
  for (int i = 0; i < n_; ++i) {
    if (!used[i]) continue;
    const double e = (readings[i] - PredictReading(i, pose)) / sigma_[i];
    chi2 += e * e;
  }
  return chi2;
}

// Least squares: ceres::TinySolver's Levenberg-Marquardt on the whitened
// cable residuals and the prior rows (CableCostFunctor, analytic Jacobian),
// stopped once the chi-square changes by less than 1e-9; Newton steps then
// finish the fit (the polish below), with the 3 x 3 normal equations and the
// residuals' curvature accumulated row by row.
int RobustFit::LeastSquaresLevenbergMarquardt(const Eigen::VectorXd& readings,
                                              const std::vector<uint8_t>& used, const Prior* prior,
                                              const Options& options, Eigen::Vector3d* x_io) const {
  // The polish's step tolerance (TinySolver's parameter_tolerance) and the
  // cost's round-off, relative: each residual d - zero_length - reading
  // cancels a cable length of metres to centimetres (~100 ulps of the cost
  // measured on the UWB data); 1e-12 leaves a margin.
  constexpr double kParameterTolerance = 1e-13;
  constexpr double kRoundoff = 1e-12;
  Eigen::Vector3d& x = *x_io;
  if (!x.allFinite()) return 0;
  internal::PoseGeometry& geometry = solver_->geometry;
  const std::vector<double>& inv_sigma_scale = solver_->inv_sigma_scale;
  const Eigen::Matrix3d L =
      prior != nullptr
          ? Eigen::Matrix3d(prior->sqrt_information.transpose() * prior->sqrt_information)
          : Eigen::Matrix3d::Zero();
  // Unscaled normal equations at v: JtJ, Jt r with r = -e (TinySolver's sign)
  // and the cost |e|^2 / 2.
  // With S (may be null): the second-order part of the Hessian,
  // sum e_i d2e_i/dx2 (the full Hessian of the cost is JtJ + S).
  auto evaluate = [&](const Eigen::Vector3d& v, Eigen::Matrix3d* JtJ, Eigen::Vector3d* Jtr,
                      Eigen::Matrix3d* S = nullptr) {
    geometry.SetPose(v[0], v[1], v[2]);
    double sum_e2 = 0.0;
    double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0;
    double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0;
    double j[3], h[6];
    for (int i = 0; i < n_; ++i) {
      if (!used[i]) continue;
      const double d = geometry.Distance(i, j, S != nullptr ? h : nullptr);
      const double inv = inv_sigma_scale[i];
      const double e = (d - zero_length_[i] - scale_[i] * readings[i]) * inv;
      const double j0 = j[0] * inv, j1 = j[1] * inv, j2 = j[2] * inv;
      if (S != nullptr) {
        const double w = e * inv;
        s00 += w * h[0];
        s01 += w * h[1];
        s02 += w * h[2];
        s11 += w * h[3];
        s12 += w * h[4];
        s22 += w * h[5];
      }
      sum_e2 += e * e;
      a00 += j0 * j0;
      a01 += j0 * j1;
      a02 += j0 * j2;
      a11 += j1 * j1;
      a12 += j1 * j2;
      a22 += j2 * j2;
      b0 -= j0 * e;
      b1 -= j1 * e;
      b2 -= j2 * e;
    }
    *JtJ << a00, a01, a02, a01, a11, a12, a02, a12, a22;
    *Jtr << b0, b1, b2;
    if (S != nullptr) *S << s00, s01, s02, s01, s11, s12, s02, s12, s22;
    if (prior != nullptr) {
      const Eigen::Vector3d delta(v[0] - prior->pose.x, v[1] - prior->pose.y,
                                  WrapAngle(v[2] - prior->pose.heading_rad));
      const Eigen::Vector3d r = prior->sqrt_information * delta;
      sum_e2 += r.squaredNorm();
      *JtJ += L;
      *Jtr -= prior->sqrt_information.transpose() * r;
    }
    return 0.5 * sum_e2;
  };
  // Levenberg-Marquardt: ceres::TinySolver on the n + 3 residual rows.
  internal::CableCostFunctor& f = solver_->functor;
  f.readings = &readings;
  f.used = &used;
  f.prior = prior;
  const Eigen::Vector3d start = x;
  solver_->solver.options.max_num_iterations = std::max(1, options.max_iterations);
  const int iterations = solver_->solver.Solve(f, &x).iterations;
  if (!x.allFinite()) x = start;
  Eigen::Matrix3d A, A_new;
  Eigen::Vector3d b, b_new;
  double cost = evaluate(x, &A, &b);
  // Jacobi scaling (as TinySolver's) for the gradient test of the polish.
  const Eigen::Vector3d scaling = (1.0 + A.diagonal().array().sqrt()).inverse().matrix();
  const auto D = scaling.asDiagonal();
  // Polish. Where the cost stops resolving progress (its round-off, ~1e-15
  // relative, is a step of ~1e-8 along a weak direction such as the heading
  // of close attachments), Newton steps judged by the gradient still
  // converge: up to six, with the full Hessian JtJ + S (Gauss-Newton's JtJ
  // where that is not positive definite), each kept only if the cost stays
  // within round-off and the gradient shrinks. The result then no longer
  // depends on the start beyond round-off.
  Eigen::Matrix3d S, S_new;
  evaluate(x, &A, &b, &S);
  for (int k = 0; k < 6; ++k) {
    Eigen::LDLT<Eigen::Matrix3d> newton(A + S);
    const Eigen::Vector3d dx =
        newton.info() == Eigen::Success && newton.isPositive() && newton.vectorD().minCoeff() > 0
            ? Eigen::Vector3d(newton.solve(b))
            : Eigen::Vector3d(A.ldlt().solve(b));
    if (!dx.allFinite() || !(dx.norm() > kParameterTolerance * (x.norm() + kParameterTolerance)))
      break;
    const Eigen::Vector3d x_new = x + dx;
    const double cost_new = evaluate(x_new, &A_new, &b_new, &S_new);
    if (!(cost_new <= cost + kRoundoff * cost) ||
        !((D * b_new).lpNorm<Eigen::Infinity>() < (D * b).lpNorm<Eigen::Infinity>()))
      break;
    x = x_new;
    cost = cost_new;
    A = A_new;
    b = b_new;
    S = S_new;
  }
  return iterations;
}

// Levenberg-Marquardt on the robust objective F(x) = 0.5 sum rho(e_i^2)
// (+ prior), judged by F itself. Gradient sum rho' e_i a_i (a_i = de_i/dx);
// Gauss-Newton Hessian sum max(rho'/10, rho' + 2 s rho'') a_i a_i^T: the
// curvature of rho(e^2) / 2 along e_i ((1 - alpha)^2 = D of ceres' Triggs
// correction, internal/corrector.cc), floored where the loss is concave. Ceres
// itself falls back to rho' a a^T when rho'' < 0, the IRLS curvature, which
// overstates an outlier's curvature and converges linearly (slowly in weak
// geometry); the clamped true curvature keeps Newton's speed.
int RobustFit::RobustLevenbergMarquardt(const Eigen::VectorXd& readings,
                                        const std::vector<uint8_t>& used,
                                        const ceres::LossFunction* loss, const Prior* prior,
                                        const Options& options, Eigen::Vector3d* x_io) const {
  Eigen::Vector3d& x = *x_io;
  internal::PoseGeometry& geometry = solver_->geometry;
  const std::vector<double>& inv_sigma_scale = solver_->inv_sigma_scale;
  const Eigen::Matrix3d L =
      prior != nullptr
          ? Eigen::Matrix3d(prior->sqrt_information.transpose() * prior->sqrt_information)
          : Eigen::Matrix3d::Zero();
  // F at v, with its gradient and Gauss-Newton Hessian.
  auto evaluate = [&](const Eigen::Vector3d& v, Eigen::Vector3d* g, Eigen::Matrix3d* H) {
    geometry.SetPose(v[0], v[1], v[2]);
    double F = 0.0;
    g->setZero();
    H->setZero();
    double j[3];
    for (int i = 0; i < n_; ++i) {
      if (!used[i]) continue;
      const double d = geometry.Distance(i, j);
      // e = ((d - zero_length) / scale - reading) / sigma, a = de/dx.
      const double inv = inv_sigma_scale[i];
      const double e = (d - zero_length_[i] - scale_[i] * readings[i]) * inv;
      double rho[3];
      loss->Evaluate(e * e, rho);
      F += 0.5 * rho[0];
      const Eigen::Vector3d a(j[0] * inv, j[1] * inv, j[2] * inv);
      *g += rho[1] * e * a;
      // Floor at a tenth of the reweighting curvature keeps H positive
      // when every residual is in the loss's flat part.
      const double curvature = std::max(0.1 * rho[1], rho[1] + 2.0 * e * e * rho[2]);
      *H += curvature * a * a.transpose();
    }
    if (prior != nullptr) {
      const Eigen::Vector3d d(v[0] - prior->pose.x, v[1] - prior->pose.y,
                              WrapAngle(v[2] - prior->pose.heading_rad));
      F += 0.5 * d.dot(L * d);
      *g += L * d;
      *H += L;
    }
    return F;
  };
  // A cost change below this fraction of F is round-off (see the least
  // squares' kRoundoff).
  constexpr double kRoundoff = 1e-12;
  Eigen::Vector3d g, g_new;
  Eigen::Matrix3d H, H_new;
  double F = evaluate(x, &g, &H);
  double lambda = 1e-6;
  int iterations = 0;
  const int max_iterations = std::max(1, options.max_iterations * 5);
  for (; iterations < max_iterations; ++iterations) {
    if (!(g.lpNorm<Eigen::Infinity>() > 1e-12)) break;
    Eigen::Matrix3d A = H;
    const double floor = 1e-12 * H.diagonal().maxCoeff();
    for (int k = 0; k < 3; ++k) A(k, k) += lambda * std::max(H(k, k), floor) + floor;
    const Eigen::Vector3d step = -A.ldlt().solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d x_new = x + step;
    // Gradient and Hessian come with the cost: an accepted step (the usual
    // case) needs them next.
    const double F_new = evaluate(x_new, &g_new, &H_new);
    if (F_new <= F) {
      const bool tiny = step.norm() <= options.reweighting_tolerance * (1.0 + x.norm());
      x = x_new;
      F = F_new;
      g = g_new;
      H = H_new;
      lambda = std::max(1e-12, lambda / 3.0);
      if (tiny) break;
    } else {
      // Rejected. When even the undamped model predicts a decrease the cost
      // cannot resolve (round-off of F), x is as good as double precision
      // can judge: stop instead of shrinking the step to the tolerance (some
      // 20 more rejected steps).
      const double predicted = -(g.dot(step) + 0.5 * step.dot(H * step));
      if (!(predicted > kRoundoff * std::abs(F))) break;
      lambda *= 4.0;
      if (lambda > 1e16) break;
    }
  }
  return iterations;
}

RobustFit::Result RobustFit::Solve(const Eigen::VectorXd& readings,
                                   const std::vector<uint8_t>& used, const Pose2& initial,
                                   const Options& options, const Prior* prior) {
  Result result;
  Eigen::Vector3d x = initial.ToVector();
  const ceres::LossFunction* loss = solver_->LossFor(options);
  if (loss == nullptr) {
    result.iterations = LeastSquaresLevenbergMarquardt(readings, used, prior, options, &x);
  } else {
    result.iterations = RobustLevenbergMarquardt(readings, used, loss, prior, options, &x);
  }
  if (!x.allFinite()) return result;
  result.pose = Pose2(x[0], x[1], WrapAngle(x[2]));
  double chi2 = 0.0, cost = 0.0;
  for (int i = 0; i < n_; ++i) {
    if (!used[i]) continue;
    const double e = (readings[i] - PredictReading(i, result.pose)) / sigma_[i];
    const double s = e * e;
    chi2 += s;
    if (loss == nullptr) {
      cost += 0.5 * s;
    } else {
      double rho[3];
      loss->Evaluate(s, rho);
      cost += 0.5 * rho[0];
    }
  }
  result.chi2 = chi2;
  if (prior != nullptr) {
    const Eigen::Vector3d delta(result.pose.x - prior->pose.x, result.pose.y - prior->pose.y,
                                WrapAngle(result.pose.heading_rad - prior->pose.heading_rad));
    const double q = (prior->sqrt_information * delta).squaredNorm();
    result.chi2 += q;
    cost += 0.5 * q;
  }
  result.cost = cost;
  result.ok = std::isfinite(result.chi2);
  return result;
}

int RobustFit::SolveGlobalAll(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                              const Options& options,
                              std::array<Result, kMaxSolutions>* solutions) {
  int count = 0;
  Scan(readings, used, options, Eigen::Vector2d::UnitX(), solutions, &count);
  return count;
}

RobustFit::Result RobustFit::SolveGlobal(const Eigen::VectorXd& readings,
                                         const std::vector<uint8_t>& used, const Options& options,
                                         const Eigen::Vector2d& machine_side_local) {
  return Scan(readings, used, options, machine_side_local, nullptr, nullptr);
}

RobustFit::Result RobustFit::Scan(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                                  const Options& options, const Eigen::Vector2d& machine_side_local,
                                  std::array<Result, kMaxSolutions>* all_out, int* num_out) {
  // Heading scan. For a fixed heading h the attachment of cable i sits at
  // q + R(h) b_i, so |q - c_i|^2 = rho_i with c_i = a_i - R(h) b_i and rho_i
  // the squared horizontal cable length: linear in (q_x, q_y, |q|^2)
  // (-2 c_i . q + |q|^2 = rho_i - |c_i|^2), solved in least squares.
  constexpr int kHeadings = 72;
  std::array<double, kHeadings> grid_cost;
  std::array<Pose2, kHeadings> grid_pose;
  for (int k = 0; k < kHeadings; ++k) {
    const double h = -kPi + 2.0 * kPi * k / kHeadings;
    const Eigen::Matrix2d R = Pose2(0, 0, h).Rotation();
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    for (int i = 0; i < n_; ++i) {
      if (!used[i]) continue;
      const double d = zero_length_[i] + scale_[i] * readings[i];
      const double dz = attachment_machine_[i][2] - anchor_local_[i][2];
      const double rho = std::max(0.0, d * d - dz * dz);
      const Eigen::Vector2d c = anchor_local_[i].head<2>() - R * attachment_machine_[i].head<2>();
      const Eigen::Vector3d row(-2.0 * c[0], -2.0 * c[1], 1.0);
      const double w = 1.0 / std::max(1e-12, d * d);  // equalise the squared equations
      AtA += w * row * row.transpose();
      Atb += w * row * (rho - c.squaredNorm());
    }
    grid_cost[k] = std::numeric_limits<double>::infinity();
    Eigen::FullPivLU<Eigen::Matrix3d> lu(AtA);
    if (lu.rank() < 3) continue;
    const Eigen::Vector3d sol = lu.solve(Atb);
    if (!sol.allFinite()) continue;
    grid_pose[k] = Pose2(sol[0], sol[1], h);
    grid_cost[k] = Chi2(readings, used, grid_pose[k]);
  }
  // Refine every local minimum of the circular scan (at most a few).
  Result best;
  double best_side = -std::numeric_limits<double>::infinity();
  Eigen::Vector2d anchor_centroid = Eigen::Vector2d::Zero();
  Eigen::Vector2d attachment_centroid_machine = Eigen::Vector2d::Zero();
  int m = 0;
  for (int i = 0; i < n_; ++i) {
    if (!used[i]) continue;
    anchor_centroid += anchor_local_[i].head<2>();
    attachment_centroid_machine += attachment_machine_[i].head<2>();
    ++m;
  }
  if (m == 0) return best;
  anchor_centroid /= m;
  attachment_centroid_machine /= m;
  // Local minima of the circular scan, best first; refine the best few.
  constexpr int kMaxRefine = 6;
  std::array<int, kHeadings> minima;
  int num_minima = 0;
  for (int k = 0; k < kHeadings; ++k) {
    const double c = grid_cost[k];
    if (!std::isfinite(c)) continue;
    const double prev = grid_cost[(k + kHeadings - 1) % kHeadings];
    const double next = grid_cost[(k + 1) % kHeadings];
    if (c <= prev && c <= next) minima[num_minima++] = k;
  }
  if (num_minima == 0) {
    // A flat or broken scan: refine the best finite grid point.
    int k_best = -1;
    for (int k = 0; k < kHeadings; ++k)
      if (std::isfinite(grid_cost[k]) && (k_best < 0 || grid_cost[k] < grid_cost[k_best]))
        k_best = k;
    if (k_best < 0) return best;
    minima[num_minima++] = k_best;
  }
  std::sort(minima.begin(), minima.begin() + num_minima,
            [&](int a, int b) { return grid_cost[a] < grid_cost[b]; });
  num_minima = std::min(num_minima, kMaxRefine);
  if (all_out != nullptr) {
    int count = 0;
    for (int j = 0; j < num_minima; ++j) {
      const Result r = Solve(readings, used, grid_pose[minima[j]], options);
      if (!r.ok) continue;
      bool duplicate = false;
      for (int q = 0; q < count; ++q) {
        const Result& o = (*all_out)[q];
        if (std::abs(o.pose.x - r.pose.x) + std::abs(o.pose.y - r.pose.y) +
                std::abs(WrapAngle(o.pose.heading_rad - r.pose.heading_rad)) <
            1e-6)
          duplicate = true;
      }
      if (!duplicate && count < kMaxSolutions) (*all_out)[count++] = r;
    }
    *num_out = count;
    return best;
  }
  for (int j = 0; j < num_minima; ++j) {
    Result r = Solve(readings, used, grid_pose[minima[j]], options);
    if (!r.ok) continue;
    // Side of the machine relative to the anchors (mirror tie-break).
    const double side = (r.pose.TransformToLocal(attachment_centroid_machine) - anchor_centroid)
                            .dot(machine_side_local);
    const double tol = 1e-6 * (1.0 + std::min(r.cost, best.cost));
    if (!best.ok || r.cost < best.cost - tol ||
        (std::abs(r.cost - best.cost) <= tol && side > best_side)) {
      best = r;
      best_side = side;
    }
  }
  return best;
}

}  // namespace wirepose
