#include "layout_opt/layout_objective.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "estimator/pose3.h"

namespace wirepose {

std::vector<PoseSample> SamplePoses(const LayoutProblem& problem, int per_maneuver) {
  std::vector<PoseSample> out;
  for (size_t m = 0; m < problem.maneuvers.size(); ++m) {
    const ManeuverPath& path = problem.maneuvers[m];
    for (double t : path.EvenTimes(per_maneuver)) {
      PoseSample s;
      s.maneuver = static_cast<int>(m);
      s.t = t;
      s.pose = path.PoseAt(t);
      s.rate = path.RateAt(t);
      out.push_back(s);
    }
  }
  return out;
}

const std::array<const char*, ConstraintValues::kCount>& ConstraintValues::Names() {
  static const std::array<const char*, kCount> names = {
      "length", "free_space", "body", "keep_out", "angle_deg", "side", "spacing"};
  return names;
}

double ConstraintValues::MaxViolation() const {
  double v = 0.0;
  for (double c : ToArray()) v = std::max(v, c);
  return v;
}

std::string ConstraintValues::Describe(double tolerance) const {
  std::string out;
  const auto values = ToArray();
  for (int k = 0; k < kCount; ++k) {
    if (values[k] > tolerance) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%s%s=%.4g", out.empty() ? "" : " ", Names()[k], values[k]);
      out += buf;
    }
  }
  return out.empty() ? "none" : out;
}

LayoutEvaluator::LayoutEvaluator(const LayoutProblem& problem) : problem_(problem) {
  body_ = InflateBox(problem.body_machine, problem.constraints.body_clearance);
  for (const Box3& b : problem.keep_out_machine)
    keep_out_.push_back(InflateBox(b, problem.constraints.keep_out_clearance));
  // The first two anchors joined to the same two attachments (closed_form.h's
  // FindClosedFormTopology rule).
  std::set<std::pair<int, int>> pairs(problem.pairs.begin(), problem.pairs.end());
  const int na = static_cast<int>(problem.anchors.size());
  const int nm = static_cast<int>(problem.attachments.size());
  for (int a1 = 0; a1 < na && cf_anchor_[0] < 0; ++a1)
    for (int a2 = a1 + 1; a2 < na && cf_anchor_[0] < 0; ++a2)
      for (int m1 = 0; m1 < nm && cf_anchor_[0] < 0; ++m1)
        for (int m2 = m1 + 1; m2 < nm && cf_anchor_[0] < 0; ++m2)
          if (pairs.count({a1, m1}) && pairs.count({a1, m2}) && pairs.count({a2, m1}) &&
              pairs.count({a2, m2})) {
            cf_anchor_ = {a1, a2};
            cf_attachment_ = {m1, m2};
          }
}

double LayoutEvaluator::SideDistance(const Layout& layout, const Pose2& pose,
                                     int attachment) const {
  const Eigen::Vector2d a1 = layout.anchors[cf_anchor_[0]].xyz_local.head<2>();
  const Eigen::Vector2d a2 = layout.anchors[cf_anchor_[1]].xyz_local.head<2>();
  const Eigen::Vector2d line = a2 - a1;
  const double len = line.norm();
  if (!(len > 0)) return -std::numeric_limits<double>::infinity();
  Eigen::Vector2d n(line.y() / len, -line.x() / len);
  // The machine side is the side local +x points into (closed_form.h).
  if (n.x() < 0 || (n.x() == 0 && n.y() < 0)) n = -n;
  const Eigen::Vector2d p =
      pose.TransformToLocal(layout.attachments[attachment].xyz_machine.head<2>());
  return n.dot(p - a1);
}

double LayoutEvaluator::SpacingConstraint(const Layout& layout) const {
  double v = -std::numeric_limits<double>::infinity();
  const auto& c = problem_.constraints;
  for (size_t i = 0; i < layout.anchors.size(); ++i)
    for (size_t j = i + 1; j < layout.anchors.size(); ++j)
      v = std::max(v, c.min_anchor_spacing -
                          (layout.anchors[i].xyz_local - layout.anchors[j].xyz_local).norm());
  for (size_t i = 0; i < layout.attachments.size(); ++i)
    for (size_t j = i + 1; j < layout.attachments.size(); ++j)
      v = std::max(
          v, c.min_attachment_spacing -
                 (layout.attachments[i].xyz_machine - layout.attachments[j].xyz_machine).norm());
  return std::isfinite(v) ? v : -1.0;
}

ConstraintValues LayoutEvaluator::PoseConstraints(const Layout& layout, const Pose2& pose) const {
  ConstraintValues c;
  c.length = -std::numeric_limits<double>::infinity();
  c.angle_deg = -std::numeric_limits<double>::infinity();
  const TransducerSpec& ts = problem_.transducer;
  const Eigen::Matrix2d R = pose.Rotation();
  const Eigen::Vector2d t = pose.Translation();
  for (int k = 0; k < layout.num_transducers(); ++k) {
    const Eigen::Vector3d& a = layout.AnchorOf(k);
    const Eigen::Vector3d& b = layout.AttachmentOf(k);
    const Eigen::Vector3d b_local = AttachmentInLocal(b, pose);
    const double d = (b_local - a).norm();
    const double reading = d - ts.zero_length;
    c.length = std::max({c.length, reading - ts.range, -reading, ts.min_length - d});
    c.free_space += SegmentLengthOutside(a.head<2>(), b_local.head<2>(), problem_.free_space);
    // The anchor in the machine frame: R^T (a_xy - t), same height. The box
    // tests see the cable up to `attachment_exempt_length` before the
    // attachment.
    Eigen::Vector3d a_machine;
    a_machine.head<2>() = R.transpose() * (a.head<2>() - t);
    a_machine.z() = a.z();
    const double exempt = problem_.constraints.attachment_exempt_length;
    if (d > exempt) {
      const Eigen::Vector3d end = a_machine + (1.0 - exempt / d) * (b - a_machine);
      c.body += SegmentLengthInsideBox(a_machine, end, body_);
      for (const Box3& box : keep_out_) c.keep_out += SegmentLengthInsideBox(a_machine, end, box);
    }
  }
  // Cables meeting at one attachment: plan-view angle between them.
  const double min_angle = problem_.constraints.min_cable_angle_deg;
  for (int m = 0; m < static_cast<int>(layout.attachments.size()); ++m) {
    const Eigen::Vector2d p = pose.TransformToLocal(layout.attachments[m].xyz_machine.head<2>());
    std::vector<Eigen::Vector2d> dirs;
    for (int k = 0; k < layout.num_transducers(); ++k)
      if (layout.transducers[k].attachment == m) dirs.push_back(layout.AnchorOf(k).head<2>() - p);
    for (size_t i = 0; i < dirs.size(); ++i)
      for (size_t j = i + 1; j < dirs.size(); ++j) {
        const double cross = dirs[i].x() * dirs[j].y() - dirs[i].y() * dirs[j].x();
        const double angle = RadToDeg(std::atan2(std::abs(cross), dirs[i].dot(dirs[j])));
        c.angle_deg = std::max(c.angle_deg, min_angle - angle);
      }
  }
  if (!std::isfinite(c.angle_deg)) c.angle_deg = -1.0;
  if (problem_.constraints.side_condition && has_closed_form_topology()) {
    c.side =
        problem_.constraints.side_margin - std::min(SideDistance(layout, pose, cf_attachment_[0]),
                                                    SideDistance(layout, pose, cf_attachment_[1]));
  }
  c.spacing = SpacingConstraint(layout);
  return c;
}

PoseScore LayoutEvaluator::ScorePose(const Layout& layout, const PoseSample& sample,
                                     bool with_guaranteed) const {
  PoseScore out;
  const ObjectiveSpec& ob = problem_.objective;
  const double target_heading_rad = DegToRad(ob.target_heading_deg);
  // One Jacobian for every subset of cables (covariance_model.h: the
  // covariance of a subset is PoseCovarianceFromJacobian of its rows).
  const int m = layout.num_transducers();
  Eigen::VectorXd readings;
  Eigen::MatrixXd J;
  PredictReadings(layout, sample.pose, &readings, &J);
  Eigen::VectorXd sigma(m);
  for (int i = 0; i < m; ++i) sigma[i] = layout.transducers[i].sigma;
  const PoseCovarianceResult all = PoseCovarianceFromJacobian(J, sigma);
  if (!all.ok) {
    out.position_bound = kSingularScore * ob.target_position;
    out.heading_bound_rad = kSingularScore * target_heading_rad;
    out.score = kSingularScore;
    return out;
  }
  out.ok = true;
  double pos = all.position_bound_2sigma;
  double head = all.heading_bound_2sigma_rad;
  if (ob.one_transducer_lost) {
    Eigen::MatrixXd J_lost(m - 1, 3);
    Eigen::VectorXd sigma_lost(m - 1);
    for (int i = 0; i < m; ++i) {
      for (int k = 0, row = 0; k < m; ++k) {
        if (k == i) continue;
        J_lost.row(row) = J.row(k);
        sigma_lost[row] = sigma[k];
        ++row;
      }
      const PoseCovarianceResult lost = PoseCovarianceFromJacobian(J_lost, sigma_lost);
      if (!lost.ok) {
        pos = std::max(pos, kSingularScore * ob.target_position);
        head = std::max(head, kSingularScore * target_heading_rad);
      } else {
        pos = std::max(pos, lost.position_bound_2sigma);
        head = std::max(head, lost.heading_bound_2sigma_rad);
      }
    }
  }
  // The seam's attitudes (ObjectiveSpec::seam_attitudes_deg).
  Eigen::VectorXd w;
  if (!ob.seam_attitudes_deg.empty()) w = sigma.array().square().inverse().matrix();
  for (const Eigen::Vector2d& att : ob.seam_attitudes_deg) {
    const Pose3 full(sample.pose.x, sample.pose.y, 0.0, DegToRad(att[0]), DegToRad(att[1]),
                     sample.pose.heading_rad);
    Eigen::VectorXd r3;
    Eigen::MatrixXd J3;
    PredictReadings3(layout, full, &r3, &J3);
    Eigen::MatrixXd A(m, 3);
    A << J3.col(kPoseX), J3.col(kPoseY), J3.col(kPoseHeading);
    Eigen::MatrixXd B(m, 3);
    B << J3.col(kPoseZ), J3.col(kPoseRoll), J3.col(kPosePitch);
    const PoseCovarianceResult tilted = PoseCovarianceFromJacobian(A, sigma);
    if (!tilted.ok) {
      pos = std::max(pos, kSingularScore * ob.target_position);
      head = std::max(head, kSingularScore * target_heading_rad);
      continue;
    }
    // G = P0 A^T W B: the fit's shift per unit error of (z, roll, pitch).
    const Eigen::Matrix3d G = tilted.covariance * A.transpose() * w.asDiagonal() * B;
    if (ob.seam_inclinometer_sigma_deg > 0) {
      const double s2 = std::pow(DegToRad(ob.seam_inclinometer_sigma_deg), 2);
      const Eigen::Vector3d n(ob.seam_floor_height_sigma * ob.seam_floor_height_sigma, s2, s2);
      const Eigen::Matrix3d P = tilted.covariance + G * n.asDiagonal() * G.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(P.topLeftCorner<2, 2>());
      pos = std::max(pos, 2.0 * std::sqrt(std::max(0.0, es.eigenvalues()[1])));
      head = std::max(head, 2.0 * std::sqrt(std::max(0.0, P(2, 2))));
    } else {
      const Eigen::Vector3d bias = G * Eigen::Vector3d(0.0, DegToRad(att[0]), DegToRad(att[1]));
      pos = std::max(pos, tilted.position_bound_2sigma + bias.head<2>().norm());
      head = std::max(head, tilted.heading_bound_2sigma_rad + std::abs(bias[2]));
    }
  }
  if (ob.sample_rate_error) {
    // The machine moves |v| / rate and turns |omega| / rate between samples.
    pos += sample.rate.head<2>().norm() / ob.sample_rate_hz;
    head += std::abs(sample.rate[2]) / ob.sample_rate_hz;
  }
  out.position_bound = pos;
  out.heading_bound_rad = head;
  out.score = std::max(pos / ob.target_position, head / target_heading_rad);

  if (ob.fault_target > 0 || with_guaranteed) {
    Eigen::VectorXd w(m);
    for (int i = 0; i < m; ++i) w[i] = 1.0 / (sigma[i] * sigma[i]);
    // J^+ = P J^T W: the linearised fit's response to length errors.
    const Eigen::MatrixXd J_pinv = all.covariance * J.transpose() * w.asDiagonal();
    if (ob.fault_target > 0) {
      // Redundancy numbers r_i = 1 - H_ii of the whitened hat matrix
      // H = W^1/2 J P J^T W^1/2; MDB_i = delta0 sigma_i / sqrt(r_i).
      double worst = 0.0;
      for (int i = 0; i < m; ++i) {
        const double h_ii = w[i] * J.row(i).dot(all.covariance * J.row(i).transpose());
        const double r_i = 1.0 - h_ii;
        const double mdb = r_i > 1e-9 ? ob.fault_noncentrality * sigma[i] / std::sqrt(r_i)
                                      : kSingularScore * ob.fault_target;
        worst = std::max(worst, mdb);
      }
      out.min_detectable_fault = worst;
      out.score = std::max(out.score, worst / ob.fault_target);
    }
    if (with_guaranteed) {
      const double eps = problem_.transducer.accuracy;
      double best = 0.0;
      for (long v = 0; v < (1L << m); ++v) {
        Eigen::Vector2d e_xy = Eigen::Vector2d::Zero();
        for (int i = 0; i < m; ++i) e_xy += ((v >> i) & 1 ? eps : -eps) * J_pinv.col(i).head<2>();
        best = std::max(best, e_xy.norm());
      }
      out.guaranteed_position = best;
      out.guaranteed_heading_rad = eps * J_pinv.row(2).cwiseAbs().sum();
    }
  }
  return out;
}

LayoutEvaluation LayoutEvaluator::Evaluate(const Layout& layout,
                                           const std::vector<PoseSample>& poses,
                                           bool with_guaranteed) const {
  LayoutEvaluation e;
  e.scores.reserve(poses.size());
  ConstraintValues& c = e.constraints;
  c.length = c.angle_deg = c.side = -std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < poses.size(); ++k) {
    const PoseScore s = ScorePose(layout, poses[k], with_guaranteed);
    e.scores.push_back(s);
    if (e.worst_index < 0 || s.score > e.worst_score) {
      e.worst_score = s.score;
      e.worst_index = static_cast<int>(k);
    }
    e.worst_position = std::max(e.worst_position, s.position_bound);
    e.worst_heading_rad = std::max(e.worst_heading_rad, s.heading_bound_rad);
    e.worst_guaranteed_position = std::max(e.worst_guaranteed_position, s.guaranteed_position);
    e.worst_guaranteed_heading_rad =
        std::max(e.worst_guaranteed_heading_rad, s.guaranteed_heading_rad);
    e.worst_min_detectable_fault = std::max(e.worst_min_detectable_fault, s.min_detectable_fault);
    const ConstraintValues pc = PoseConstraints(layout, poses[k].pose);
    c.length = std::max(c.length, pc.length);
    c.free_space += pc.free_space;
    c.body += pc.body;
    c.keep_out += pc.keep_out;
    c.angle_deg = std::max(c.angle_deg, pc.angle_deg);
    c.side = std::max(c.side, pc.side);
  }
  if (!std::isfinite(c.length)) c.length = -1.0;
  if (!std::isfinite(c.angle_deg)) c.angle_deg = -1.0;
  if (!std::isfinite(c.side)) c.side = -1.0;
  c.spacing = SpacingConstraint(layout);
  return e;
}

}  // namespace wirepose
