#include "estimator/cable_model.h"

namespace wirepose {

Eigen::Vector3d AttachmentInLocal(const Eigen::Vector3d& attachment_machine,
                                  const Pose2& local_T_machine) {
  const Eigen::Vector2d p = local_T_machine.TransformToLocal(attachment_machine.head<2>());
  return {p[0], p[1], attachment_machine[2]};
}

double CableDistance(const Eigen::Vector3d& anchor_local, const Eigen::Vector3d& attachment_machine,
                     const Pose2& local_T_machine, Eigen::RowVector3d* J_distance_pose) {
  const double c = std::cos(local_T_machine.heading_rad);
  const double s = std::sin(local_T_machine.heading_rad);
  const double bx = attachment_machine[0], by = attachment_machine[1];
  const double dx = local_T_machine.x + c * bx - s * by - anchor_local[0];
  const double dy = local_T_machine.y + s * bx + c * by - anchor_local[1];
  const double dz = attachment_machine[2] - anchor_local[2];
  const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (J_distance_pose != nullptr) {
    if (d > 0) {
      // d(p)/d(heading) = R'(heading) * b = (-s bx - c by, c bx - s by).
      const double dpx = -s * bx - c * by;
      const double dpy = c * bx - s * by;
      *J_distance_pose << dx / d, dy / d, (dx * dpx + dy * dpy) / d;
    } else {
      J_distance_pose->setZero();
    }
  }
  return d;
}

void PredictDistances(const Layout& layout, const Pose2& local_T_machine,
                      Eigen::VectorXd* distances, Eigen::MatrixXd* J) {
  const int n = layout.num_transducers();
  distances->resize(n);
  if (J != nullptr) J->resize(n, 3);
  Eigen::RowVector3d row;
  for (int i = 0; i < n; ++i) {
    (*distances)[i] = CableDistance(layout.AnchorOf(i), layout.AttachmentOf(i), local_T_machine,
                                    J ? &row : nullptr);
    if (J != nullptr) J->row(i) = row;
  }
}

void PredictReadings(const Layout& layout, const Pose2& local_T_machine, Eigen::VectorXd* readings,
                     Eigen::MatrixXd* J) {
  PredictDistances(layout, local_T_machine, readings, J);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    (*readings)[i] = ((*readings)[i] - t.zero_length) / t.scale;
    if (J != nullptr) J->row(i) /= t.scale;
  }
}

double CableDistance3(const Eigen::Vector3d& anchor_local,
                      const Eigen::Vector3d& attachment_machine, const Pose3& pose,
                      Eigen::Matrix<double, 1, 6>* J_distance_pose) {
  // The planar formula on the tilted attachment b' = Ry Rx b (pose3.h).
  const bool tilted = pose.roll_rad != 0.0 || pose.pitch_rad != 0.0;
  const Eigen::Matrix3d T =
      tilted ? TiltRotation(pose.roll_rad, pose.pitch_rad) : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d b = tilted ? Eigen::Vector3d(T * attachment_machine) : attachment_machine;
  const double c = std::cos(pose.heading_rad);
  const double s = std::sin(pose.heading_rad);
  const double dx = pose.x + c * b[0] - s * b[1] - anchor_local[0];
  const double dy = pose.y + s * b[0] + c * b[1] - anchor_local[1];
  const double dz = (pose.z + b[2]) - anchor_local[2];
  const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (J_distance_pose != nullptr) {
    if (d > 0) {
      const Eigen::Vector3d u(dx / d, dy / d, dz / d);
      Eigen::Matrix3d rz;
      rz << c, -s, 0, s, c, 0, 0, 0, 1;
      const double cr = std::cos(pose.roll_rad), sr = std::sin(pose.roll_rad);
      const double cp = std::cos(pose.pitch_rad), sp = std::sin(pose.pitch_rad);
      Eigen::Matrix3d ry, rx, dry, drx;
      ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
      rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
      dry << -sp, 0, cp, 0, 0, 0, -cp, 0, -sp;
      drx << 0, 0, 0, 0, -sr, -cr, 0, cr, -sr;
      const Eigen::Vector3d dq_roll = rz * (ry * (drx * attachment_machine));
      const Eigen::Vector3d dq_pitch = rz * (dry * (rx * attachment_machine));
      const double dpx = -s * b[0] - c * b[1];
      const double dpy = c * b[0] - s * b[1];
      *J_distance_pose << u[0], u[1], u[2], u.dot(dq_roll), u.dot(dq_pitch),
          (dx * dpx + dy * dpy) / d;
    } else {
      J_distance_pose->setZero();
    }
  }
  return d;
}

void PredictDistances3(const Layout& layout, const Pose3& pose, Eigen::VectorXd* distances,
                       Eigen::MatrixXd* J) {
  const int n = layout.num_transducers();
  distances->resize(n);
  if (J != nullptr) J->resize(n, 6);
  Eigen::Matrix<double, 1, 6> row;
  for (int i = 0; i < n; ++i) {
    (*distances)[i] =
        CableDistance3(layout.AnchorOf(i), layout.AttachmentOf(i), pose, J ? &row : nullptr);
    if (J != nullptr) J->row(i) = row;
  }
}

void PredictReadings3(const Layout& layout, const Pose3& pose, Eigen::VectorXd* readings,
                      Eigen::MatrixXd* J) {
  PredictDistances3(layout, pose, readings, J);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    (*readings)[i] = ((*readings)[i] - t.zero_length) / t.scale;
    if (J != nullptr) J->row(i) /= t.scale;
  }
}

}  // namespace wirepose
