#include "calibration/geometric_calibration.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "calibration/internal/calibrator.h"
#include "calibration/internal/model_selection.h"
#include "common/csv_table.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/robust_fit.h"

namespace wirepose {
namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline double ScalarOf(double v) { return v; }
template <typename T>
double ScalarOf(const T& v) {
  return v.a;
}

// x + B * delta on a fixed linear subspace (B: ambient x tangent, orthonormal
// columns). Holds some coordinates of a point constant, or keeps a point on a
// fixed bearing (the self-calibration gauge).
class LinearManifold : public ceres::Manifold {
 public:
  explicit LinearManifold(const Eigen::MatrixXd& basis) : basis_(basis) {}
  int AmbientSize() const override { return static_cast<int>(basis_.rows()); }
  int TangentSize() const override { return static_cast<int>(basis_.cols()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    Eigen::Map<const Eigen::VectorXd> xv(x, basis_.rows());
    Eigen::Map<const Eigen::VectorXd> d(delta, basis_.cols());
    Eigen::Map<Eigen::VectorXd>(x_plus_delta, basis_.rows()) = xv + basis_ * d;
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobian, basis_.rows(), basis_.cols()) = basis_;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    Eigen::Map<const Eigen::VectorXd> yv(y, basis_.rows()), xv(x, basis_.rows());
    Eigen::Map<Eigen::VectorXd>(y_minus_x, basis_.cols()) = basis_.transpose() * (yv - xv);
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobian, basis_.cols(), basis_.rows()) = basis_.transpose();
    return true;
  }

 private:
  Eigen::MatrixXd basis_;
};

// (d - zero_length - scale * reading) / sigma, the zero length and the scale
// each the sum of the transducer's own number and its anchor's and its
// attachment's endpoint terms (0 unless solved: then the sums are exact).
template <typename T>
T WhitenedResidual(const T& d, const T* const z[3], const T* const s[3], double reading,
                   double inv_sigma) {
  return (d - (z[0][0] + z[1][0] + z[2][0]) - (s[0][0] + s[1][0] + s[2][0]) * reading) *
         inv_sigma;
}

// The modelled distance (cable_model.h): the geometry and the attachment's
// bearing bias.
template <typename T>
T ModelDistance(const T* pose, const T* anchor, const T* attachment, const T* bias) {
  return CableDistance(pose, anchor, attachment) + BearingBias(pose, anchor, attachment, bias);
}

// One reading at a pose that is a parameter (self-calibration) or a constant
// (surveyed): (d(pose, anchor, attachment) - zero_length - scale * reading) /
// sigma.
struct ReadingCost {
  double reading;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* pose, const T* anchor, const T* attachment, const T* z0, const T* z1,
                  const T* z2, const T* s0, const T* s1, const T* s2, const T* bias,
                  T* residual) const {
    const T* const z[3] = {z0, z1, z2};
    const T* const s[3] = {s0, s1, s2};
    residual[0] =
        WhitenedResidual(ModelDistance(pose, anchor, attachment, bias), z, s, reading, inv_sigma);
    return true;
  }
};

// One reading stamped t, taken at t + dt on the truth clock: the pose is the
// truth interpolated linearly at t + dt (its derivative in dt is the truth's
// velocity on that segment).
struct TimedReadingCost {
  const TruthLog* truth;
  double t;
  double reading;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* dt, const T* anchor, const T* attachment, const T* z0, const T* z1,
                  const T* z2, const T* s0, const T* s1, const T* s2, const T* bias,
                  T* residual) const {
    const std::vector<double>& ts = truth->t;
    T pose[3];
    if (ts.size() == 1) {
      pose[0] = T(truth->poses[0].x);
      pose[1] = T(truth->poses[0].y);
      pose[2] = T(truth->poses[0].heading_rad);
    } else {
      const double tq = t + ScalarOf(dt[0]);
      size_t k = std::upper_bound(ts.begin(), ts.end(), tq) - ts.begin();
      k = std::min(std::max<size_t>(k, 1), ts.size() - 1);
      const Pose2& a = truth->poses[k - 1];
      const Pose2& b = truth->poses[k];
      const T u = (T(t) + dt[0] - T(ts[k - 1])) / T(ts[k] - ts[k - 1]);
      pose[0] = T(a.x) + u * T(b.x - a.x);
      pose[1] = T(a.y) + u * T(b.y - a.y);
      pose[2] = T(a.heading_rad) + u * T(b.heading_rad - a.heading_rad);
    }
    const T* const z[3] = {z0, z1, z2};
    const T* const s[3] = {s0, s1, s2};
    residual[0] =
        WhitenedResidual(ModelDistance(pose, anchor, attachment, bias), z, s, reading, inv_sigma);
    return true;
  }
};

using ReadingCostFunction =
    ceres::AutoDiffCostFunction<ReadingCost, 1, 3, 3, 3, 1, 1, 1, 1, 1, 1, 2>;
using TimedCostFunction =
    ceres::AutoDiffCostFunction<TimedReadingCost, 1, 1, 3, 3, 1, 1, 1, 1, 1, 1, 2>;
// pose or time offset, anchor, attachment, 3 zero, 3 scale, bearing bias.
constexpr int kCostBlocks = 10;

// A survey prior on the coordinates of one block: w_k (x_k - surveyed_k) for
// every coordinate k with a weight w_k = 1 / sigma_k (0 elsewhere).
class PriorCost : public ceres::CostFunction {
 public:
  PriorCost(std::vector<double> surveyed, std::vector<double> weight)
      : surveyed_(std::move(surveyed)), weight_(std::move(weight)) {
    set_num_residuals(static_cast<int>(surveyed_.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(surveyed_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = static_cast<int>(surveyed_.size());
    for (int k = 0; k < n; ++k) residuals[k] = weight_[k] * (parameters[0][k] - surveyed_[k]);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) jacobians[0][r * n + c] = r == c ? weight_[r] : 0.0;
    }
    return true;
  }

 private:
  std::vector<double> surveyed_, weight_;
};

// The connected group (a root end) of every end the transducers join, ends
// numbered anchors first then num_anchors + attachment; -1 for an end no
// transducer uses. A transducer sees only the sum of its two ends' terms, so
// a group's terms have one combination fewer than its ends.
std::vector<int> EndpointGroups(const Layout& layout) {
  const int na = static_cast<int>(layout.anchors.size());
  std::vector<int> parent(na + layout.attachments.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int v) { return parent[v] == v ? v : parent[v] = root(parent[v]); };
  std::vector<bool> used(parent.size(), false);
  for (const Transducer& t : layout.transducers) {
    used[t.anchor] = used[na + t.attachment] = true;
    parent[root(t.anchor)] = root(na + t.attachment);
  }
  std::vector<int> group(parent.size(), -1);
  for (size_t v = 0; v < parent.size(); ++v)
    if (used[v]) group[v] = root(static_cast<int>(v));
  return group;
}

// Whether ambient coordinate i of a block is moved by its solved directions.
bool Solved(const ParamBlock& b, int i) { return b.basis.rows() > i && b.basis.row(i).norm() > 0; }

// 1 / sigma for solved coordinates with a prior > 0, else 0.
std::vector<double> PriorWeights(const ParamBlock& b) {
  std::vector<double> w(b.value.size(), 0.0);
  for (int i = 0; i < static_cast<int>(b.value.size()); ++i)
    if (Solved(b, i) && b.prior_sigma[i] > 0) w[i] = 1.0 / b.prior_sigma[i];
  return w;
}

// Convex hull (Andrew's monotone chain), counter-clockwise, no repeated or
// collinear points.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

}  // namespace

Eigen::MatrixXd SubsetBasis(int ambient, const std::vector<bool>& free) {
  int k = 0;
  for (bool f : free) k += f;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(ambient, k);
  int c = 0;
  for (int i = 0; i < ambient; ++i)
    if (free[i]) b(i, c++) = 1.0;
  return b;
}

double MinNormalizedEigen(const Eigen::MatrixXd& S, const Eigen::VectorXd& d) {
  const Eigen::MatrixXd n = d.asDiagonal() * S * d.asDiagonal();
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(n, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .minCoeff();
}

Status Calibrator::ApplyHeightFromTruth() {
  if (!options_.height_from_truth) return Status::Ok();
  if (truth_ == nullptr)
    return InvalidArgument("the machine height from the truth needs a truth log (--truth)");
  if (truth_->z.size() != truth_->t.size())
    return InvalidArgument(truth_->source + ": no z column (the machine frame's height)");
  double sum = 0.0;
  int n = 0;
  for (int r = 0; r < log_.num_rows(); ++r) {
    Pose2 p;
    double z = kNaN;
    if (InterpolateTruth(*truth_, log_.t[r] + layout_.time_offset_s, &p, &z) && std::isfinite(z)) {
      sum += z;
      ++n;
    }
  }
  if (n == 0) return InvalidArgument(truth_->source + ": no truth z at the readings' times");
  const double height = sum / n;
  for (Attachment& a : layout_.attachments) a.xyz_machine.z() += height;
  result_.machine_height = height;
  return Status::Ok();
}

Status Calibrator::Setup() {
  const CalibrationParameterSet& solve = options_.solve;
  self_calibration_ = truth_ == nullptr;
  timed_ = solve.time_offset;
  if (self_calibration_ && solve.time_offset)
    return InvalidArgument(
        "time_offset needs surveyed poses (a truth log): without them every "
        "row's pose is free and absorbs any time shift");
  if (log_.num_rows() == 0) return InvalidArgument(log_.source + ": no readings");
  for (const Eigen::VectorXd& r : log_.readings)
    if (r.size() != layout_.num_transducers())
      return InvalidArgument(log_.source + ": readings do not match the layout's transducers");
  if (const ReadingsLog* u = options_.unsurveyed) {
    if (self_calibration_)
      return InvalidArgument(
          "unsurveyed readings need surveyed rows (a truth log): without one every row is "
          "unsurveyed, which is self-calibration");
    if (solve.time_offset)
      return InvalidArgument(
          "time_offset with unsurveyed readings: their free poses would absorb any time shift");
    for (const Eigen::VectorXd& r : u->readings)
      if (r.size() != layout_.num_transducers())
        return InvalidArgument(u->source + ": readings do not match the layout's transducers");
    mixed_ = true;
  }

  // Which anchors / attachments the transducers use, in transducer order.
  std::vector<int> anchors_used, attachments_used;
  for (const Transducer& t : layout_.transducers) {
    if (std::find(anchors_used.begin(), anchors_used.end(), t.anchor) == anchors_used.end())
      anchors_used.push_back(t.anchor);
    if (std::find(attachments_used.begin(), attachments_used.end(), t.attachment) ==
        attachments_used.end())
      attachments_used.push_back(t.attachment);
  }

  // A block's solved coordinates: requested and not held by a zero prior.
  auto point_block = [&](LayoutParameter::Kind kind, int index, const std::string& name,
                         const Eigen::Vector3d& xyz, const std::optional<Eigen::Vector3d>& sigma,
                         bool xy_free, bool z_free) {
    ParamBlock b;
    b.name = name;
    b.kind = kind;
    b.index = index;
    b.coords = {"x", "y", "z"};
    b.value = {xyz.x(), xyz.y(), xyz.z()};
    b.initial = b.value;
    b.prior_sigma = {-1.0, -1.0, -1.0};
    if (sigma)
      for (int k = 0; k < 3; ++k) b.prior_sigma[k] = (*sigma)[k];
    const bool want[3] = {xy_free, xy_free, z_free};
    std::vector<bool> free(3);
    for (int k = 0; k < 3; ++k) free[k] = want[k] && b.prior_sigma[k] != 0.0;
    b.basis = SubsetBasis(3, free);
    return b;
  };
  auto scalar_block = [&](LayoutParameter::Kind kind, int index, const std::string& name,
                          const char* coord, double value, std::optional<double> sigma, bool free) {
    ParamBlock b;
    b.name = name;
    b.kind = kind;
    b.index = index;
    b.coords = {coord};
    b.value = b.initial = {value};
    b.prior_sigma = {sigma ? *sigma : -1.0};
    b.basis = SubsetBasis(1, {free && b.prior_sigma[0] != 0.0});
    return b;
  };
  anchor_block_.assign(layout_.anchors.size(), -1);
  attachment_block_.assign(layout_.attachments.size(), -1);
  for (size_t a = 0; a < layout_.anchors.size(); ++a) {
    anchor_block_[a] = static_cast<int>(blocks_.size());
    blocks_.push_back(point_block(LayoutParameter::Kind::kAnchor, static_cast<int>(a),
                                  layout_.anchors[a].id, layout_.anchors[a].xyz_local,
                                  layout_.anchors[a].xyz_sigma, solve.anchors, solve.anchors_z));
  }
  for (size_t b = 0; b < layout_.attachments.size(); ++b) {
    attachment_block_[b] = static_cast<int>(blocks_.size());
    blocks_.push_back(point_block(LayoutParameter::Kind::kAttachment, static_cast<int>(b),
                                  layout_.attachments[b].id, layout_.attachments[b].xyz_machine,
                                  layout_.attachments[b].xyz_sigma, solve.attachments,
                                  solve.attachments_z));
  }
  for (int i = 0; i < layout_.num_transducers(); ++i) {
    const Transducer& t = layout_.transducers[i];
    zero_block_.push_back(static_cast<int>(blocks_.size()));
    blocks_.push_back(scalar_block(LayoutParameter::Kind::kZeroLength, i, t.id, "zero_length",
                                   t.zero_length, t.zero_length_sigma, solve.zero_length));
    scale_block_.push_back(static_cast<int>(blocks_.size()));
    blocks_.push_back(scalar_block(LayoutParameter::Kind::kScale, i, t.id, "scale", t.scale,
                                   t.scale_sigma, solve.scale));
  }
  dt_block_ = static_cast<int>(blocks_.size());
  blocks_.push_back(scalar_block(LayoutParameter::Kind::kTimeOffset, -1, "time_offset_s", "",
                                 layout_.time_offset_s, std::nullopt, solve.time_offset));
  // Bearing biases (cable_model.h), one pair per attachment, held unless
  // solved; no survey prior.
  for (size_t m = 0; m < layout_.attachments.size(); ++m) {
    ParamBlock b;
    b.name = layout_.attachments[m].id;
    b.kind = LayoutParameter::Kind::kBearingBias;
    b.index = static_cast<int>(m);
    b.coords = {"bearing_c2", "bearing_s2"};
    b.value = b.initial = {layout_.attachments[m].bearing_bias[0],
                           layout_.attachments[m].bearing_bias[1]};
    b.prior_sigma = {-1.0, -1.0};
    b.basis = SubsetBasis(2, {solve.bearing_bias, solve.bearing_bias});
    bias_block_.push_back(static_cast<int>(blocks_.size()));
    blocks_.push_back(b);
  }
  // Endpoint terms (0 and held unless solved), after every layout number.
  auto endpoint_block = [&](LayoutParameter::Kind kind, int index, bool of_attachment,
                            const std::string& id, bool free) {
    const bool zero = kind == LayoutParameter::Kind::kZeroLength;
    ParamBlock b = scalar_block(kind, index, id, zero ? "zero_length_term" : "scale_term", 0.0,
                                std::nullopt, free);
    b.endpoint = true;
    b.of_attachment = of_attachment;
    blocks_.push_back(b);
    return static_cast<int>(blocks_.size()) - 1;
  };
  for (size_t a = 0; a < layout_.anchors.size(); ++a) {
    const int ai = static_cast<int>(a);
    const std::string& id = layout_.anchors[a].id;
    anchor_zero_block_.push_back(endpoint_block(LayoutParameter::Kind::kZeroLength, ai, false, id,
                                                solve.endpoint_zero_length));
    anchor_scale_block_.push_back(
        endpoint_block(LayoutParameter::Kind::kScale, ai, false, id, solve.endpoint_scale));
  }
  for (size_t m = 0; m < layout_.attachments.size(); ++m) {
    const int mi = static_cast<int>(m);
    const std::string& id = layout_.attachments[m].id;
    attachment_zero_block_.push_back(endpoint_block(LayoutParameter::Kind::kZeroLength, mi, true,
                                                    id, solve.endpoint_zero_length));
    attachment_scale_block_.push_back(
        endpoint_block(LayoutParameter::Kind::kScale, mi, true, id, solve.endpoint_scale));
  }

  // Gauge (self-calibration). A point on a fixed bearing from the first:
  // basis along the bearing (and z when free). Priors on the x, y of two
  // points fix the frame instead.
  std::vector<std::string> gauge;
  std::vector<bool> gauge_fixed(blocks_.size(), false);
  auto has_xy_prior = [&](const ParamBlock& b) {
    return b.prior_sigma[0] > 0 && b.prior_sigma[1] > 0;
  };
  auto fix_frame = [&](const std::vector<int>& used, const std::vector<int>& block_of,
                       const char* frame) {
    if (used.empty()) return;
    int with_prior = 0;
    for (int u : used) with_prior += has_xy_prior(blocks_[block_of[u]]);
    if (with_prior >= 2) {
      gauge.push_back(std::string(frame) + " frame: fixed by the survey priors of " +
                      std::to_string(with_prior) + " points");
      return;
    }
    const int first_index = block_of[used[0]];
    ParamBlock& first = blocks_[first_index];
    const bool z_free = Solved(first, 2);
    first.basis = SubsetBasis(3, {false, false, z_free});
    gauge_fixed[first_index] = true;
    std::string text = first.name + " keeps its initial x, y";
    const Eigen::Vector2d p0(first.value[0], first.value[1]);
    for (size_t k = 1; k < used.size(); ++k) {
      const int second_index = block_of[used[k]];
      ParamBlock& second = blocks_[second_index];
      const Eigen::Vector2d d = Eigen::Vector2d(second.value[0], second.value[1]) - p0;
      if (d.norm() < 1e-9) continue;
      const Eigen::Vector2d u = d.normalized();
      const bool z2 = Solved(second, 2);
      Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3, z2 ? 2 : 1);
      b(0, 0) = u.x();
      b(1, 0) = u.y();
      if (z2) b(2, 1) = 1.0;
      second.basis = b;
      gauge_fixed[second_index] = true;
      text += " and " + second.name + " stays on its initial bearing from it (" +
              Fmt("%.4g", RadToDeg(std::atan2(u.y(), u.x()))) + " deg)";
      break;
    }
    gauge.push_back(std::string(frame) + " frame: " + text);
  };
  if (self_calibration_ && solve.anchors) fix_frame(anchors_used, anchor_block_, "local");
  if (self_calibration_ && solve.attachments)
    fix_frame(attachments_used, attachment_block_, "machine");
  if (solve.anchors_z && solve.attachments_z) {
    bool z_prior = false;
    for (int a : anchors_used) z_prior = z_prior || blocks_[anchor_block_[a]].prior_sigma[2] > 0;
    if (!z_prior) {
      ParamBlock& first = blocks_[anchor_block_[anchors_used[0]]];
      const Eigen::MatrixXd b = first.basis;
      Eigen::MatrixXd nb(3, 0);  // drop the z direction
      for (int c = 0; c < b.cols(); ++c)
        if (b(2, c) == 0.0) {
          nb.conservativeResize(3, nb.cols() + 1);
          nb.col(nb.cols() - 1) = b.col(c);
        }
      first.basis = nb;
      gauge.push_back("heights: " + first.name +
                      " keeps its initial z (only height differences reach a cable)");
    }
  }
  // Endpoint terms: a transducer sees only the sum of its anchor's and its
  // attachment's, so in each connected group the last term in the order of
  // use (anchors, then attachments), which the others already span, is held
  // at 0.
  auto fix_endpoint_terms = [&](const std::vector<int>& anchor_term,
                                const std::vector<int>& attachment_term, const char* what) {
    const std::vector<int> group = EndpointGroups(layout_);
    const int na = static_cast<int>(layout_.anchors.size());
    std::vector<int> order, order_group;  // the terms' blocks and groups, in the order of use
    for (int a : anchors_used) {
      order.push_back(anchor_term[a]);
      order_group.push_back(group[a]);
    }
    for (int b : attachments_used) {
      order.push_back(attachment_term[b]);
      order_group.push_back(group[na + b]);
    }
    std::vector<size_t> last(group.size(), 0);  // per group: its last term's position
    for (size_t k = 0; k < order.size(); ++k) last[order_group[k]] = k;
    std::string held;
    for (size_t k = 0; k < order.size(); ++k) {
      if (last[order_group[k]] != k) continue;
      ParamBlock& b = blocks_[order[k]];
      b.basis = SubsetBasis(1, {false});
      gauge_fixed[order[k]] = true;
      held += (held.empty() ? "" : ", ") + b.name;
    }
    if (!held.empty())
      gauge.push_back(std::string(what) + " terms: " + held +
                      " held at 0 (a transducer sees only the sum of its anchor's and its "
                      "attachment's)");
  };
  if (solve.endpoint_zero_length)
    fix_endpoint_terms(anchor_zero_block_, attachment_zero_block_, "zero_length");
  if (solve.endpoint_scale) fix_endpoint_terms(anchor_scale_block_, attachment_scale_block_, "scale");
  for (size_t k = 0; k < gauge.size(); ++k) gauge_ += (k ? "; " : "") + gauge[k];

  for (int a : anchors_used) {
    blocks_[anchor_block_[a]].used = true;
    blocks_[anchor_zero_block_[a]].used = solve.endpoint_zero_length;
    blocks_[anchor_scale_block_[a]].used = solve.endpoint_scale;
  }
  for (int b : attachments_used) {
    blocks_[attachment_block_[b]].used = true;
    blocks_[bias_block_[b]].used = true;
    blocks_[attachment_zero_block_[b]].used = solve.endpoint_zero_length;
    blocks_[attachment_scale_block_[b]].used = solve.endpoint_scale;
  }
  for (int k : zero_block_) blocks_[k].used = true;
  for (int k : scale_block_) blocks_[k].used = true;
  blocks_[dt_block_].used = timed_;

  // Considered directions: coordinates with a prior > 0 that are not solved
  // (and not held by the gauge, which defines the frame).
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    ParamBlock& b = blocks_[bi];
    std::vector<bool> consider(b.value.size(), false);
    for (int i = 0; i < static_cast<int>(b.value.size()); ++i)
      consider[i] = b.used && !gauge_fixed[bi] && !Solved(b, i) && b.prior_sigma[i] > 0;
    b.consider = SubsetBasis(static_cast<int>(b.value.size()), consider);
  }
  for (ParamBlock& b : blocks_) {
    if (!b.used) continue;
    b.first_column = num_calib_columns_;
    num_calib_columns_ += b.tangent();
  }
  for (ParamBlock& b : blocks_) {
    if (!b.used) continue;
    b.first_consider = num_calib_columns_ + num_consider_columns_;
    num_consider_columns_ += b.considered();
  }
  return Status::Ok();
}

Status Calibrator::SelectRows() {
  const int m = layout_.num_transducers();
  const int min_readings = self_calibration_ ? 3 : 1;
  double t_lo = -std::numeric_limits<double>::infinity(), t_hi = -t_lo;
  if (!self_calibration_) {
    const double margin = timed_ ? options_.max_time_offset_s : 0.0;
    t_lo = truth_->t.front() + margin - layout_.time_offset_s;
    t_hi = truth_->t.back() - margin - layout_.time_offset_s;
  }
  // The rows of a log with enough readings, inside [lo, hi].
  auto usable = [m](const ReadingsLog& log, int least, double lo, double hi) {
    std::vector<int> rows;
    for (int r = 0; r < log.num_rows(); ++r) {
      int valid = 0;
      for (int i = 0; i < m; ++i) valid += std::isfinite(log.readings[r][i]);
      if (valid < least) continue;
      if (log.t[r] < lo || log.t[r] > hi) continue;
      rows.push_back(r);
    }
    return rows;
  };
  const std::vector<int> eligible = usable(log_, min_readings, t_lo, t_hi);
  if (eligible.empty())
    return Status(StatusCode::kNotIdentifiable,
                  log_.source + ": no usable rows (" +
                      (self_calibration_ ? std::string("each needs at least 3 readings")
                                         : std::string("each needs a reading and a truth "
                                                       "pose at its time")) +
                      ")");
  const int max_rows =
      self_calibration_ ? options_.max_rows_self_calibration : options_.max_rows_with_truth;
  auto subsample = [](const std::vector<int>& rows, int most) {
    if (static_cast<int>(rows.size()) <= most || most < 2) return rows;
    std::vector<int> out;
    for (int j = 0; j < most; ++j)
      out.push_back(rows[static_cast<size_t>(
          std::llround(static_cast<double>(j) * (rows.size() - 1) / (most - 1)))]);
    return out;
  };
  // (unsurveyed, index) of every row used; with unsurveyed rows all of them
  // in time order (the correlation time reads the rows as one time series).
  std::vector<std::pair<bool, int>> chosen;
  for (int r : subsample(eligible, max_rows)) chosen.emplace_back(false, r);
  if (mixed_) {
    const ReadingsLog& u = *options_.unsurveyed;
    const double inf = std::numeric_limits<double>::infinity();
    for (int r : subsample(usable(u, 3, -inf, inf), options_.max_rows_self_calibration))
      chosen.emplace_back(true, r);
    std::stable_sort(chosen.begin(), chosen.end(), [&](const auto& a, const auto& b) {
      return (a.first ? u.t[a.second] : log_.t[a.second]) <
             (b.first ? u.t[b.second] : log_.t[b.second]);
    });
  }
  for (const auto& [unsurveyed, r] : chosen) {
    Row row;
    row.log_index = r;
    row.unsurveyed = unsurveyed;
    const ReadingsLog& log = LogOf(row);
    row.t = log.t[r];
    row.pose_basis = FreePose(row) ? Eigen::MatrixXd::Identity(3, 3) : Eigen::MatrixXd(3, 0);
    if (!FreePose(row) && !timed_) {
      Pose2 p;
      InterpolateTruth(*truth_, row.t + layout_.time_offset_s, &p);
      row.pose[0] = p.x;
      row.pose[1] = p.y;
      row.pose[2] = p.heading_rad;
    }
    const int row_index = static_cast<int>(rows_.size());
    rows_.push_back(row);
    result_.unsurveyed_rows_used += unsurveyed;
    for (int i = 0; i < m; ++i)
      if (std::isfinite(log.readings[r][i]))
        measurements_.push_back({row_index, i, log.readings[r][i], true});
  }
  // One anchor solved in self-calibration: fix the first pose's heading.
  if (self_calibration_ && options_.solve.anchors) {
    int anchors_used = 0;
    for (size_t a = 0; a < layout_.anchors.size(); ++a)
      anchors_used += blocks_[anchor_block_[a]].used;
    if (anchors_used < 2) {
      rows_[0].pose_basis = SubsetBasis(3, {true, true, false});
      gauge_ +=
          std::string(gauge_.empty() ? "" : "; ") + "the first pose keeps its initial heading";
    }
  }
  for (Row& row : rows_) {
    row.first_column = num_pose_columns_;
    num_pose_columns_ += static_cast<int>(row.pose_basis.cols());
  }
  // RMS speed of the truth at the rows: how a time offset turns into length.
  if (!self_calibration_ && truth_->num_rows() >= 2) {
    double sum = 0.0;
    int n = 0;
    for (const Row& row : rows_) {
      const double t = row.t + layout_.time_offset_s;
      const double h = 0.05;
      Pose2 a, b;
      if (InterpolateTruth(*truth_, t - h, &a) && InterpolateTruth(*truth_, t + h, &b)) {
        sum += (b.Translation() - a.Translation()).squaredNorm() / (4 * h * h);
        ++n;
      }
    }
    rms_speed_ = n ? std::sqrt(sum / n) : 0.0;
  }
  result_.rows_in_log = log_.num_rows() + (mixed_ ? options_.unsurveyed->num_rows() : 0);
  result_.rows_used = static_cast<int>(rows_.size());
  return Status::Ok();
}

Status Calibrator::InitialSelfCalibrationPoses() {
  // The first-to-second anchor line's right side is the machine's (IC 9254):
  // it breaks mirror ties of the global fit.
  const Eigen::Vector2d a0 = layout_.AnchorOf(0).head<2>();
  Eigen::Vector2d right = Eigen::Vector2d::UnitX();
  for (const Anchor& a : layout_.anchors) {
    const Eigen::Vector2d d = a.xyz_local.head<2>() - a0;
    if (d.norm() > 1e-9) {
      right = Eigen::Vector2d(d.y(), -d.x()).normalized();
      break;
    }
  }
  RobustFit fit(layout_);
  RobustFit::Options fit_options;
  fit_options.loss = RobustLoss::kHuber;
  fit_options.loss_scale_sigmas = options_.huber_sigmas;
  fit_options.max_iterations = 60;
  std::vector<uint8_t> used(layout_.num_transducers());
  // Every row: the global fit (no start needed), and the local fit from the
  // previous row's pose (or options.initial_pose for the first); the lower
  // robust cost wins.
  std::optional<Pose2> start = options_.initial_pose;
  for (Row& row : rows_) {
    if (!FreePose(row)) continue;  // surveyed: the truth's pose
    const Eigen::VectorXd& readings = LogOf(row).readings[row.log_index];
    for (int i = 0; i < readings.size(); ++i) used[i] = std::isfinite(readings[i]);
    RobustFit::Result r = fit.SolveGlobal(readings, used, fit_options, right);
    if (start) {
      const RobustFit::Result local = fit.Solve(readings, used, *start, fit_options);
      if (local.ok && (!r.ok || local.cost < r.cost)) r = local;
    }
    if (!r.ok)
      return Status(
          StatusCode::kNotConverged,
          LogOf(row).source + ": no initial pose fits the readings at t=" + Significant(row.t, 6));
    row.pose[0] = r.pose.x;
    row.pose[1] = r.pose.y;
    row.pose[2] = r.pose.heading_rad;
    start = r.pose;
  }
  return Status::Ok();
}

void Calibrator::CurrentPose(const Row& row, double pose[3]) const {
  if (!timed_) {
    pose[0] = row.pose[0];
    pose[1] = row.pose[1];
    pose[2] = row.pose[2];
    return;
  }
  Pose2 p;
  const double dt = blocks_[dt_block_].value[0];
  double tq = row.t + dt;
  tq = std::min(std::max(tq, truth_->t.front()), truth_->t.back());
  InterpolateTruth(*truth_, tq, &p);
  pose[0] = p.x;
  pose[1] = p.y;
  pose[2] = p.heading_rad;
}

std::array<int, 3> Calibrator::ZeroBlocks(int transducer) const {
  const Transducer& t = layout_.transducers[transducer];
  return {zero_block_[transducer], anchor_zero_block_[t.anchor],
          attachment_zero_block_[t.attachment]};
}

std::array<int, 3> Calibrator::ScaleBlocks(int transducer) const {
  const Transducer& t = layout_.transducers[transducer];
  return {scale_block_[transducer], anchor_scale_block_[t.anchor],
          attachment_scale_block_[t.attachment]};
}

double Calibrator::ZeroLength(int transducer) const {
  const std::array<int, 3> k = ZeroBlocks(transducer);
  return blocks_[k[0]].value[0] + blocks_[k[1]].value[0] + blocks_[k[2]].value[0];
}

double Calibrator::Scale(int transducer) const {
  const std::array<int, 3> k = ScaleBlocks(transducer);
  return blocks_[k[0]].value[0] + blocks_[k[1]].value[0] + blocks_[k[2]].value[0];
}

double Calibrator::Distance(int transducer, const double pose[3]) const {
  const Transducer& t = layout_.transducers[transducer];
  return ModelDistance(pose, blocks_[anchor_block_[t.anchor]].value.data(),
                       blocks_[attachment_block_[t.attachment]].value.data(),
                       blocks_[bias_block_[t.attachment]].value.data());
}

double Calibrator::NormalizedResidual(const Measurement& m) const {
  const Transducer& t = layout_.transducers[m.transducer];
  double pose[3];
  CurrentPose(rows_[m.row], pose);
  const double d = Distance(m.transducer, pose);
  return (d - ZeroLength(m.transducer) - Scale(m.transducer) * m.reading) / t.sigma;
}

double Calibrator::PriorChi2(int* num_priors) const {
  double chi2 = 0.0;
  *num_priors = 0;
  for (const ParamBlock& b : blocks_) {
    if (!b.used) continue;
    const std::vector<double> w = PriorWeights(b);
    for (size_t k = 0; k < w.size(); ++k) {
      if (w[k] == 0.0) continue;
      const double e = w[k] * (b.value[k] - b.initial[k]);
      chi2 += e * e;
      ++*num_priors;
    }
  }
  return chi2;
}

void Calibrator::SolvePass(bool robust, ceres::Solver::Summary* summary) {
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  // The loss sees the weighted residuals: its threshold is in weighted sigmas.
  ceres::LossFunction* loss =
      robust ? new ceres::HuberLoss(options_.huber_sigmas * data_weight_) : nullptr;
  bool loss_used = false;
  for (const Measurement& m : measurements_) {
    if (!m.active) continue;
    const Transducer& t = layout_.transducers[m.transducer];
    Row& row = rows_[m.row];
    std::vector<double*> params = {timed_ ? blocks_[dt_block_].value.data() : row.pose,
                                   blocks_[anchor_block_[t.anchor]].value.data(),
                                   blocks_[attachment_block_[t.attachment]].value.data()};
    for (int k : ZeroBlocks(m.transducer)) params.push_back(blocks_[k].value.data());
    for (int k : ScaleBlocks(m.transducer)) params.push_back(blocks_[k].value.data());
    params.push_back(blocks_[bias_block_[t.attachment]].value.data());
    if (timed_) {
      problem.AddResidualBlock(new TimedCostFunction(new TimedReadingCost{truth_, row.t, m.reading,
                                                                          data_weight_ / t.sigma}),
                               loss, params);
    } else {
      problem.AddResidualBlock(
          new ReadingCostFunction(new ReadingCost{m.reading, data_weight_ / t.sigma}), loss,
          params);
    }
    loss_used = loss_used || loss != nullptr;
  }
  if (loss && !loss_used) delete loss;
  // Survey priors (no loss: a prior is not an outlier).
  for (ParamBlock& b : blocks_) {
    if (!problem.HasParameterBlock(b.value.data())) continue;
    const std::vector<double> w = PriorWeights(b);
    if (std::all_of(w.begin(), w.end(), [](double v) { return v == 0.0; })) continue;
    problem.AddResidualBlock(new PriorCost(b.initial, w), nullptr, b.value.data());
  }
  for (ParamBlock& b : blocks_) {
    if (!problem.HasParameterBlock(b.value.data())) continue;
    const int ambient = static_cast<int>(b.value.size());
    if (b.tangent() == 0) {
      problem.SetParameterBlockConstant(b.value.data());
    } else if (b.tangent() < ambient) {
      problem.SetManifold(b.value.data(), new LinearManifold(b.basis));
    }
  }
  if (!timed_) {
    for (Row& row : rows_) {
      if (!problem.HasParameterBlock(row.pose)) continue;
      if (row.pose_basis.cols() == 0)
        problem.SetParameterBlockConstant(row.pose);
      else if (row.pose_basis.cols() < 3)
        problem.SetManifold(row.pose, new LinearManifold(row.pose_basis));
    }
  }
  if (num_calib_columns_ == 0 && num_pose_columns_ == 0 && !timed_) return;  // nothing free
  solver_called_ = true;
  ceres::Solver::Options solver_options;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.linear_solver_type =
      AnyFreePoses() ? ceres::DENSE_SCHUR : ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.function_tolerance = 1e-10;
  solver_options.parameter_tolerance = 1e-10;
  ceres::Solve(solver_options, &problem, summary);
}

void Calibrator::SolveWithOutlierRejection(ceres::Solver::Summary* summary) {
  for (Measurement& m : measurements_) m.active = true;
  // Nothing free (the layout as it is, surveyed poses): no fit, and no
  // reading is judged against a model that was not fitted.
  if (num_calib_columns_ == 0 && num_pose_columns_ == 0 && !timed_) return;
  SolvePass(true, summary);
  for (int round = 0; round < 3; ++round) {
    bool changed = false;
    for (Measurement& m : measurements_) {
      const bool inlier = std::fabs(NormalizedResidual(m)) <= options_.outlier_sigmas;
      if (inlier != m.active) changed = true;
      m.active = inlier;
    }
    // A row whose pose is solved needs three readings for it.
    if (AnyFreePoses()) {
      std::vector<int> count(rows_.size(), 0);
      for (const Measurement& m : measurements_) count[m.row] += m.active;
      for (Measurement& m : measurements_)
        if (count[m.row] < 3 && m.active && FreePose(rows_[m.row])) {
          m.active = false;
          changed = true;
        }
    }
    if (!changed && round > 0) break;
    SolvePass(false, summary);
  }
}

void Calibrator::MeasurementJacobian(int transducer, const double pose[3], double reading, double t,
                                     Eigen::RowVectorXd* j_calib, Eigen::RowVector3d* j_pose,
                                     double* residual) const {
  const Transducer& tr = layout_.transducers[transducer];
  const std::array<int, 3> zero = ZeroBlocks(transducer), scale = ScaleBlocks(transducer);
  const ParamBlock* parts[kCostBlocks] = {nullptr,
                                          &blocks_[anchor_block_[tr.anchor]],
                                          &blocks_[attachment_block_[tr.attachment]],
                                          &blocks_[zero[0]],
                                          &blocks_[zero[1]],
                                          &blocks_[zero[2]],
                                          &blocks_[scale[0]],
                                          &blocks_[scale[1]],
                                          &blocks_[scale[2]],
                                          &blocks_[bias_block_[tr.attachment]]};
  double pose_copy[3] = {pose[0], pose[1], pose[2]};
  const double* params[kCostBlocks];
  params[0] = timed_ ? blocks_[dt_block_].value.data() : pose_copy;
  if (timed_) parts[0] = &blocks_[dt_block_];
  for (int k = 1; k < kCostBlocks; ++k) params[k] = parts[k]->value.data();
  double J0[3], J1[3], J2[3], J3[kCostBlocks - 4], J9[2];
  double* jac[kCostBlocks] = {J0, J1, J2};
  for (int k = 3; k < kCostBlocks - 1; ++k) jac[k] = &J3[k - 3];
  jac[kCostBlocks - 1] = J9;
  if (timed_) {
    TimedCostFunction cf(new TimedReadingCost{truth_, t, reading, data_weight_ / tr.sigma});
    cf.Evaluate(params, residual, jac);
  } else {
    ReadingCostFunction cf(new ReadingCost{reading, data_weight_ / tr.sigma});
    cf.Evaluate(params, residual, jac);
  }
  j_calib->setZero(num_calib_columns_ + num_consider_columns_);
  for (int k = 0; k < kCostBlocks; ++k) {
    const ParamBlock* b = parts[k];
    if (b == nullptr) continue;
    const int ambient = static_cast<int>(b->value.size());
    Eigen::Map<const Eigen::RowVectorXd> ja(jac[k], ambient);
    if (b->tangent() > 0) j_calib->segment(b->first_column, b->tangent()) += ja * b->basis;
    if (b->considered() > 0)
      j_calib->segment(b->first_consider, b->considered()) += ja * b->consider;
  }
  if (j_pose) {
    if (timed_)
      j_pose->setZero();
    else
      *j_pose = Eigen::Map<const Eigen::RowVector3d>(J0);
  }
}

Eigen::MatrixXd Calibrator::PriorInformation() const {
  const int C = num_calib_columns_;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(C, C);
  for (const ParamBlock& b : blocks_) {
    if (!b.used || b.tangent() == 0) continue;
    const std::vector<double> w = PriorWeights(b);
    Eigen::VectorXd w2(w.size());
    for (size_t k = 0; k < w.size(); ++k) w2[k] = w[k] * w[k];
    P.block(b.first_column, b.first_column, b.tangent(), b.tangent()) +=
        b.basis.transpose() * w2.asDiagonal() * b.basis;
  }
  return P;
}

Information Calibrator::ComputeInformation() const {
  const int C = num_calib_columns_ + num_consider_columns_;
  Information info;
  info.data = Eigen::MatrixXd::Zero(C, C);
  std::vector<Eigen::MatrixXd> Hcp(rows_.size()), Hpp(rows_.size());
  for (size_t r = 0; r < rows_.size(); ++r) {
    const int p = static_cast<int>(rows_[r].pose_basis.cols());
    Hcp[r] = Eigen::MatrixXd::Zero(C, p);
    Hpp[r] = Eigen::MatrixXd::Zero(p, p);
  }
  Eigen::RowVectorXd jc;
  Eigen::RowVector3d jp;
  for (const Measurement& m : measurements_) {
    if (!m.active) continue;
    const Row& row = rows_[m.row];
    double residual;
    MeasurementJacobian(m.transducer, row.pose, m.reading, row.t, &jc, &jp, &residual);
    info.data.noalias() += jc.transpose() * jc;
    if (row.pose_basis.cols() > 0) {
      const Eigen::RowVectorXd jpt = jp * row.pose_basis;
      Hcp[m.row].noalias() += jc.transpose() * jpt;
      Hpp[m.row].noalias() += jpt.transpose() * jpt;
    }
  }
  for (size_t r = 0; r < rows_.size(); ++r) {
    if (Hpp[r].cols() == 0) continue;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hpp[r]);
    const double max_eig = es.eigenvalues().maxCoeff();
    if (!(es.eigenvalues().minCoeff() > 1e-10 * std::max(max_eig, 1e-300))) {
      info.singular_poses.push_back("t=" + Significant(rows_[r].t, 6));
      continue;
    }
    info.data.noalias() -= Hcp[r] * es.eigenvectors() *
                           es.eigenvalues().cwiseInverse().asDiagonal() *
                           es.eigenvectors().transpose() * Hcp[r].transpose();
  }
  info.with_priors = info.data;
  info.with_priors.topLeftCorner(num_calib_columns_, num_calib_columns_) += PriorInformation();
  info.S = info.with_priors.topLeftCorner(num_calib_columns_, num_calib_columns_);
  return info;
}

std::string Calibrator::ColumnName(int column) const {
  for (const ParamBlock& b : blocks_) {
    if (!b.used || column < b.first_column || column >= b.first_column + b.tangent()) continue;
    const Eigen::VectorXd dir = b.basis.col(column - b.first_column);
    int nonzero = 0, which = 0;
    for (int i = 0; i < dir.size(); ++i)
      if (dir[i] != 0.0) {
        ++nonzero;
        which = i;
      }
    if (b.coords.size() == 1) return b.name + (b.coords[0].empty() ? "" : "." + b.coords[0]);
    if (nonzero == 1) return b.name + "." + b.coords[which];
    return b.name + ".xy (along its gauge bearing)";
  }
  return "?";
}

double Calibrator::LengthEquivalent(int column) const {
  for (const ParamBlock& b : blocks_) {
    if (!b.used || column < b.first_column || column >= b.first_column + b.tangent()) continue;
    if (b.kind == LayoutParameter::Kind::kScale && b.endpoint) {
      double range = 0.0;  // the longest of the transducers the term reaches
      for (const Transducer& t : layout_.transducers)
        if ((b.of_attachment ? t.attachment : t.anchor) == b.index)
          range = std::max(range, t.range);
      return range;
    }
    if (b.kind == LayoutParameter::Kind::kScale) return layout_.transducers[b.index].range;
    if (b.kind == LayoutParameter::Kind::kTimeOffset) return rms_speed_;
    return 1.0;
  }
  return 1.0;
}

Eigen::MatrixXd Calibrator::CandidateInformation(const Pose2& pose) const {
  const int C = num_calib_columns_;
  Eigen::MatrixXd Hcc = Eigen::MatrixXd::Zero(C, C);
  Eigen::MatrixXd Hcp = Eigen::MatrixXd::Zero(C, 3);
  Eigen::Matrix3d Hpp = Eigen::Matrix3d::Zero();
  const double p[3] = {pose.x, pose.y, pose.heading_rad};
  Eigen::RowVectorXd jc;
  Eigen::RowVector3d jp;
  for (int i = 0; i < layout_.num_transducers(); ++i) {
    double residual;
    MeasurementJacobian(i, p, 0.0, 0.0, &jc, &jp, &residual);
    const Eigen::RowVectorXd js = jc.head(C);
    Hcc += js.transpose() * js;
    Hcp += js.transpose() * jp;
    Hpp += jp.transpose() * jp;
  }
  if (!self_calibration_) return Hcc;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Hpp);
  if (!(es.eigenvalues().minCoeff() > 1e-10 * es.eigenvalues().maxCoeff()))
    return Eigen::MatrixXd::Zero(C, C);
  return Hcc - Hcp * es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                   es.eigenvectors().transpose() * Hcp.transpose();
}

bool Calibrator::Reachable(const Pose2& p) const {
  for (int k = 0; k < layout_.num_transducers(); ++k) {
    const Transducer& t = layout_.transducers[k];
    const double pose[3] = {p.x, p.y, p.heading_rad};
    const double reading = (Distance(k, pose) - ZeroLength(k)) / Scale(k);
    if (!(reading >= 0 && reading <= t.range)) return false;
  }
  return true;
}

void Calibrator::Predict(const Eigen::MatrixXd& S, const Eigen::VectorXd& d, Eigen::VectorXd* sd,
                         double* min_eig) const {
  const Eigen::MatrixXd n = d.asDiagonal() * S * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(n);
  *min_eig = es.eigenvalues().minCoeff();
  sd->resize(S.rows());
  if (!(*min_eig > options_.rank_tolerance)) {
    sd->setConstant(kNaN);
    return;
  }
  const Eigen::MatrixXd cov = d.asDiagonal() *
                              (es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                               es.eigenvectors().transpose()) *
                              d.asDiagonal();
  *sd = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
}

std::vector<Pose2> Calibrator::SuggestPoses(const Eigen::MatrixXd& S0) const {
  // Candidate poses: a grid over (and around) the poses of the log, headings
  // turned from their mean. Greedy: add the pose that most raises the smallest
  // eigenvalue of the normalised information, up to four poses.
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300, c = 0, s = 0;
  for (const Row& row : rows_) {
    double p[3];
    CurrentPose(row, p);
    x_lo = std::min(x_lo, p[0]);
    x_hi = std::max(x_hi, p[0]);
    y_lo = std::min(y_lo, p[1]);
    y_hi = std::max(y_hi, p[1]);
    c += std::cos(p[2]);
    s += std::sin(p[2]);
  }
  const double mean_heading = std::atan2(s, c);
  double spread = 0;
  for (const Attachment& a : layout_.attachments)
    for (const Attachment& b : layout_.attachments)
      spread = std::max(spread, (a.xyz_machine - b.xyz_machine).head<2>().norm());
  const double extent = std::max({x_hi - x_lo, y_hi - y_lo, spread, 1e-3});
  std::vector<Pose2> candidates;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      for (double dh : {-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0}) {
        const Pose2 p(x_lo - 0.5 * extent + (x_hi - x_lo + extent) * i / 4.0,
                      y_lo - 0.5 * extent + (y_hi - y_lo + extent) * j / 4.0,
                      WrapAngle(mean_heading + DegToRad(dh)));
        if (Reachable(p)) candidates.push_back(p);
      }
  std::vector<Pose2> chosen;
  if (candidates.empty() || S0.rows() == 0) return chosen;
  std::vector<Eigen::MatrixXd> infos;
  for (const Pose2& p : candidates) infos.push_back(CandidateInformation(p));
  Eigen::MatrixXd S = S0;
  // Normalisation from the information the candidates could add at most.
  Eigen::VectorXd total = S0.diagonal();
  for (const Eigen::MatrixXd& h : infos) total += h.diagonal();
  Eigen::VectorXd d(total.size());
  for (int i = 0; i < total.size(); ++i) d[i] = total[i] > 0 ? 1.0 / std::sqrt(total[i]) : 1.0;
  double current = MinNormalizedEigen(S, d);
  for (int round = 0; round < 4; ++round) {
    int best = -1;
    double best_value = current;
    for (size_t k = 0; k < candidates.size(); ++k) {
      const double v = MinNormalizedEigen(S + infos[k], d);
      if (v > best_value * (1 + 1e-6) + 1e-15) {
        best_value = v;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) break;
    chosen.push_back(candidates[best]);
    S += infos[best];
    current = best_value;
    if (current > 1e3 * options_.rank_tolerance) break;
  }
  return chosen;
}

GeometricCalibrationResult Calibrator::Refuse(const Information& info,
                                              const std::vector<int>& bad_columns,
                                              const std::string& why) {
  GeometricCalibrationResult r = result_;
  r.layout = layout_;
  r.parameters.clear();
  r.gauge = gauge_;
  for (int c : bad_columns) {
    const std::string n = ColumnName(c);
    if (std::find(r.unidentified.begin(), r.unidentified.end(), n) == r.unidentified.end())
      r.unidentified.push_back(n);
  }
  std::string names;
  for (size_t k = 0; k < r.unidentified.size() && k < 24; ++k)
    names += (k ? ", " : "") + r.unidentified[k];
  if (r.unidentified.size() > 24)
    names += ", ... (" + std::to_string(r.unidentified.size()) + " in all)";
  std::string message = "the data cannot identify " + (names.empty() ? "the request" : names) +
                        " (--solve=" + options_.solve.ToString() + "): " + why;
  if (!info.singular_poses.empty())
    message += "; " + std::to_string(info.singular_poses.size()) +
               " row pose(s) undetermined by their own readings, first at " +
               info.singular_poses[0];
  r.suggested_poses = SuggestPoses(info.S);
  if (r.suggested_poses.empty()) {
    message +=
        "; no reachable planar pose adds this information: survey these values (priors "
        "xyz_sigma, zero_length_sigma, scale_sigma), fix them in the layout, or drop them from "
        "--solve";
  } else {
    message += "; poses that would help (x, y, heading_deg):";
    for (const Pose2& p : r.suggested_poses)
      message += " (" + Significant(p.x, 3) + ", " + Significant(p.y, 3) + ", " +
                 Significant(RadToDeg(p.heading_rad), 3) + ")";
    message +=
        ", and in general poses spread over the workspace with the heading varied; or survey "
        "priors for them";
  }
  r.status = Status(StatusCode::kNotIdentifiable, message);
  return r;
}

int Calibrator::CountDistinctPoses(bool free_only) {
  std::vector<double> sigmas;
  for (const Transducer& t : layout_.transducers) sigmas.push_back(t.sigma);
  std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
  distinct_separation_ = options_.distinct_pose_separation > 0 ? options_.distinct_pose_separation
                                                               : 10.0 * sigmas[sigmas.size() / 2];
  double lever = 0;
  for (const Attachment& a : layout_.attachments)
    lever = std::max(lever, a.xyz_machine.head<2>().norm());
  if (lever <= 0) lever = 1.0;
  std::vector<Eigen::Vector3d> centers;
  for (const Row& row : rows_) {
    if (free_only && !FreePose(row)) continue;
    double p[3];
    CurrentPose(row, p);
    const Eigen::Vector3d v(p[0], p[1], p[2] * lever);
    bool found = false;
    for (const Eigen::Vector3d& c : centers)
      if ((c - v).cwiseAbs().maxCoeff() <= distinct_separation_) {
        found = true;
        break;
      }
    if (!found) centers.push_back(v);
  }
  return static_cast<int>(centers.size());
}

double Calibrator::CorrelationRows() const {
  // Per transducer: the residual series over the rows (time order), NaN where
  // a reading is missing or an outlier; its integrated autocorrelation time
  // 1 + 2 sum_k rho_k, the sum stopped at the first lag whose rho is within
  // the noise of an estimate from that many pairs (2 / sqrt(pairs)).
  const int R = static_cast<int>(rows_.size());
  const int m = layout_.num_transducers();
  std::vector<std::vector<double>> e(m, std::vector<double>(R, kNaN));
  for (const Measurement& ms : measurements_)
    if (ms.active) e[ms.transducer][ms.row] = NormalizedResidual(ms);
  std::vector<double> taus;
  for (int i = 0; i < m; ++i) {
    double mean = 0.0, var = 0.0;
    int n = 0;
    for (double v : e[i])
      if (std::isfinite(v)) {
        mean += v;
        ++n;
      }
    if (n < 20) continue;
    mean /= n;
    for (double v : e[i])
      if (std::isfinite(v)) var += (v - mean) * (v - mean);
    var /= n;
    if (!(var > 0)) continue;
    double tau = 1.0;
    for (int k = 1; k < R / 4; ++k) {
      double c = 0.0;
      int pairs = 0;
      for (int r = 0; r + k < R; ++r) {
        const double a = e[i][r], b = e[i][r + k];
        if (std::isfinite(a) && std::isfinite(b)) {
          c += (a - mean) * (b - mean);
          ++pairs;
        }
      }
      if (pairs < 10) break;
      const double rho = c / pairs / var;
      if (rho < 2.0 / std::sqrt(static_cast<double>(pairs))) break;
      tau += 2.0 * rho;
    }
    taus.push_back(tau);
  }
  if (taus.empty()) return 1.0;
  std::nth_element(taus.begin(), taus.begin() + taus.size() / 2, taus.end());
  return taus[taus.size() / 2];
}

CalibrationRegion Calibrator::Region() const {
  CalibrationRegion region;
  std::vector<Eigen::Vector2d> points;
  std::vector<double> headings_deg;
  for (const Row& row : rows_) {
    if (row.unsurveyed && row.pose_basis.cols() == 0) continue;  // every reading dropped
    double p[3];
    CurrentPose(row, p);
    points.emplace_back(p[0], p[1]);
    headings_deg.push_back(RadToDeg(WrapAngle(p[2])));
  }
  region.hull = ConvexHull(points);
  region.num_poses = static_cast<int>(rows_.size());
  // The shortest arc holding every heading: the complement of the largest
  // gap between neighbours on the circle.
  std::sort(headings_deg.begin(), headings_deg.end());
  double largest_gap = 360.0 - (headings_deg.back() - headings_deg.front());
  size_t after_gap = 0;
  for (size_t k = 1; k < headings_deg.size(); ++k) {
    const double gap = headings_deg[k] - headings_deg[k - 1];
    if (gap > largest_gap) {
      largest_gap = gap;
      after_gap = k;
    }
  }
  region.heading_from_deg = headings_deg[after_gap];
  region.heading_to_deg = region.heading_from_deg + (360.0 - largest_gap);
  return region;
}

GeometricCalibrationResult Calibrator::Run() {
  result_.layout = layout_;
  Status s = ApplyHeightFromTruth();
  if (s.ok()) s = Setup();
  if (s.ok() && options_.solve.empty() && !allow_no_unknowns_)
    s = InvalidArgument("nothing to solve for (empty --solve list)");
  if (s.ok()) s = SelectRows();
  if (s.ok() && AnyFreePoses()) s = InitialSelfCalibrationPoses();
  if (!s.ok()) {
    result_.status = s;
    return result_;
  }
  result_.gauge = gauge_;
  auto active_count = [&] {
    int n = 0;
    for (const Measurement& m : measurements_) n += m.active;
    return n;
  };
  if (num_calib_columns_ == 0 && !allow_no_unknowns_) {
    result_.status = InvalidArgument(
        "nothing left to solve for after fixing the gauge and the numbers whose prior sigma is 0");
    return result_;
  }
  int num_priors = 0;
  PriorChi2(&num_priors);
  // Counting rule on distinct poses: rows at the same pose repeat the same
  // equations, so only distinct poses count (priors are equations too).
  const int unknowns = num_calib_columns_ + num_pose_columns_;
  const int distinct = CountDistinctPoses();
  const int rows = static_cast<int>(rows_.size());
  const int distinct_equations = static_cast<int>(std::llround(static_cast<double>(active_count()) *
                                                               distinct / std::max(rows, 1))) +
                                 num_priors;
  const int distinct_unknowns =
      num_calib_columns_ +
      (self_calibration_ ? 3 * distinct : mixed_ ? 3 * CountDistinctPoses(true) : 0);
  std::vector<int> all_columns;
  for (int c = 0; c < num_calib_columns_; ++c) all_columns.push_back(c);
  if (distinct < rows && distinct_equations <= distinct_unknowns) {
    return Refuse(ComputeInformation(), all_columns,
                  "the " + std::to_string(rows) + " rows hold only " + std::to_string(distinct) +
                      " distinct pose(s) (closer than " + Significant(distinct_separation_, 3) +
                      " " + LengthUnitName(layout_.units) + "), about " +
                      std::to_string(distinct_equations) + " independent readings for " +
                      std::to_string(distinct_unknowns) + " unknowns");
  }
  if (active_count() + num_priors <= unknowns) {
    return Refuse(ComputeInformation(), all_columns,
                  std::to_string(active_count()) + " readings for " + std::to_string(unknowns) +
                      " unknowns (" + std::to_string(num_calib_columns_) + " calibration + " +
                      std::to_string(num_pose_columns_) +
                      " pose); more poses are needed (FIELD_NOTES counting rule: "
                      "K (m - 3) >= 4m - 6, + m with zero lengths)");
  }

  // Robust pass, outlier rejection, plain refits; with estimate_sigma the
  // sigmas follow the residuals and the inliers are chosen again.
  ceres::Solver::Summary summary;
  SolveWithOutlierRejection(&summary);
  // Time-correlated reading errors carry less information than independent
  // ones: the readings' weight is divided by the residuals' correlation time
  // (in rows), so that the survey priors and the covariance are weighed
  // against what the data really hold.
  if (options_.correlated_errors && (num_calib_columns_ > 0 || num_pose_columns_ > 0)) {
    result_.correlation_rows = CorrelationRows();
    if (result_.correlation_rows > 1.0) {
      data_weight_ = 1.0 / std::sqrt(result_.correlation_rows);
      SolveWithOutlierRejection(&summary);
    }
  }
  auto fit_statistics = [&](double* chi2_data, int* dof) {
    int pose_unknowns = 0;
    std::vector<int> count(rows_.size(), 0);
    for (const Measurement& m : measurements_) count[m.row] += m.active;
    for (size_t r = 0; r < rows_.size(); ++r)
      if (count[r] > 0) pose_unknowns += static_cast<int>(rows_[r].pose_basis.cols());
    *chi2_data = 0.0;
    for (const Measurement& m : measurements_)
      if (m.active) *chi2_data += NormalizedResidual(m) * NormalizedResidual(m);
    int priors = 0;
    const double chi2_prior = PriorChi2(&priors);
    *dof = active_count() + priors - num_calib_columns_ - pose_unknowns;
    return *dof > 0 ? (*chi2_data + chi2_prior) / *dof : 1.0;
  };
  double chi2_data = 0.0;
  int dof = 0;
  double vf = fit_statistics(&chi2_data, &dof);
  if (options_.estimate_sigma) {
    for (int round = 0; round < 4 && dof > 0; ++round) {
      const double f = std::sqrt(vf);
      if (!(std::fabs(f - 1.0) > 0.005)) break;
      for (Transducer& t : layout_.transducers) t.sigma *= f;
      result_.sigma_factor *= f;
      SolveWithOutlierRejection(&summary);
      vf = fit_statistics(&chi2_data, &dof);
    }
  }
  int outliers = 0;
  for (const Measurement& m : measurements_) outliers += !m.active;
  result_.outliers = outliers;
  result_.readings_used = active_count();
  for (size_t r = 0; r < rows_.size(); ++r) {
    bool alive = false;
    for (const Measurement& m : measurements_)
      alive = alive || (m.row == static_cast<int>(r) && m.active);
    if (!alive) rows_[r].pose_basis.resize(3, 0);  // a dropped row adds no unknowns
  }
  result_.rms_normalized_residual =
      result_.readings_used ? std::sqrt(chi2_data / result_.readings_used) : 0.0;
  result_.variance_factor = vf;
  PriorChi2(&result_.num_priors);
  if (dof <= 0)
    return Refuse(ComputeInformation(), {},
                  "after dropping " + std::to_string(outliers) + " outlier readings, " +
                      std::to_string(result_.readings_used) + " readings remain for " +
                      std::to_string(unknowns) + " unknowns");

  // Identifiability: information with the poses eliminated.
  Information info = ComputeInformation();
  const int C = num_calib_columns_;
  Eigen::MatrixXd Hss_inv = Eigen::MatrixXd::Zero(C, C);
  Eigen::VectorXd d(C);  // normalisation: 1 / sqrt of the information's diagonal
  if (C > 0) {
    std::vector<int> bad;
    Eigen::VectorXd diag = info.S.diagonal();
    const double max_diag = std::max(diag.maxCoeff(), 1e-300);
    for (int i = 0; i < C; ++i) {
      if (!(diag[i] > 1e-14 * max_diag)) {
        bad.push_back(i);
        d[i] = 0.0;
      } else {
        d[i] = 1.0 / std::sqrt(diag[i]);
      }
    }
    if (!bad.empty()) return Refuse(info, bad, "the readings do not depend on them at these poses");
    const Eigen::MatrixXd normalized = d.asDiagonal() * info.S * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(normalized);
    for (int k = 0; k < C; ++k) {
      if (es.eigenvalues()[k] >= options_.rank_tolerance) continue;
      for (int i = 0; i < C; ++i)
        if (std::fabs(es.eigenvectors()(i, k)) > 0.2) bad.push_back(i);
    }
    if (!bad.empty() || !info.singular_poses.empty()) {
      std::sort(bad.begin(), bad.end());
      return Refuse(info, bad,
                    "their information is rank-deficient (smallest normalised eigenvalue " +
                        Significant(es.eigenvalues()[0], 2) +
                        "): they trade off against each other");
    }
  }
  // A survey prior the estimate left by more than outlier_sigmas of its
  // sigmas: the data contradict the survey (or the prior is in other units).
  {
    std::string contradicted;
    for (const ParamBlock& b : blocks_) {
      if (!b.used) continue;
      const std::vector<double> w = PriorWeights(b);
      for (size_t k = 0; k < w.size(); ++k) {
        if (w[k] == 0.0) continue;
        const double z = (b.value[k] - b.initial[k]) * w[k];
        if (std::fabs(z) <= options_.outlier_sigmas) continue;
        contradicted += std::string(contradicted.empty() ? "" : ", ") + b.name +
                        (b.coords[k].empty() ? "" : "." + b.coords[k]) + ": estimate " +
                        Significant(b.value[k], 6) + " is " + Significant(std::fabs(z), 3) +
                        " sigma from the surveyed " + Significant(b.initial[k], 6);
      }
    }
    if (!contradicted.empty()) {
      GeometricCalibrationResult r = result_;
      r.layout = layout_;
      r.status = InvalidArgument("the data contradict the survey prior of " + contradicted +
                                 " (more than " + Significant(options_.outlier_sigmas, 3) +
                                 " prior sigmas): check the survey and its units, or widen the "
                                 "prior");
      return r;
    }
  }
  // Covariance: the solved columns' (J^T J / s + priors)^-1, s the variance
  // factor when it is above 1 (the readings are then worse than their sigma
  // says; the priors keep theirs); then the considered columns' priors
  // carried through (delta_solved = -H_ss^-1 H_sc delta_considered).
  result_.covariance_scale = options_.scale_covariance_by_fit ? std::max(1.0, vf) : 1.0;
  Eigen::MatrixXd data_scaled = info.data / result_.covariance_scale;
  if (C > 0) {
    const Eigen::MatrixXd S_cov = data_scaled.topLeftCorner(C, C) + PriorInformation();
    const Eigen::MatrixXd n_cov = d.asDiagonal() * S_cov * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es_cov(n_cov);
    Hss_inv = d.asDiagonal() *
              (es_cov.eigenvectors() * es_cov.eigenvalues().cwiseInverse().asDiagonal() *
               es_cov.eigenvectors().transpose()) *
              d.asDiagonal();
  }
  const int K = num_consider_columns_;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(C + K, C + K);
  cov.topLeftCorner(C, C) = Hss_inv;
  if (K > 0) {
    Eigen::VectorXd prior_var(K);
    for (const ParamBlock& b : blocks_) {
      if (!b.used) continue;
      for (int c = 0; c < b.considered(); ++c) {
        int axis = 0;
        for (int i = 0; i < b.consider.rows(); ++i)
          if (b.consider(i, c) != 0.0) axis = i;
        prior_var[b.first_consider - C + c] = b.prior_sigma[axis] * b.prior_sigma[axis];
      }
    }
    if (C > 0) {
      const Eigen::MatrixXd gain = Hss_inv * data_scaled.block(0, C, C, K);  // C x K
      cov.topLeftCorner(C, C) += gain * prior_var.asDiagonal() * gain.transpose();
      cov.block(0, C, C, K) = -gain * prior_var.asDiagonal();
      cov.block(C, 0, K, C) = cov.block(0, C, C, K).transpose();
    }
    cov.bottomRightCorner(K, K) = prior_var.asDiagonal();
  }

  // Limits on the standard deviations, as lengths.
  std::vector<double> sigmas;
  for (const Transducer& t : layout_.transducers) sigmas.push_back(t.sigma);
  std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
  const double sigma_ref = sigmas[sigmas.size() / 2];
  const double length_limit = options_.max_std_dev_sigmas * sigma_ref;
  std::vector<CalibratedParameter> params;
  std::vector<int> too_loose;
  std::string loose_text;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const ParamBlock& b = blocks_[bi];
    if (!b.used || b.tangent() == 0) continue;
    const Eigen::MatrixXd block_cov =
        b.basis * cov.block(b.first_column, b.first_column, b.tangent(), b.tangent()) *
        b.basis.transpose();
    const double equivalent = LengthEquivalent(b.first_column);
    for (int i = 0; i < static_cast<int>(b.value.size()); ++i) {
      if (!Solved(b, i)) continue;
      CalibratedParameter p;
      p.name = b.coords[i].empty() ? b.name : b.name + "." + b.coords[i];
      p.initial = b.initial[i];
      p.value = b.value[i];
      p.std_dev = std::sqrt(std::max(block_cov(i, i), 0.0));
      p.prior_sigma = b.prior_sigma[i];
      // A limit in the parameter's own units. An endpoint term's share of a
      // sum is the gauge's choice: the sums are checked below.
      p.limit = equivalent > 0 && !b.endpoint ? length_limit / equivalent
                                              : std::numeric_limits<double>::infinity();
      if (p.prior_sigma > 0) p.limit = std::max(p.limit, p.prior_sigma);
      if (!(p.std_dev <= p.limit)) {
        for (int c = 0; c < b.tangent(); ++c)
          if (b.basis(i, c) != 0.0) too_loose.push_back(b.first_column + c);
        loose_text += (loose_text.empty() ? "" : ", ") + p.name + " +- " +
                      Significant(p.std_dev, 3) + " (limit " + Significant(p.limit, 3) + ")";
      }
      params.push_back(p);
    }
  }
  // What the layout carries from endpoint terms: each transducer's summed
  // zero length and scale, under the same limits.
  for (int i = 0; i < layout_.num_transducers(); ++i) {
    for (const bool zero : {true, false}) {
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(C);
      std::vector<int> columns;
      bool endpoint = false;
      for (int k : zero ? ZeroBlocks(i) : ScaleBlocks(i)) {
        const ParamBlock& b = blocks_[k];
        if (!b.used || b.tangent() == 0) continue;
        sum.segment(b.first_column, b.tangent()) += b.basis.row(0).transpose();
        endpoint = endpoint || b.endpoint;
        for (int c = 0; c < b.tangent(); ++c) columns.push_back(b.first_column + c);
      }
      if (!endpoint) continue;
      const double sd = std::sqrt(std::max(sum.dot(cov.topLeftCorner(C, C) * sum), 0.0));
      const double limit = zero ? length_limit : length_limit / layout_.transducers[i].range;
      if (sd <= limit) continue;
      too_loose.insert(too_loose.end(), columns.begin(), columns.end());
      loose_text += (loose_text.empty() ? "" : ", ") + layout_.transducers[i].id +
                    (zero ? ".zero_length" : ".scale") + " (the sum of its ends' terms) +- " +
                    Significant(sd, 3) + " (limit " + Significant(limit, 3) + ")";
    }
  }
  std::sort(too_loose.begin(), too_loose.end());
  too_loose.erase(std::unique(too_loose.begin(), too_loose.end()), too_loose.end());
  if (!too_loose.empty())
    return Refuse(info, too_loose,
                  "standard deviations above their limits: " + loose_text + "; a limit is " +
                      Significant(options_.max_std_dev_sigmas, 3) + " x the median sigma (" +
                      Significant(length_limit, 3) + " " + LengthUnitName(layout_.units) +
                      " as a length: a scale's std dev times its range, the time offset's "
                      "times the rows' RMS speed) or the parameter's prior if larger");

  // Accepted: the calibrated layout.
  GeometricCalibrationResult r = result_;
  r.status = Status::Ok();
  r.parameters = params;
  r.gauge = gauge_;
  Layout& out = r.layout;
  out = layout_;
  for (size_t a = 0; a < out.anchors.size(); ++a) {
    const std::vector<double>& v = blocks_[anchor_block_[a]].value;
    out.anchors[a].xyz_local = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  for (size_t b = 0; b < out.attachments.size(); ++b) {
    const std::vector<double>& v = blocks_[attachment_block_[b]].value;
    out.attachments[b].xyz_machine = Eigen::Vector3d(v[0], v[1], v[2]);
    const std::vector<double>& w = blocks_[bias_block_[b]].value;
    out.attachments[b].bearing_bias = Eigen::Vector2d(w[0], w[1]);
  }
  for (int i = 0; i < out.num_transducers(); ++i) {
    out.transducers[i].zero_length = ZeroLength(i);
    out.transducers[i].scale = Scale(i);
  }
  out.time_offset_s = blocks_[dt_block_].value[0];
  out.calibration_region = Region();
  // Covariance in layout numbers: every coordinate a solved or considered
  // direction moves (a transducer's zero length and scale through its own
  // number and its endpoint terms).
  {
    std::vector<LayoutParameter> which;
    std::vector<Eigen::RowVectorXd> map_rows;  // ambient coordinate <- tangent columns
    auto add_directions = [&](const ParamBlock& b, int i, Eigen::RowVectorXd* m) {
      if (!b.used) return;
      if (b.tangent() > 0) m->segment(b.first_column, b.tangent()) += b.basis.row(i);
      if (b.considered() > 0) m->segment(b.first_consider, b.considered()) += b.consider.row(i);
    };
    for (const ParamBlock& b : blocks_) {
      if (!b.used || b.endpoint) continue;
      for (int i = 0; i < static_cast<int>(b.value.size()); ++i) {
        Eigen::RowVectorXd m = Eigen::RowVectorXd::Zero(C + K);
        add_directions(b, i, &m);
        if (b.kind == LayoutParameter::Kind::kZeroLength ||
            b.kind == LayoutParameter::Kind::kScale) {
          const std::array<int, 3> terms = b.kind == LayoutParameter::Kind::kZeroLength
                                               ? ZeroBlocks(b.index)
                                               : ScaleBlocks(b.index);
          add_directions(blocks_[terms[1]], 0, &m);  // its anchor's and attachment's terms
          add_directions(blocks_[terms[2]], 0, &m);
        }
        if (m.norm() == 0.0) continue;
        which.push_back(LayoutParameter{b.kind, b.index,
                                        b.kind == LayoutParameter::Kind::kAnchor ||
                                                b.kind == LayoutParameter::Kind::kAttachment ||
                                                b.kind == LayoutParameter::Kind::kBearingBias
                                            ? i
                                            : 0});
        map_rows.push_back(m);
      }
    }
    if (!which.empty()) {
      Eigen::MatrixXd M(static_cast<Eigen::Index>(which.size()), C + K);
      for (size_t k = 0; k < which.size(); ++k) M.row(static_cast<Eigen::Index>(k)) = map_rows[k];
      Eigen::MatrixXd P = M * cov * M.transpose();
      for (Eigen::Index i = 0; i < P.rows(); ++i)
        for (Eigen::Index j = 0; j < i; ++j) P(j, i) = P(i, j);  // exactly symmetric
      CalibrationCovariance covariance;
      for (const LayoutParameter& p : which)
        covariance.parameters.push_back(LayoutParameterName(out, p));
      covariance.matrix = P;
      out.calibration_covariance = covariance;
    } else {
      out.calibration_covariance.reset();
    }
  }
  if (AnyFreePoses()) {
    for (const Row& row : rows_) {
      if (!FreePose(row)) continue;
      r.pose_times.push_back(row.t);
      r.poses.emplace_back(row.pose[0], row.pose[1], WrapAngle(row.pose[2]));
    }
  }
  Status v = ValidateLayout(out, "calibrated layout");
  if (!v.ok()) r.status = Status(StatusCode::kNotConverged, v.message());
  if (solver_called_ && summary.termination_type == ceres::FAILURE)
    r.status = Status(StatusCode::kNotConverged, "Ceres failed: " + summary.message);
  return r;
}

}  // namespace internal

std::string CalibrationParameterSet::ToString() const {
  std::string s;
  auto add = [&](bool on, const char* name) {
    if (on) s += (s.empty() ? "" : ",") + std::string(name);
  };
  add(anchors, "anchors");
  add(anchors_z, "anchors_z");
  add(attachments, "attachments");
  add(attachments_z, "attachments_z");
  add(zero_length, "zero_length");
  add(scale, "scale");
  add(endpoint_zero_length, "endpoint_zero_length");
  add(endpoint_scale, "endpoint_scale");
  add(time_offset, "time_offset");
  add(bearing_bias, "bearing_bias");
  return s;
}

Status ParseCalibrationParameterSet(const std::string& list, CalibrationParameterSet* set) {
  *set = CalibrationParameterSet();
  std::vector<std::string> items;
  SplitCsvLine(list, &items);
  for (const std::string& item : items) {
    if (item.empty()) continue;
    if (item == "anchors")
      set->anchors = true;
    else if (item == "anchors_z")
      set->anchors_z = true;
    else if (item == "attachments")
      set->attachments = true;
    else if (item == "attachments_z")
      set->attachments_z = true;
    else if (item == "zero_length")
      set->zero_length = true;
    else if (item == "scale")
      set->scale = true;
    else if (item == "endpoint_zero_length")
      set->endpoint_zero_length = true;
    else if (item == "endpoint_scale")
      set->endpoint_scale = true;
    else if (item == "time_offset")
      set->time_offset = true;
    else if (item == "bearing_bias")
      set->bearing_bias = true;
    else
      return InvalidArgument("--solve: unknown parameter group '" + item +
                             "' (known: anchors, anchors_z, attachments, attachments_z, "
                             "zero_length, scale, endpoint_zero_length, endpoint_scale, "
                             "time_offset, bearing_bias; or auto)");
  }
  if (set->empty()) return InvalidArgument("--solve: empty list");
  return Status::Ok();
}

std::vector<CalibrationParameterSet> DefaultCalibrationCandidates() {
  std::vector<CalibrationParameterSet> out;
  out.push_back(CalibrationParameterSet());  // none
  for (int mask = 0; mask < 8; ++mask) {
    CalibrationParameterSet s;
    s.zero_length = true;
    s.scale = mask & 1;
    s.attachments = mask & 2;
    s.anchors = mask & 4;
    out.push_back(s);
  }
  return out;
}

int NumEndpointTerms(const Layout& layout) {
  const std::vector<int> group = internal::EndpointGroups(layout);
  int ends = 0, groups = 0;
  for (size_t v = 0; v < group.size(); ++v) {
    ends += group[v] >= 0;
    groups += group[v] == static_cast<int>(v);
  }
  return ends - groups;
}

std::vector<CalibrationParameterSet> DefaultCalibrationCandidates(const Layout& layout,
                                                                  bool endpoint_terms) {
  std::vector<CalibrationParameterSet> out = DefaultCalibrationCandidates();
  if (endpoint_terms && NumEndpointTerms(layout) < layout.num_transducers()) {
    const size_t n = out.size();
    for (size_t k = 1; k < n; ++k) {
      CalibrationParameterSet s = out[k];
      std::swap(s.zero_length, s.endpoint_zero_length);
      std::swap(s.scale, s.endpoint_scale);
      out.push_back(s);
    }
  }
  // The bearing bias, with the attachments (its first harmonic), where every
  // attachment's cables reach at least three anchors (with two, its bias and
  // its transducers' zero lengths trade off as the heading varies little).
  std::vector<std::vector<int>> anchors_of(layout.attachments.size());
  for (const Transducer& t : layout.transducers) {
    std::vector<int>& a = anchors_of[t.attachment];
    if (std::find(a.begin(), a.end(), t.anchor) == a.end()) a.push_back(t.anchor);
  }
  const bool bias_identifiable =
      !layout.attachments.empty() &&
      std::all_of(anchors_of.begin(), anchors_of.end(),
                  [](const std::vector<int>& a) { return a.empty() || a.size() >= 3; });
  if (bias_identifiable) {
    const size_t n = out.size();
    for (size_t k = 0; k < n; ++k) {
      if (!out[k].attachments) continue;
      CalibrationParameterSet s = out[k];
      s.bearing_bias = true;
      out.push_back(s);
    }
  }
  return out;
}

Status ParseCalibrationCandidates(const std::string& text,
                                  std::vector<CalibrationParameterSet>* candidates) {
  candidates->clear();
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(';', start), text.size());
    std::string item = text.substr(start, end - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (item == "none") {
      candidates->push_back(CalibrationParameterSet());
    } else if (!item.empty()) {
      CalibrationParameterSet set;
      Status s = ParseCalibrationParameterSet(item, &set);
      if (!s.ok()) return s;
      candidates->push_back(set);
    }
    start = end + 1;
  }
  if (candidates->empty()) return InvalidArgument("--solve_candidates: no candidate list");
  return Status::Ok();
}

std::string GeometricCalibrationResult::Report() const {
  std::ostringstream o;
  char line[256];
  if (!candidates.empty()) {
    o << "model choice: held-out RMS (sigmas, residuals clipped at the outlier threshold)\n";
    for (const CandidateScore& c : candidates) {
      std::snprintf(line, sizeof(line), "  %-42s %10s  %d folds%s%s\n", c.solve.c_str(),
                    FixedOrNa(c.held_out_rms, 4).c_str(), c.folds_fitted,
                    c.chosen ? "  <- chosen" : "",
                    c.note.empty() ? "" : ("  (" + c.note + ")").c_str());
      o << line;
    }
  }
  std::snprintf(line, sizeof(line), "%-26s %14s %14s %12s\n", "parameter", "initial", "estimate",
                "std_dev");
  o << line;
  for (const CalibratedParameter& p : parameters) {
    std::snprintf(line, sizeof(line), "%-26s %14.6f %14.6f %12.3g\n", p.name.c_str(), p.initial,
                  p.value, p.std_dev);
    o << line;
  }
  o << "rows used " << rows_used << " of " << rows_in_log;
  if (unsurveyed_rows_used > 0)
    o << " (" << unsurveyed_rows_used << " unsurveyed, their poses solved)";
  o << ", readings " << readings_used
    << ", outliers dropped " << outliers << ", rms residual "
    << Fmt("%.3f", rms_normalized_residual) << " sigma, variance factor "
    << Fmt("%.3f", variance_factor) << "\n";
  if (num_priors > 0 || covariance_scale != 1.0)
    o << "survey priors in the fit " << num_priors << ", covariance scaled by "
      << Fmt("%.3f", covariance_scale) << " (the variance factor when above 1)\n";
  if (sigma_factor != 1.0)
    o << "sigmas from the calibration rows: multiplied by " << Fmt("%.4f", sigma_factor) << "\n";
  if (correlation_rows > 1.0)
    o << "reading errors correlated over " << Fmt("%.1f", correlation_rows)
      << " rows (integrated autocorrelation time): the readings weigh 1/"
      << Fmt("%.1f", correlation_rows) << " each against the priors and in the covariance\n";
  if (machine_height != 0.0)
    o << "machine height from the truth's z: " << Fmt("%.4f", machine_height) << " "
      << LengthUnitName(layout.units) << " added to every attachment's z\n";
  if (!gauge.empty()) o << "gauge: " << gauge << "\n";
  return o.str();
}

std::string GeometricCalibrationResult::ToJson() const {
  nlohmann::json j;
  j["status"] = StatusCodeName(status.code());
  j["message"] = status.message();
  j["parameters"] = nlohmann::json::array();
  for (const CalibratedParameter& p : parameters) {
    nlohmann::json e = {{"name", p.name},
                        {"initial", p.initial},
                        {"value", p.value},
                        {"std_dev", p.std_dev},
                        {"limit", p.limit}};
    if (p.prior_sigma >= 0) e["prior_sigma"] = p.prior_sigma;
    j["parameters"].push_back(e);
  }
  j["units"] = LengthUnitName(layout.units);
  j["rows_in_log"] = rows_in_log;
  j["rows_used"] = rows_used;
  if (unsurveyed_rows_used > 0) j["unsurveyed_rows_used"] = unsurveyed_rows_used;
  j["readings_used"] = readings_used;
  j["outliers"] = outliers;
  j["rms_normalized_residual"] = rms_normalized_residual;
  j["variance_factor"] = variance_factor;
  j["covariance_scale"] = covariance_scale;
  j["num_priors"] = num_priors;
  j["sigma_factor"] = sigma_factor;
  j["correlation_rows"] = correlation_rows;
  j["machine_height"] = machine_height;
  j["gauge"] = gauge;
  j["unidentified"] = unidentified;
  j["suggested_poses"] = nlohmann::json::array();
  for (const Pose2& p : suggested_poses)
    j["suggested_poses"].push_back(
        {{"x", p.x}, {"y", p.y}, {"heading_deg", RadToDeg(p.heading_rad)}});
  j["candidates"] = nlohmann::json::array();
  for (const CandidateScore& c : candidates) {
    nlohmann::json e = {{"solve", c.solve}, {"folds_fitted", c.folds_fitted}, {"chosen", c.chosen}};
    e["held_out_rms"] =
        std::isfinite(c.held_out_rms) ? nlohmann::json(c.held_out_rms) : nlohmann::json(nullptr);
    if (!c.note.empty()) e["note"] = c.note;
    j["candidates"].push_back(e);
  }
  return j.dump(2) + "\n";
}

GeometricCalibrationResult CalibrateGeometry(const Layout& initial, const ReadingsLog& readings,
                                             const TruthLog* truth,
                                             const GeometricCalibrationOptions& options) {
  Status v = ValidateLayout(initial, "initial layout");
  if (!v.ok()) {
    GeometricCalibrationResult r;
    r.layout = initial;
    r.status = v;
    return r;
  }
  // The model choice, and the sigma (from held-out blocks, not in-sample
  // residuals that time-correlated errors make small) go through the
  // cross-validation.
  if (options.solve_auto || options.estimate_sigma)
    return internal::SelectCalibrationModel(initial, readings, truth, options);
  internal::Calibrator calibrator(initial, readings, truth, options);
  return calibrator.Run();
}

}  // namespace wirepose
