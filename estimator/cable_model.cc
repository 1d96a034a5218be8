#include "estimator/cable_model.h"

namespace wirepose {

Eigen::Vector3d AttachmentInLocal(const Eigen::Vector3d& attachment_machine,
                                  const Pose2& local_T_machine) {
  const Eigen::Vector2d p = local_T_machine.TransformToLocal(attachment_machine.head<2>());
  return {p[0], p[1], attachment_machine[2]};
}

double AddBearingBias(const Eigen::Vector2d& bias, double vx, double vy, double c, double s,
                      double dqx, double dqy, double* J, double* H) {
  const double r2 = vx * vx + vy * vy;
  if (!(r2 > 0)) return 0.0;
  const double mx = c * vx + s * vy, my = c * vy - s * vx;  // v in the machine frame
  const double cos2 = (mx * mx - my * my) / r2, sin2 = 2.0 * mx * my / r2;
  const double B = bias[0] * cos2 + bias[1] * sin2;
  if (J == nullptr) return B;
  // psi = atan2(vy, vx) - heading with v = anchor - q: dpsi/dq = (vy, -vx) / r2,
  // and q moves by (1, 0), (0, 1), dq along x, y, heading.
  const double B1 = 2.0 * (bias[1] * cos2 - bias[0] * sin2);  // dB/dpsi
  const double g[3] = {vy / r2, -vx / r2, (vy * dqx - vx * dqy) / r2 - 1.0};
  for (int k = 0; k < 3; ++k) J[k] += B1 * g[k];
  if (H != nullptr) {
    // d2B = B'' g g^T + B' d2psi with B'' = -4 B; d2psi = D^T Hphi D (+ the
    // heading's own curvature of q in hh), D = [e_x, e_y, dq] the moves of q,
    // Hphi = [[a, b], [b, -a]] the Hessian of atan2 in v (a sign-free form:
    // v = anchor - q enters twice), d2v/dheading2 = (dqy, -dqx).
    const double r4 = r2 * r2;
    const double a = 2.0 * vx * vy / r4, b = (vy * vy - vx * vx) / r4;
    const double hxh = a * dqx + b * dqy, hyh = b * dqx - a * dqy;
    const double hpsi[6] = {a, b, hxh, -a, hyh, dqx * hxh + dqy * hyh - (vy * dqy + vx * dqx) / r2};
    const int kk[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    for (int q = 0; q < 6; ++q) H[q] += -4.0 * B * g[kk[q][0]] * g[kk[q][1]] + B1 * hpsi[q];
  }
  return B;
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

double CableDistance(const Layout& layout, int transducer, const Pose2& local_T_machine,
                     Eigen::RowVector3d* J_distance_pose) {
  const Eigen::Vector3d& a = layout.AnchorOf(transducer);
  const Attachment& m = layout.attachments[layout.transducers[transducer].attachment];
  double d = CableDistance(a, m.xyz_machine, local_T_machine, J_distance_pose);
  if (!m.has_bearing_bias()) return d;
  const double c = std::cos(local_T_machine.heading_rad);
  const double s = std::sin(local_T_machine.heading_rad);
  const double bx = m.xyz_machine[0], by = m.xyz_machine[1];
  // v = -(q - a), in CableDistance's operand order.
  const double vx = -(local_T_machine.x + c * bx - s * by - a[0]);
  const double vy = -(local_T_machine.y + s * bx + c * by - a[1]);
  double j[3] = {0.0, 0.0, 0.0};
  d += AddBearingBias(m.bearing_bias, vx, vy, c, s, -s * bx - c * by, c * bx - s * by,
                      J_distance_pose != nullptr ? j : nullptr);
  if (J_distance_pose != nullptr) *J_distance_pose += Eigen::RowVector3d(j[0], j[1], j[2]);
  return d;
}

void PredictDistances(const Layout& layout, const Pose2& local_T_machine,
                      Eigen::VectorXd* distances, Eigen::MatrixXd* J) {
  const int n = layout.num_transducers();
  distances->resize(n);
  if (J != nullptr) J->resize(n, 3);
  Eigen::RowVector3d row;
  for (int i = 0; i < n; ++i) {
    (*distances)[i] = CableDistance(layout, i, local_T_machine, J ? &row : nullptr);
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

namespace {
// CableDistance3 with (bias not null) the attachment's bearing bias.
double CableDistance3Impl(const Eigen::Vector3d& anchor_local,
                          const Eigen::Vector3d& attachment_machine, const Eigen::Vector2d* bias,
                          const Pose3& pose, Eigen::Matrix<double, 1, 6>* J_distance_pose) {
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
      if (bias != nullptr) {
        double j[3] = {0.0, 0.0, 0.0};
        AddBearingBias(*bias, -dx, -dy, c, s, dpx, dpy, j);
        // dB/dq is (j[0], j[1]): q's horizontal moves with roll and pitch.
        (*J_distance_pose)[0] += j[0];
        (*J_distance_pose)[1] += j[1];
        (*J_distance_pose)[3] += j[0] * dq_roll[0] + j[1] * dq_roll[1];
        (*J_distance_pose)[4] += j[0] * dq_pitch[0] + j[1] * dq_pitch[1];
        (*J_distance_pose)[5] += j[2];
      }
    } else {
      J_distance_pose->setZero();
    }
  }
  if (bias != nullptr) {
    const double dpx = -s * b[0] - c * b[1];
    const double dpy = c * b[0] - s * b[1];
    return d + AddBearingBias(*bias, -dx, -dy, c, s, dpx, dpy, nullptr);
  }
  return d;
}
}  // namespace

double CableDistance3(const Eigen::Vector3d& anchor_local,
                      const Eigen::Vector3d& attachment_machine, const Pose3& pose,
                      Eigen::Matrix<double, 1, 6>* J_distance_pose) {
  return CableDistance3Impl(anchor_local, attachment_machine, nullptr, pose, J_distance_pose);
}

void PredictDistances3(const Layout& layout, const Pose3& pose, Eigen::VectorXd* distances,
                       Eigen::MatrixXd* J) {
  const int n = layout.num_transducers();
  distances->resize(n);
  if (J != nullptr) J->resize(n, 6);
  Eigen::Matrix<double, 1, 6> row;
  for (int i = 0; i < n; ++i) {
    const Attachment& m = layout.attachments[layout.transducers[i].attachment];
    (*distances)[i] = CableDistance3Impl(layout.AnchorOf(i), m.xyz_machine,
                                         m.has_bearing_bias() ? &m.bearing_bias : nullptr, pose,
                                         J ? &row : nullptr);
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
