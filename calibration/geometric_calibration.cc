#include "calibration/geometric_calibration.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calibration/calibration_planner.h"
#include "common/csv_table.h"
#include "estimator/cable_model.h"

namespace wirepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline double ScalarOf(double v) { return v; }
template <typename T>
double ScalarOf(const T& v) {
  return v.a;
}

std::string Fmt(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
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

// One reading at a pose that is a parameter (self-calibration) or a constant
// (surveyed): (d(pose, anchor, attachment) - zero_length - scale * reading) /
// sigma.
struct ReadingCost {
  double reading;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* pose, const T* anchor, const T* attachment, const T* zero_length,
                  const T* scale, T* residual) const {
    residual[0] =
        (CableDistance(pose, anchor, attachment) - zero_length[0] - scale[0] * reading) * inv_sigma;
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
  bool operator()(const T* dt, const T* anchor, const T* attachment, const T* zero_length,
                  const T* scale, T* residual) const {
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
    residual[0] =
        (CableDistance(pose, anchor, attachment) - zero_length[0] - scale[0] * reading) * inv_sigma;
    return true;
  }
};

using ReadingCostFunction = ceres::AutoDiffCostFunction<ReadingCost, 1, 3, 3, 3, 1, 1>;
using TimedCostFunction = ceres::AutoDiffCostFunction<TimedReadingCost, 1, 1, 3, 3, 1, 1>;

// A group of calibration unknowns: an anchor, an attachment, a zero length, a
// scale or the time offset. `basis` spans its free directions.
struct ParamBlock {
  std::string name;                 // "A1", "T2.zero_length", ...
  std::vector<std::string> coords;  // ambient coordinate names ("x", "y", "z" or "")
  std::vector<double> value;
  std::vector<double> initial;
  Eigen::MatrixXd basis;  // ambient x tangent
  bool used = false;      // touched by some reading
  int first_column = -1;  // into the calibration columns
  int tangent() const { return static_cast<int>(basis.cols()); }
};

struct Row {
  int log_index;
  double t;
  double pose[3];
  Eigen::MatrixXd pose_basis;  // 3 x (0, 2 or 3)
  int first_column = -1;       // into the pose columns
};

struct Measurement {
  int row;
  int transducer;
  double reading;
  bool active = true;
};

struct Information {
  Eigen::MatrixXd S;                        // calibration information with the poses eliminated
  std::vector<std::string> singular_poses;  // rows whose pose is undetermined
};

class Calibrator {
 public:
  Calibrator(const Layout& layout, const ReadingsLog& log, const TruthLog* truth,
             const GeometricCalibrationOptions& options)
      : layout_(layout), log_(log), truth_(truth), options_(options) {}

  GeometricCalibrationResult Run();
  CalibrationPlan Plan(const CalibrationPlanOptions& plan_options);

 private:
  bool Reachable(const Pose2& p) const;
  // Predicted 1-sigma per calibration column from information S (NaN when
  // singular), and the smallest normalised eigenvalue.
  void Predict(const Eigen::MatrixXd& S, const Eigen::VectorXd& d, Eigen::VectorXd* sd,
               double* min_eig) const;
  Status Setup();
  Status SelectRows();
  Status InitialSelfCalibrationPoses();
  void SolvePass(bool robust, ceres::Solver::Summary* summary);
  double NormalizedResidual(const Measurement& m) const;
  void CurrentPose(const Row& row, double pose[3]) const;
  // Jacobian rows of one measurement: calibration tangent columns (dense C)
  // and pose tangent columns (dense, 3 wide, the row's basis applied).
  void MeasurementJacobian(int transducer, const double pose[3], double reading, double t,
                           Eigen::RowVectorXd* j_calib, Eigen::RowVector3d* j_pose,
                           double* residual) const;
  Information ComputeInformation() const;
  // Names of the tangent coordinates of the calibration columns.
  std::string ColumnName(int column) const;
  GeometricCalibrationResult Refuse(const Information& info, const std::vector<int>& bad_columns,
                                    const std::string& why);
  std::vector<Pose2> SuggestPoses(const Eigen::MatrixXd& S) const;
  int CountDistinctPoses();
  double distinct_separation_ = 0.0;
  Eigen::MatrixXd CandidateInformation(const Pose2& pose) const;

  ParamBlock& AnchorBlock(int a) { return blocks_[anchor_block_[a]]; }

  const Layout& layout_;
  const ReadingsLog& log_;
  const TruthLog* truth_;
  const GeometricCalibrationOptions& options_;
  bool self_calibration_ = false;
  bool timed_ = false;

  std::vector<ParamBlock> blocks_;
  std::vector<int> anchor_block_, attachment_block_, zero_block_, scale_block_;
  int dt_block_ = -1;
  int num_calib_columns_ = 0;
  int num_pose_columns_ = 0;
  std::vector<Row> rows_;
  std::vector<Measurement> measurements_;
  std::string gauge_;
  GeometricCalibrationResult result_;
};

Eigen::MatrixXd SubsetBasis(int ambient, const std::vector<bool>& free) {
  int k = 0;
  for (bool f : free) k += f;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(ambient, k);
  int c = 0;
  for (int i = 0; i < ambient; ++i)
    if (free[i]) b(i, c++) = 1.0;
  return b;
}

Status Calibrator::Setup() {
  const CalibrationParameterSet& solve = options_.solve;
  if (solve.empty()) return InvalidArgument("nothing to solve for (empty --solve list)");
  self_calibration_ = truth_ == nullptr;
  timed_ = solve.time_offset;
  if (self_calibration_ && solve.time_offset)
    return InvalidArgument(
        "time_offset needs surveyed poses (a truth log): without them every "
        "row's pose is "
        "free and absorbs any time shift");
  if (log_.num_rows() == 0) return InvalidArgument(log_.source + ": no readings");
  for (const Eigen::VectorXd& r : log_.readings)
    if (r.size() != layout_.num_transducers())
      return InvalidArgument(log_.source + ": readings do not match the layout's transducers");

  // Which anchors / attachments the transducers use, in transducer order.
  std::vector<int> anchors_used, attachments_used;
  for (const Transducer& t : layout_.transducers) {
    if (std::find(anchors_used.begin(), anchors_used.end(), t.anchor) == anchors_used.end())
      anchors_used.push_back(t.anchor);
    if (std::find(attachments_used.begin(), attachments_used.end(), t.attachment) ==
        attachments_used.end())
      attachments_used.push_back(t.attachment);
  }

  auto point_block = [&](const std::string& name, const Eigen::Vector3d& xyz, bool xy_free,
                         bool z_free) {
    ParamBlock b;
    b.name = name;
    b.coords = {"x", "y", "z"};
    b.value = {xyz.x(), xyz.y(), xyz.z()};
    b.initial = b.value;
    b.basis = SubsetBasis(3, {xy_free, xy_free, z_free});
    return b;
  };
  anchor_block_.assign(layout_.anchors.size(), -1);
  attachment_block_.assign(layout_.attachments.size(), -1);
  for (size_t a = 0; a < layout_.anchors.size(); ++a) {
    anchor_block_[a] = static_cast<int>(blocks_.size());
    blocks_.push_back(point_block(layout_.anchors[a].id, layout_.anchors[a].xyz_local,
                                  solve.anchors, solve.anchors_z));
  }
  for (size_t b = 0; b < layout_.attachments.size(); ++b) {
    attachment_block_[b] = static_cast<int>(blocks_.size());
    blocks_.push_back(point_block(layout_.attachments[b].id, layout_.attachments[b].xyz_machine,
                                  solve.attachments, solve.attachments_z));
  }
  for (const Transducer& t : layout_.transducers) {
    ParamBlock z;
    z.name = t.id;
    z.coords = {"zero_length"};
    z.value = z.initial = {t.zero_length};
    z.basis = SubsetBasis(1, {solve.zero_length});
    zero_block_.push_back(static_cast<int>(blocks_.size()));
    blocks_.push_back(z);
    ParamBlock s;
    s.name = t.id;
    s.coords = {"scale"};
    s.value = s.initial = {t.scale};
    s.basis = SubsetBasis(1, {solve.scale});
    scale_block_.push_back(static_cast<int>(blocks_.size()));
    blocks_.push_back(s);
  }
  {
    ParamBlock d;
    d.name = "time_offset_s";
    d.coords = {""};
    d.value = d.initial = {layout_.time_offset_s};
    d.basis = SubsetBasis(1, {solve.time_offset});
    dt_block_ = static_cast<int>(blocks_.size());
    blocks_.push_back(d);
  }

  // Gauge. A point on a fixed bearing from the first: basis along the bearing
  // (and z when free).
  std::vector<std::string> gauge;
  auto fix_frame = [&](const std::vector<int>& used, const std::vector<int>& block_of,
                       const char* frame) {
    if (used.empty()) return;
    ParamBlock& first = blocks_[block_of[used[0]]];
    const bool z_free = first.basis.cols() == 1 || first.basis.cols() == 3;
    first.basis = SubsetBasis(3, {false, false, z_free});
    std::string text = first.name + " keeps its initial x, y";
    const Eigen::Vector2d p0(first.value[0], first.value[1]);
    for (size_t k = 1; k < used.size(); ++k) {
      ParamBlock& second = blocks_[block_of[used[k]]];
      const Eigen::Vector2d d = Eigen::Vector2d(second.value[0], second.value[1]) - p0;
      if (d.norm() < 1e-9) continue;
      const Eigen::Vector2d u = d.normalized();
      const bool z2 = second.basis.cols() == 1 || second.basis.cols() == 3;
      Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3, z2 ? 2 : 1);
      b(0, 0) = u.x();
      b(1, 0) = u.y();
      if (z2) b(2, 1) = 1.0;
      second.basis = b;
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
    ParamBlock& first = blocks_[anchor_block_[anchors_used[0]]];
    Eigen::MatrixXd b = first.basis;
    // Drop the z direction.
    Eigen::MatrixXd nb(3, 0);
    for (int c = 0; c < b.cols(); ++c)
      if (b(2, c) == 0.0) {
        nb.conservativeResize(3, nb.cols() + 1);
        nb.col(nb.cols() - 1) = b.col(c);
      }
    first.basis = nb;
    gauge.push_back("heights: " + first.name +
                    " keeps its initial z (only height differences reach a cable)");
  }
  for (size_t k = 0; k < gauge.size(); ++k) gauge_ += (k ? "; " : "") + gauge[k];

  for (size_t a : anchors_used) blocks_[anchor_block_[a]].used = true;
  for (size_t b : attachments_used) blocks_[attachment_block_[b]].used = true;
  for (int k : zero_block_) blocks_[k].used = true;
  for (int k : scale_block_) blocks_[k].used = true;
  blocks_[dt_block_].used = timed_;
  for (ParamBlock& b : blocks_) {
    if (!b.used) continue;
    b.first_column = num_calib_columns_;
    num_calib_columns_ += b.tangent();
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
  std::vector<int> eligible;
  for (int r = 0; r < log_.num_rows(); ++r) {
    int valid = 0;
    for (int i = 0; i < m; ++i) valid += std::isfinite(log_.readings[r][i]);
    if (valid < min_readings) continue;
    if (log_.t[r] < t_lo || log_.t[r] > t_hi) continue;
    eligible.push_back(r);
  }
  if (eligible.empty())
    return Status(StatusCode::kNotIdentifiable,
                  log_.source + ": no usable rows (" +
                      (self_calibration_ ? std::string("each needs at least 3 readings")
                                         : std::string("each needs a reading and a truth "
                                                       "pose at its time")) +
                      ")");
  const int max_rows =
      self_calibration_ ? options_.max_rows_self_calibration : options_.max_rows_with_truth;
  std::vector<int> chosen;
  if (static_cast<int>(eligible.size()) <= max_rows || max_rows < 2) {
    chosen = eligible;
  } else {
    for (int j = 0; j < max_rows; ++j)
      chosen.push_back(eligible[static_cast<size_t>(
          std::llround(static_cast<double>(j) * (eligible.size() - 1) / (max_rows - 1)))]);
  }
  for (int r : chosen) {
    Row row;
    row.log_index = r;
    row.t = log_.t[r];
    row.pose[0] = row.pose[1] = row.pose[2] = 0.0;
    row.pose_basis = self_calibration_ ? Eigen::MatrixXd::Identity(3, 3) : Eigen::MatrixXd(3, 0);
    if (!self_calibration_ && !timed_) {
      Pose2 p;
      InterpolateTruth(*truth_, row.t + layout_.time_offset_s, &p);
      row.pose[0] = p.x;
      row.pose[1] = p.y;
      row.pose[2] = p.heading_rad;
    }
    const int row_index = static_cast<int>(rows_.size());
    rows_.push_back(row);
    for (int i = 0; i < m; ++i)
      if (std::isfinite(log_.readings[r][i]))
        measurements_.push_back({row_index, i, log_.readings[r][i], true});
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
  result_.rows_in_log = log_.num_rows();
  result_.rows_used = static_cast<int>(rows_.size());
  return Status::Ok();
}

// Robust Gauss-Newton (Huber IRLS, Levenberg damping) for one row's pose with
// the initial layout.
double FitPose(const Layout& layout, const Eigen::VectorXd& readings, double huber, Pose2* pose) {
  const int m = layout.num_transducers();
  double lambda = 1e-3;
  auto cost_of = [&](const Pose2& p, Eigen::VectorXd* e, Eigen::MatrixXd* J) {
    Eigen::VectorXd d;
    PredictDistances(layout, p, &d, J);
    e->resize(m);
    double cost = 0;
    for (int i = 0; i < m; ++i) {
      const Transducer& t = layout.transducers[i];
      if (!std::isfinite(readings[i])) {
        (*e)[i] = 0;
        if (J) J->row(i).setZero();
        continue;
      }
      (*e)[i] = (d[i] - ReadingToDistance(t, readings[i])) / t.sigma;
      if (J) J->row(i) /= t.sigma;
      const double a = std::fabs((*e)[i]);
      cost += a <= huber ? 0.5 * a * a : huber * (a - 0.5 * huber);
    }
    return cost;
  };
  Eigen::VectorXd e;
  Eigen::MatrixXd J;
  double cost = cost_of(*pose, &e, &J);
  for (int iter = 0; iter < 60; ++iter) {
    Eigen::VectorXd w(m);
    for (int i = 0; i < m; ++i) {
      const double a = std::fabs(e[i]);
      w[i] = a <= huber ? 1.0 : huber / a;
    }
    const Eigen::Matrix3d H = J.transpose() * w.asDiagonal() * J;
    const Eigen::Vector3d g = J.transpose() * w.asDiagonal() * e;
    bool improved = false;
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Eigen::Matrix3d A = H;
      A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
      const Eigen::Vector3d step = -A.ldlt().solve(g);
      if (!step.allFinite()) break;
      Pose2 trial = Pose2::FromVector(pose->ToVector() + step);
      Eigen::VectorXd e2;
      Eigen::MatrixXd J2;
      const double c2 = cost_of(trial, &e2, &J2);
      if (c2 < cost) {
        improved = true;
        const double rel = (cost - c2) / std::max(cost, 1e-30);
        *pose = trial;
        cost = c2;
        e = e2;
        J = J2;
        lambda = std::max(lambda / 10, 1e-12);
        if (rel < 1e-12 || step.norm() < 1e-12) iter = 1000;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return cost;
}

Status Calibrator::InitialSelfCalibrationPoses() {
  // Candidate starts around the anchors, at the typical cable length.
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  for (const Anchor& a : layout_.anchors) center += a.xyz_local.head<2>();
  center /= static_cast<double>(layout_.anchors.size());
  const Eigen::Vector2d a0 = layout_.AnchorOf(0).head<2>();
  Eigen::Vector2d right(0, 0);  // the right of the first-to-second anchor line
  for (const Anchor& a : layout_.anchors) {
    const Eigen::Vector2d d = a.xyz_local.head<2>() - a0;
    if (d.norm() > 1e-9) {
      right = Eigen::Vector2d(d.y(), -d.x()).normalized();
      break;
    }
  }
  const double huber = options_.huber_sigmas;
  double typical_cost_per_reading = 0.0;  // median over the rows so far
  std::vector<double> costs_per_reading;
  auto multi_start = [&](const Eigen::VectorXd& readings, Pose2* best) {
    double typical = 0;
    int n = 0;
    for (int i = 0; i < readings.size(); ++i)
      if (std::isfinite(readings[i])) {
        typical += ReadingToDistance(layout_.transducers[i], readings[i]);
        ++n;
      }
    typical = n ? typical / n : 1.0;
    struct Candidate {
      double cost;
      Pose2 pose;
    };
    std::vector<Candidate> found;
    // A fit this good on the right of the anchor line ends the search early
    // (per reading: 2 sigma, or twice what the rows so far achieved, since a
    // wrong initial layout leaves every fit with a bias).
    const double good = n * std::max(2.0, 2.0 * typical_cost_per_reading);
    bool done = false;
    for (double radius : {typical, 0.5 * typical}) {
      for (int k = 0; k < 8 && !done; ++k) {
        const double ang = 2 * kPi * k / 8;
        for (int h = 0; h < 8 && !done; ++h) {
          Pose2 p(center.x() + radius * std::cos(ang), center.y() + radius * std::sin(ang),
                  2 * kPi * h / 8 - kPi);
          const double c = FitPose(layout_, readings, huber, &p);
          if (!std::isfinite(c)) continue;
          found.push_back({c, p});
          if (c < good && right.dot(p.Translation() - a0) > 0) {
            found = {found.back()};
            done = true;
          }
        }
      }
      if (done) break;
    }
    if (found.empty()) return kNaN;
    double best_cost = found[0].cost;
    for (const Candidate& c : found) best_cost = std::min(best_cost, c.cost);
    // Ties (mirror images): the one most to the right of the anchor line.
    const double tie = best_cost + 1e-6 * std::max(1.0, best_cost) + 1e-9;
    double best_side = -std::numeric_limits<double>::infinity();
    for (const Candidate& c : found) {
      if (c.cost > tie) continue;
      const double side = right.dot(c.pose.Translation() - a0);
      if (side > best_side) {
        best_side = side;
        *best = c.pose;
      }
    }
    best->heading_rad = WrapAngle(best->heading_rad);
    return best_cost;
  };

  Pose2 previous;
  bool have_previous = false;
  for (size_t r = 0; r < rows_.size(); ++r) {
    const Eigen::VectorXd& readings = log_.readings[rows_[r].log_index];
    int n = 0;
    for (int i = 0; i < readings.size(); ++i) n += std::isfinite(readings[i]);
    Pose2 pose;
    double cost;
    if (!have_previous && options_.initial_pose) {
      pose = *options_.initial_pose;
      cost = FitPose(layout_, readings, huber, &pose);
    } else if (have_previous) {
      pose = previous;
      cost = FitPose(layout_, readings, huber, &pose);
      // A poor fit from the previous pose: search instead, keep the better.
      if (!(cost < n * std::max(4.5, 4.0 * typical_cost_per_reading))) {
        Pose2 searched;
        const double c2 = multi_start(readings, &searched);
        if (c2 < cost) {
          pose = searched;
          cost = c2;
        }
      }
    } else {
      cost = multi_start(readings, &pose);
    }
    if (!std::isfinite(cost))
      return Status(
          StatusCode::kNotConverged,
          log_.source + ": no initial pose fits the readings at t=" + Fmt("%.6g", rows_[r].t));
    rows_[r].pose[0] = pose.x;
    rows_[r].pose[1] = pose.y;
    rows_[r].pose[2] = pose.heading_rad;
    previous = pose;
    have_previous = true;
    costs_per_reading.push_back(cost / std::max(n, 1));
    if (costs_per_reading.size() % 8 == 1) {
      std::vector<double> c = costs_per_reading;
      std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
      typical_cost_per_reading = c[c.size() / 2];
    }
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

double Calibrator::NormalizedResidual(const Measurement& m) const {
  const Transducer& t = layout_.transducers[m.transducer];
  double pose[3];
  CurrentPose(rows_[m.row], pose);
  const double d = CableDistance(pose, blocks_[anchor_block_[t.anchor]].value.data(),
                                 blocks_[attachment_block_[t.attachment]].value.data());
  return (d - blocks_[zero_block_[m.transducer]].value[0] -
          blocks_[scale_block_[m.transducer]].value[0] * m.reading) /
         t.sigma;
}

void Calibrator::SolvePass(bool robust, ceres::Solver::Summary* summary) {
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  ceres::LossFunction* loss = robust ? new ceres::HuberLoss(options_.huber_sigmas) : nullptr;
  bool loss_used = false;
  for (const Measurement& m : measurements_) {
    if (!m.active) continue;
    const Transducer& t = layout_.transducers[m.transducer];
    Row& row = rows_[m.row];
    double* anchor = blocks_[anchor_block_[t.anchor]].value.data();
    double* attachment = blocks_[attachment_block_[t.attachment]].value.data();
    double* zero = blocks_[zero_block_[m.transducer]].value.data();
    double* scale = blocks_[scale_block_[m.transducer]].value.data();
    if (timed_) {
      problem.AddResidualBlock(
          new TimedCostFunction(new TimedReadingCost{truth_, row.t, m.reading, 1.0 / t.sigma}),
          loss, blocks_[dt_block_].value.data(), anchor, attachment, zero, scale);
    } else {
      problem.AddResidualBlock(new ReadingCostFunction(new ReadingCost{m.reading, 1.0 / t.sigma}),
                               loss, row.pose, anchor, attachment, zero, scale);
    }
    loss_used = loss_used || loss != nullptr;
  }
  if (loss && !loss_used) delete loss;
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
  ceres::Solver::Options solver_options;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.linear_solver_type =
      self_calibration_ ? ceres::DENSE_SCHUR : ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.function_tolerance = 1e-10;
  solver_options.parameter_tolerance = 1e-10;
  ceres::Solve(solver_options, &problem, summary);
}

void Calibrator::MeasurementJacobian(int transducer, const double pose[3], double reading, double t,
                                     Eigen::RowVectorXd* j_calib, Eigen::RowVector3d* j_pose,
                                     double* residual) const {
  const Transducer& tr = layout_.transducers[transducer];
  const ParamBlock* parts[5] = {
      nullptr, &blocks_[anchor_block_[tr.anchor]], &blocks_[attachment_block_[tr.attachment]],
      &blocks_[zero_block_[transducer]], &blocks_[scale_block_[transducer]]};
  double pose_copy[3] = {pose[0], pose[1], pose[2]};
  const double* params[5];
  params[0] = timed_ ? blocks_[dt_block_].value.data() : pose_copy;
  if (timed_) parts[0] = &blocks_[dt_block_];
  for (int k = 1; k < 5; ++k) params[k] = parts[k]->value.data();
  double J0[3], J1[3], J2[3], J3[1], J4[1];
  double* jac[5] = {J0, J1, J2, J3, J4};
  if (timed_) {
    TimedCostFunction cf(new TimedReadingCost{truth_, t, reading, 1.0 / tr.sigma});
    cf.Evaluate(params, residual, jac);
  } else {
    ReadingCostFunction cf(new ReadingCost{reading, 1.0 / tr.sigma});
    cf.Evaluate(params, residual, jac);
  }
  j_calib->setZero(num_calib_columns_);
  for (int k = 0; k < 5; ++k) {
    const ParamBlock* b = parts[k];
    if (b == nullptr || b->tangent() == 0) continue;
    const int ambient = static_cast<int>(b->value.size());
    Eigen::Map<const Eigen::RowVectorXd> ja(jac[k], ambient);
    j_calib->segment(b->first_column, b->tangent()) += ja * b->basis;
  }
  if (j_pose) {
    if (timed_)
      j_pose->setZero();
    else
      *j_pose = Eigen::Map<const Eigen::RowVector3d>(J0);
  }
}

Information Calibrator::ComputeInformation() const {
  const int C = num_calib_columns_;
  Information info;
  info.S = Eigen::MatrixXd::Zero(C, C);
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
    info.S.noalias() += jc.transpose() * jc;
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
      info.singular_poses.push_back("t=" + Fmt("%.6g", rows_[r].t));
      continue;
    }
    info.S.noalias() -= Hcp[r] * es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                        es.eigenvectors().transpose() * Hcp[r].transpose();
  }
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
    Hcc += jc.transpose() * jc;
    Hcp += jc.transpose() * jp;
    Hpp += jp.transpose() * jp;
  }
  if (!self_calibration_) return Hcc;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Hpp);
  if (!(es.eigenvalues().minCoeff() > 1e-10 * es.eigenvalues().maxCoeff()))
    return Eigen::MatrixXd::Zero(C, C);
  return Hcc - Hcp * es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                   es.eigenvectors().transpose() * Hcp.transpose();
}

// Smallest eigenvalue of the information normalised by `d` (diagonal scaling).
double MinNormalizedEigen(const Eigen::MatrixXd& S, const Eigen::VectorXd& d) {
  const Eigen::MatrixXd n = d.asDiagonal() * S * d.asDiagonal();
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(n, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .minCoeff();
}

// Poses the cables can reach (readings within 0..range).
bool Calibrator::Reachable(const Pose2& p) const {
  for (int k = 0; k < layout_.num_transducers(); ++k) {
    const Transducer& t = layout_.transducers[k];
    const double pose[3] = {p.x, p.y, p.heading_rad};
    const double d = CableDistance(pose, blocks_[anchor_block_[t.anchor]].value.data(),
                                   blocks_[attachment_block_[t.attachment]].value.data());
    const double reading =
        (d - blocks_[zero_block_[k]].value[0]) / blocks_[scale_block_[k]].value[0];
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

CalibrationPlan Calibrator::Plan(const CalibrationPlanOptions& po) {
  CalibrationPlan plan;
  if (po.solve.time_offset) {
    plan.status = InvalidArgument(
        "the planner does not plan time_offset (it needs motion, not poses); "
        "drop it");
    return plan;
  }
  Status s = Setup();
  if (!s.ok()) {
    plan.status = s;
    return plan;
  }
  if (po.nx < 1 || po.ny < 1 || po.nheading < 1 || po.max_poses < 1 || !(po.x_max >= po.x_min) ||
      !(po.y_max >= po.y_min) || !(po.heading_max_rad >= po.heading_min_rad) ||
      !(po.target_length_std_dev > 0) || !(po.target_scale_std_dev > 0)) {
    plan.status = InvalidArgument("planner: empty region, grid or target");
    return plan;
  }
  const int C = num_calib_columns_;
  if (C == 0) {
    plan.status = InvalidArgument("planner: nothing to solve for after fixing the gauge");
    return plan;
  }
  auto lerp = [](double a, double b, int i, int n) {
    return n == 1 ? 0.5 * (a + b) : a + (b - a) * i / (n - 1);
  };
  std::vector<Pose2> candidates;
  std::vector<Eigen::MatrixXd> infos;
  for (int i = 0; i < po.nx; ++i)
    for (int j = 0; j < po.ny; ++j)
      for (int h = 0; h < po.nheading; ++h) {
        const Pose2 p(lerp(po.x_min, po.x_max, i, po.nx), lerp(po.y_min, po.y_max, j, po.ny),
                      lerp(po.heading_min_rad, po.heading_max_rad, h, po.nheading));
        if (!Reachable(p)) continue;
        candidates.push_back(p);
        infos.push_back(CandidateInformation(p));
      }
  if (candidates.empty()) {
    plan.status = InvalidArgument("planner: no pose of the region is reachable by every cable");
    return plan;
  }
  // Targets per column.
  Eigen::VectorXd target(C);
  for (const ParamBlock& b : blocks_) {
    if (!b.used) continue;
    for (int c = 0; c < b.tangent(); ++c)
      target[b.first_column + c] =
          b.coords[0] == "scale" ? po.target_scale_std_dev : po.target_length_std_dev;
  }
  Eigen::VectorXd total = Eigen::VectorXd::Zero(C);
  for (const Eigen::MatrixXd& h : infos) total += h.diagonal();
  Eigen::VectorXd d(C);
  for (int i = 0; i < C; ++i) d[i] = total[i] > 0 ? 1.0 / std::sqrt(total[i]) : 1.0;
  std::vector<int> dead;
  for (int i = 0; i < C; ++i)
    if (!(total[i] > 0)) dead.push_back(i);
  if (!dead.empty()) {
    std::string names;
    for (int c : dead) names += (names.empty() ? "" : ", ") + ColumnName(c);
    plan.status =
        Status(StatusCode::kNotIdentifiable, "no pose of the region informs " + names +
                                                 " (planar readings do not depend on them here)");
    return plan;
  }
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(C, C);
  Eigen::VectorXd sd;
  double worst = std::numeric_limits<double>::infinity();
  for (int round = 0; round < po.max_poses; ++round) {
    int best = -1;
    bool best_full = false;
    double best_value = 0;
    for (size_t k = 0; k < candidates.size(); ++k) {
      Eigen::VectorXd sdk;
      double min_eig;
      Predict(S + infos[k], d, &sdk, &min_eig);
      const bool full = sdk.allFinite();
      const double value = full ? (sdk.array() / target.array()).maxCoeff() : -min_eig;
      if (best < 0 || (full && !best_full) || (full == best_full && value < best_value)) {
        best = static_cast<int>(k);
        best_full = full;
        best_value = value;
      }
    }
    S += infos[best];
    plan.poses.push_back(candidates[best]);
    if (best_full) {
      worst = best_value;
      if (worst <= 1.0) break;
    }
  }
  double min_eig;
  Predict(S, d, &sd, &min_eig);
  for (const ParamBlock& b : blocks_) {
    if (!b.used) continue;
    for (int c = 0; c < b.tangent(); ++c) {
      CalibratedParameter p;
      p.name = ColumnName(b.first_column + c);
      int axis = 0;
      for (int i = 0; i < b.basis.rows(); ++i)
        if (b.basis(i, c) != 0.0) axis = i;
      p.initial = p.value = b.value[axis];
      p.std_dev = sd[b.first_column + c];
      plan.predicted.push_back(p);
    }
  }
  if (!(worst <= 1.0)) {
    plan.status = Status(
        StatusCode::kNotIdentifiable,
        std::to_string(plan.poses.size()) + " poses do not reach the targets" +
            (sd.allFinite() ? " (worst predicted std dev " + Fmt("%.3g", worst) + " x its target)"
                            : std::string(" (still rank-deficient)")) +
            "; widen the region or raise max_poses");
  }
  return plan;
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
  if (candidates.empty()) return chosen;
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
        "; no reachable planar pose adds this information: survey these "
        "values, fix them "
        "in the layout, or drop them from --solve";
  } else {
    message += "; poses that would help (x, y, heading_deg):";
    for (const Pose2& p : r.suggested_poses)
      message += " (" + Fmt("%.3g", p.x) + ", " + Fmt("%.3g", p.y) + ", " +
                 Fmt("%.3g", RadToDeg(p.heading_rad)) + ")";
    message +=
        ", and in general poses spread over the workspace with the heading "
        "varied";
  }
  r.status = Status(StatusCode::kNotIdentifiable, message);
  return r;
}

int Calibrator::CountDistinctPoses() {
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

GeometricCalibrationResult Calibrator::Run() {
  result_.layout = layout_;
  Status s = Setup();
  if (s.ok()) s = SelectRows();
  if (s.ok() && self_calibration_) s = InitialSelfCalibrationPoses();
  if (!s.ok()) {
    result_.status = s;
    return result_;
  }
  result_.gauge = gauge_;
  const int unknowns = num_calib_columns_ + num_pose_columns_;
  auto active_count = [&] {
    int n = 0;
    for (const Measurement& m : measurements_) n += m.active;
    return n;
  };
  if (num_calib_columns_ == 0) {
    result_.status = InvalidArgument("nothing left to solve for after fixing the gauge");
    return result_;
  }
  // Counting rule on distinct poses: rows at the same pose repeat the same
  // equations, so only distinct poses count.
  const int distinct = CountDistinctPoses();
  const int rows = static_cast<int>(rows_.size());
  const int distinct_equations = static_cast<int>(
      std::llround(static_cast<double>(active_count()) * distinct / std::max(rows, 1)));
  const int distinct_unknowns = num_calib_columns_ + (self_calibration_ ? 3 * distinct : 0);
  std::vector<int> all_columns;
  for (int c = 0; c < num_calib_columns_; ++c) all_columns.push_back(c);
  if (distinct < rows && distinct_equations <= distinct_unknowns) {
    return Refuse(ComputeInformation(), all_columns,
                  "the " + std::to_string(rows) + " rows hold only " + std::to_string(distinct) +
                      " distinct pose(s) (closer than " + Fmt("%.3g", distinct_separation_) + " " +
                      LengthUnitName(layout_.units) + "), about " +
                      std::to_string(distinct_equations) + " independent readings for " +
                      std::to_string(distinct_unknowns) + " unknowns");
  }
  if (active_count() <= unknowns) {
    return Refuse(ComputeInformation(), all_columns,
                  std::to_string(active_count()) + " readings for " + std::to_string(unknowns) +
                      " unknowns (" + std::to_string(num_calib_columns_) + " calibration + " +
                      std::to_string(num_pose_columns_) +
                      " pose); more poses are needed (FIELD_NOTES counting rule: "
                      "K (m - 3) >= 4m - 6, + m with zero lengths)");
  }

  // Robust pass, outlier rejection, plain refits.
  ceres::Solver::Summary summary;
  SolvePass(true, &summary);
  for (int round = 0; round < 3; ++round) {
    bool changed = false;
    for (Measurement& m : measurements_) {
      const bool inlier = std::fabs(NormalizedResidual(m)) <= options_.outlier_sigmas;
      if (inlier != m.active) changed = true;
      m.active = inlier;
    }
    // A self-calibration row needs three readings for its pose.
    if (self_calibration_) {
      std::vector<int> count(rows_.size(), 0);
      for (const Measurement& m : measurements_) count[m.row] += m.active;
      for (Measurement& m : measurements_)
        if (count[m.row] < 3 && m.active) {
          m.active = false;
          changed = true;
        }
    }
    if (!changed && round > 0) break;
    SolvePass(false, &summary);
  }
  int outliers = 0;
  for (const Measurement& m : measurements_) outliers += !m.active;
  result_.outliers = outliers;
  result_.readings_used = active_count();
  int rows_alive = 0;
  {
    std::vector<int> count(rows_.size(), 0);
    for (const Measurement& m : measurements_) count[m.row] += m.active;
    for (size_t r = 0; r < rows_.size(); ++r) {
      if (count[r] > 0)
        ++rows_alive;
      else
        rows_[r].pose_basis.resize(3, 0);  // a dropped row adds no unknowns
    }
  }
  int pose_unknowns = 0;
  for (const Row& row : rows_) pose_unknowns += static_cast<int>(row.pose_basis.cols());
  const int dof = result_.readings_used - num_calib_columns_ - pose_unknowns;
  double chi2 = 0;
  for (const Measurement& m : measurements_)
    if (m.active) chi2 += NormalizedResidual(m) * NormalizedResidual(m);
  result_.rms_normalized_residual =
      result_.readings_used ? std::sqrt(chi2 / result_.readings_used) : 0.0;
  result_.variance_factor = dof > 0 ? chi2 / dof : 1.0;
  if (dof <= 0)
    return Refuse(ComputeInformation(), {},
                  "after dropping " + std::to_string(outliers) + " outlier readings, " +
                      std::to_string(result_.readings_used) + " readings remain for " +
                      std::to_string(num_calib_columns_ + pose_unknowns) + " unknowns");

  // Identifiability: information with the poses eliminated.
  Information info = ComputeInformation();
  const int C = num_calib_columns_;
  std::vector<int> bad;
  Eigen::VectorXd diag = info.S.diagonal();
  const double max_diag = std::max(diag.maxCoeff(), 1e-300);
  Eigen::VectorXd d(C);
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
                      Fmt("%.2g", es.eigenvalues()[0]) + "): they trade off against each other");
  }
  Eigen::MatrixXd cov = d.asDiagonal() *
                        (es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                         es.eigenvectors().transpose()) *
                        d.asDiagonal();
  if (options_.scale_covariance_by_fit) cov *= result_.variance_factor;

  // Bounds on the standard deviations.
  double max_length_sd = options_.max_length_std_dev;
  if (max_length_sd <= 0) {
    std::vector<double> ranges;
    for (const Transducer& t : layout_.transducers) ranges.push_back(t.range);
    std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
    max_length_sd = 0.05 * ranges[ranges.size() / 2];
  }
  std::vector<CalibratedParameter> params;
  std::vector<int> too_loose;
  std::string loose_text;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const ParamBlock& b = blocks_[bi];
    if (!b.used || b.tangent() == 0) continue;
    const Eigen::MatrixXd block_cov =
        b.basis * cov.block(b.first_column, b.first_column, b.tangent(), b.tangent()) *
        b.basis.transpose();
    const bool is_scale = b.coords[0] == "scale";
    const bool is_time = static_cast<int>(bi) == dt_block_;
    const double bound = is_scale  ? options_.max_scale_std_dev
                         : is_time ? options_.max_time_offset_std_dev_s
                                   : max_length_sd;
    for (int i = 0; i < static_cast<int>(b.value.size()); ++i) {
      if (b.basis.row(i).norm() == 0.0) continue;
      CalibratedParameter p;
      p.name = b.coords[i].empty() ? b.name : b.name + "." + b.coords[i];
      p.initial = b.initial[i];
      p.value = b.value[i];
      p.std_dev = std::sqrt(std::max(block_cov(i, i), 0.0));
      if (!(p.std_dev <= bound)) {
        for (int c = 0; c < b.tangent(); ++c)
          if (b.basis(i, c) != 0.0) too_loose.push_back(b.first_column + c);
        loose_text += (loose_text.empty() ? "" : ", ") + p.name + " +- " + Fmt("%.3g", p.std_dev);
      }
      params.push_back(p);
    }
  }
  if (!too_loose.empty())
    return Refuse(info, too_loose,
                  "badly spread poses leave standard deviations above the bounds (" + loose_text +
                      "; bounds " + Fmt("%.3g", max_length_sd) + " " +
                      LengthUnitName(layout_.units) + ", scale " +
                      Fmt("%.3g", options_.max_scale_std_dev) + ", time " +
                      Fmt("%.3g", options_.max_time_offset_std_dev_s) + " s)");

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
  }
  for (int i = 0; i < out.num_transducers(); ++i) {
    out.transducers[i].zero_length = blocks_[zero_block_[i]].value[0];
    out.transducers[i].scale = blocks_[scale_block_[i]].value[0];
  }
  out.time_offset_s = blocks_[dt_block_].value[0];
  if (self_calibration_) {
    for (const Row& row : rows_) {
      r.pose_times.push_back(row.t);
      r.poses.emplace_back(row.pose[0], row.pose[1], WrapAngle(row.pose[2]));
    }
  }
  Status v = ValidateLayout(out, "calibrated layout");
  if (!v.ok()) r.status = Status(StatusCode::kNotConverged, v.message());
  if (summary.termination_type == ceres::FAILURE)
    r.status = Status(StatusCode::kNotConverged, "Ceres failed: " + summary.message);
  return r;
}

}  // namespace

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
  add(time_offset, "time_offset");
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
    else if (item == "time_offset")
      set->time_offset = true;
    else
      return InvalidArgument("--solve: unknown parameter group '" + item +
                             "' (known: anchors, anchors_z, attachments, attachments_z, "
                             "zero_length, scale, time_offset)");
  }
  if (set->empty()) return InvalidArgument("--solve: empty list");
  return Status::Ok();
}

std::string GeometricCalibrationResult::Report() const {
  std::ostringstream o;
  char line[256];
  std::snprintf(line, sizeof(line), "%-26s %14s %14s %12s\n", "parameter", "initial", "estimate",
                "std_dev");
  o << line;
  for (const CalibratedParameter& p : parameters) {
    std::snprintf(line, sizeof(line), "%-26s %14.6f %14.6f %12.3g\n", p.name.c_str(), p.initial,
                  p.value, p.std_dev);
    o << line;
  }
  o << "rows used " << rows_used << " of " << rows_in_log << ", readings " << readings_used
    << ", outliers dropped " << outliers << ", rms residual "
    << Fmt("%.3f", rms_normalized_residual) << " sigma, variance factor "
    << Fmt("%.3f", variance_factor) << "\n";
  if (!gauge.empty()) o << "gauge: " << gauge << "\n";
  return o.str();
}

std::string GeometricCalibrationResult::ToJson() const {
  nlohmann::json j;
  j["status"] = StatusCodeName(status.code());
  j["message"] = status.message();
  j["parameters"] = nlohmann::json::array();
  for (const CalibratedParameter& p : parameters)
    j["parameters"].push_back(
        {{"name", p.name}, {"initial", p.initial}, {"value", p.value}, {"std_dev", p.std_dev}});
  j["units"] = LengthUnitName(layout.units);
  j["rows_in_log"] = rows_in_log;
  j["rows_used"] = rows_used;
  j["readings_used"] = readings_used;
  j["outliers"] = outliers;
  j["rms_normalized_residual"] = rms_normalized_residual;
  j["variance_factor"] = variance_factor;
  j["gauge"] = gauge;
  j["unidentified"] = unidentified;
  j["suggested_poses"] = nlohmann::json::array();
  for (const Pose2& p : suggested_poses)
    j["suggested_poses"].push_back(
        {{"x", p.x}, {"y", p.y}, {"heading_deg", RadToDeg(p.heading_rad)}});
  return j.dump(2) + "\n";
}

CalibrationPlan PlanCalibrationPoses(const Layout& layout, const CalibrationPlanOptions& options) {
  CalibrationPlan plan;
  plan.status = ValidateLayout(layout, "layout");
  if (!plan.status.ok()) return plan;
  // The calibrator's set-up needs a log: one row of zeros (never solved).
  ReadingsLog log;
  log.source = "plan";
  log.t = {0.0};
  log.readings = {Eigen::VectorXd::Zero(layout.num_transducers())};
  TruthLog truth;
  truth.t = {0.0};
  truth.poses = {Pose2()};
  GeometricCalibrationOptions go;
  go.solve = options.solve;
  Calibrator calibrator(layout, log, options.surveyed_poses ? &truth : nullptr, go);
  return calibrator.Plan(options);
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
  Calibrator calibrator(initial, readings, truth, options);
  return calibrator.Run();
}

}  // namespace wirepose
