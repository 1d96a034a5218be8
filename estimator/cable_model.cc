#include "estimator/cable_model.h"

namespace wirepose {

Eigen::Vector3d AttachmentInLocal(const Eigen::Vector3d& attachment_machine,
                                  const Pose2& local_T_machine) {
  const Eigen::Vector2d p =
      local_T_machine.TransformToLocal(attachment_machine.head<2>());
  return {p[0], p[1], attachment_machine[2]};
}

double CableDistance(const Eigen::Vector3d& anchor_local,
                     const Eigen::Vector3d& attachment_machine,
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
    (*distances)[i] = CableDistance(layout.AnchorOf(i), layout.AttachmentOf(i),
                                    local_T_machine, J ? &row : nullptr);
    if (J != nullptr) J->row(i) = row;
  }
}

void PredictReadings(const Layout& layout, const Pose2& local_T_machine,
                     Eigen::VectorXd* readings, Eigen::MatrixXd* J) {
  PredictDistances(layout, local_T_machine, readings, J);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    (*readings)[i] = ((*readings)[i] - t.zero_length) / t.scale;
    if (J != nullptr) J->row(i) /= t.scale;
  }
}

}  // namespace wirepose
