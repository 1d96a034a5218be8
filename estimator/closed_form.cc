// The IC 9254 closed-form solutions (eqs. 3-60), for any layout with the
// 2 anchors x 2 attachments topology of loop equations 3-6.
//
// Notation (paper): R3 = A2 - A1 (theta_3), R4 = M9 - A1 (cable T1, theta_4),
// R5 = M10 - A1 (T2), R6 = M9 - A2 (T3), R7 = M10 - A2 (T4), all in the local
// frame, and R8 = M9 - M10 in the machine frame (theta_8). Every length here
// is horizontal: a cable of 3-D length d between heights z_a and z_b spans
// sqrt(d^2 - (z_b - z_a)^2) in the plane of the trigonometry.
//
// Each law-of-cosines step of the paper (eqs. 19-20, 28-29, 34, 36, 40, 42,
// 46, 48) places the third vertex of a triangle whose sides are known. The
// paper writes it as an angle, alpha = +-acos(...), then theta_4 = theta_3 +
// alpha; ThirdVertex below computes the same point as cos(alpha) from the law
// of cosines and sin(alpha) from Kahan's stable form of Heron's formula, so
// that nearly flat triangles keep full precision (acos loses half the digits
// near 0 and pi). The sign of the angle is an explicit argument: for the
// anchor triangles it comes from the machine side (eq. 21 discussion), for the
// second triangles of the three-transducer solutions from a or b (eqs. 57-60).
#include "estimator/closed_form.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "estimator/cable_model.h"

namespace wirepose {
namespace {

double Cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}

int SignOf(double v) { return v > 0 ? 1 : (v < 0 ? -1 : 0); }

// True when the topology's anchor and attachment indices exist in the layout.
bool TopologyIndexesLayout(const Layout& layout,
                           const ClosedFormTopology& topo) {
  const int na = static_cast<int>(layout.anchors.size());
  const int nm = static_cast<int>(layout.attachments.size());
  return topo.anchor1 >= 0 && topo.anchor1 < na && topo.anchor2 >= 0 &&
         topo.anchor2 < na && topo.attachment9 >= 0 && topo.attachment9 < nm &&
         topo.attachment10 >= 0 && topo.attachment10 < nm;
}

std::string Num(double v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

ClosedFormSolution Fail(ClosedFormStatus status, std::string message) {
  ClosedFormSolution s;
  s.status = status;
  s.message = std::move(message);
  return s;
}

// The horizontal geometry of one topology, read from the layout.
struct Geometry {
  Eigen::Vector2d a1, a2;   // anchors, local frame (R1, R2)
  Eigen::Vector2d b9, b10;  // attachments, machine frame (R9, R10)
  double r3 = 0, r8 = 0;    // |R3|, |R8|
  double theta8 = 0;        // direction of R8 in the machine frame
  Eigen::Vector2d normal;   // unit normal of the anchor line, machine side
  // Side (+1 / -1) of the directed line A1 -> A2 on which the machine side
  // lies: the sign of alpha in eq. 21 (and of gamma in eq. 35) that puts the
  // attachment on the machine side. The paper takes "+" (so its lost figure 9
  // must have had the machine to the left of A1 -> A2); SCENARIO.md's nominal
  // layout has it to the right, so this is -1 there. Derived as sign(cross(R3,
  // normal)).
  int machine_side = 1;
  std::array<std::string, 4> ids;  // transducer ids of T1..T4, for messages
  std::string id_a1, id_a2, id_m9, id_m10;  // point ids, for messages
  // "A1-A2-M9 (T1, T3)": a triangle of the solution, named for messages only
  // when one is written (a solve that succeeds allocates nothing).
  struct TriangleName {
    const Geometry* g;
    const std::string *p, *q, *x;
    int cable1, cable2;
    std::string str() const {
      return *p + "-" + *q + "-" + *x + " (" + g->ids[cable1] + ", " +
             g->ids[cable2] + ")";
    }
  };
  TriangleName Triangle(const std::string& p, const std::string& q,
                        const std::string& x, int cable1, int cable2) const {
    return {this, &p, &q, &x, cable1, cable2};
  }
};

// Checks the topology against the layout and fills the geometry.
ClosedFormSolution ReadGeometry(const Layout& layout,
                                const ClosedFormTopology& topo, Geometry* g) {
  if (!TopologyIndexesLayout(layout, topo)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: topology does not index this layout's "
                "anchors/attachments");
  }
  const int anchor_of_role[4] = {topo.anchor1, topo.anchor1, topo.anchor2,
                                 topo.anchor2};
  const int attachment_of_role[4] = {topo.attachment9, topo.attachment10,
                                     topo.attachment9, topo.attachment10};
  for (int role = 0; role < 4; ++role) {
    const int t = topo.transducer[role];
    if (t < 0 || t >= layout.num_transducers() ||
        layout.transducers[t].anchor != anchor_of_role[role] ||
        layout.transducers[t].attachment != attachment_of_role[role]) {
      return Fail(ClosedFormStatus::kDegenerate,
                  "closed form: topology transducer T" +
                      std::to_string(role + 1) +
                      " does not join the topology's anchor and attachment");
    }
    g->ids[role] = layout.transducers[t].id;
  }
  g->id_a1 = layout.anchors[topo.anchor1].id;
  g->id_a2 = layout.anchors[topo.anchor2].id;
  g->id_m9 = layout.attachments[topo.attachment9].id;
  g->id_m10 = layout.attachments[topo.attachment10].id;
  g->a1 = layout.anchors[topo.anchor1].xyz_local.head<2>();
  g->a2 = layout.anchors[topo.anchor2].xyz_local.head<2>();
  g->b9 = layout.attachments[topo.attachment9].xyz_machine.head<2>();
  g->b10 = layout.attachments[topo.attachment10].xyz_machine.head<2>();
  const Eigen::Vector2d r3 = g->a2 - g->a1;
  const Eigen::Vector2d r8 = g->b9 - g->b10;  // eq. 10
  g->r3 = r3.norm();
  g->r8 = r8.norm();
  if (!(g->r3 > 0) || !std::isfinite(g->r3)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: anchors " + layout.anchors[topo.anchor1].id +
                    " and " + layout.anchors[topo.anchor2].id +
                    " coincide in the horizontal plane (r3 = 0)");
  }
  if (!(g->r8 > 0) || !std::isfinite(g->r8)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: attachments " +
                    layout.attachments[topo.attachment9].id + " and " +
                    layout.attachments[topo.attachment10].id +
                    " coincide in the horizontal plane (r8 = 0)");
  }
  g->theta8 = std::atan2(r8.y(), r8.x());
  const double n_norm = topo.machine_side_normal.norm();
  if (!(n_norm > 0) || !std::isfinite(n_norm)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: machine_side_normal is zero or not finite");
  }
  g->normal = topo.machine_side_normal / n_norm;
  const double side = Cross(r3, g->normal);
  // A normal (nearly) along the anchor line names no side.
  if (!(std::abs(side) > 1e-9 * g->r3)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: machine_side_normal runs along the anchor line");
  }
  g->machine_side = side > 0 ? 1 : -1;
  return ClosedFormSolution{ClosedFormStatus::kOk, Pose2(), ""};
}

// Horizontal length of role `role`'s cable from its reading:
// distance = zero_length + scale * reading (FORMATS.md, layout.h), then the
// horizontal projection sqrt(d^2 - dz^2).
ClosedFormSolution HorizontalOfRole(const Layout& layout,
                                    const ClosedFormTopology& topo,
                                    const Geometry& g,
                                    const Eigen::VectorXd& readings, int role,
                                    double tolerance, double* horizontal) {
  const int t = topo.transducer[role];
  const Transducer& tr = layout.transducers[t];
  const double reading = readings[t];
  if (!std::isfinite(reading)) {
    return Fail(
        ClosedFormStatus::kInvalidReading,
        "closed form: reading of " + g.ids[role] + " is missing or not finite");
  }
  const double d = ReadingToDistance(tr, reading);
  const double dz = layout.AttachmentOf(t)[2] - layout.AnchorOf(t)[2];
  if (!std::isfinite(d) || d < 0) {
    return Fail(ClosedFormStatus::kInvalidReading,
                "closed form: reading " + Num(reading) + " of " + g.ids[role] +
                    " gives a negative cable length " + Num(d));
  }
  const double h2 = (d - dz) * (d + dz);  // d^2 - dz^2 without cancellation
  if (h2 < 0) {
    if (std::abs(dz) - d > tolerance) {
      return Fail(ClosedFormStatus::kInvalidReading,
                  "closed form: cable length " + Num(d) + " of " + g.ids[role] +
                      " is shorter than its height difference " +
                      Num(std::abs(dz)));
    }
    *horizontal = 0.0;
  } else {
    *horizontal = std::sqrt(h2);
  }
  if (!std::isfinite(*horizontal)) {  // d^2 overflowed
    return Fail(ClosedFormStatus::kInvalidReading,
                "closed form: reading " + Num(reading) + " of " + g.ids[role] +
                    " is out of range");
  }
  return ClosedFormSolution{ClosedFormStatus::kOk, Pose2(), ""};
}

// The third vertex X of the triangle (P, Q, X) with |X - P| = r_p and
// |X - Q| = r_q, on side `side` of the directed line P -> Q (+1: left, i.e.
// cross(Q - P, X - P) > 0). With c = |Q - P| and phi the angle at P, the law
// of cosines (eq. 19) gives r_p cos(phi) = (r_p^2 - r_q^2 + c^2) / (2c), and
// r_p sin(phi) = 2 area / c with the area from Kahan's Heron formula.
// Lengths that miss a triangle inequality by at most `tolerance` give a flat
// triangle; a larger miss is kNoTriangle, a zero base kDegenerate. `what`
// names the triangle in messages.
ClosedFormSolution ThirdVertex(const Eigen::Vector2d& p,
                               const Eigen::Vector2d& q, double r_p, double r_q,
                               int side, double tolerance,
                               const Geometry::TriangleName& what,
                               Eigen::Vector2d* x) {
  const Eigen::Vector2d pq = q - p;
  const double c = pq.norm();
  if (!(c > 0) || !std::isfinite(c)) {
    return Fail(
        ClosedFormStatus::kDegenerate,
        "closed form: triangle " + what.str() + " has two vertices at one point");
  }
  // Triangle inequality: each side at most the sum of the other two.
  std::array<double, 3> s = {r_p, r_q, c};
  std::sort(s.begin(), s.end(),
            std::greater<double>());  // s[0] >= s[1] >= s[2]
  const double miss = s[0] - (s[1] + s[2]);
  if (miss > tolerance) {
    return Fail(ClosedFormStatus::kNoTriangle,
                "closed form: the lengths of triangle " + what.str() +
                    " violate the triangle inequality by " + Num(miss));
  }
  double along = ((r_p - r_q) * (r_p + r_q) + c * c) / (2.0 * c);
  // Kahan: area = 1/4 sqrt((a+(b+c)) (c-(a-b)) (c+(a-b)) (a+(b-c))), a>=b>=c.
  const double a = s[0], b = s[1], cc = s[2];
  const double prod =
      (a + (b + cc)) * (cc - (a - b)) * (cc + (a - b)) * (a + (b - cc));
  const double area = prod > 0 ? 0.25 * std::sqrt(prod) : 0.0;
  double height = 2.0 * area / c;
  if (miss > 0) {
    // Flat within tolerance: X on the line, at the end the lengths favour.
    height = 0.0;
    along = std::clamp(along, -r_p, r_p);
  }
  const Eigen::Vector2d u = pq / c;
  const Eigen::Vector2d v(-u.y(), u.x());  // u turned counter-clockwise
  *x = p + along * u + (side >= 0 ? height : -height) * v;
  return ClosedFormSolution{ClosedFormStatus::kOk, Pose2(), ""};
}

// The pose from the two attachments in the local frame: eq. 54 heading (atan2
// of both components, so the quadrant is right), then eqs. 55-56 (or 32-33,
// 38-39, 44-45, 50-51) position from attachment `from_m9 ? M9 : M10`.
Pose2 PoseFromAttachments(const Geometry& g, const Eigen::Vector2d& m9_local,
                          const Eigen::Vector2d& m10_local, bool from_m9) {
  const Eigen::Vector2d r8_local = m9_local - m10_local;  // A_B T R8, eq. 53
  const double psi =
      WrapAngle(std::atan2(r8_local.y(), r8_local.x()) - g.theta8);
  Pose2 pose(0, 0, psi);
  const Eigen::Vector2d origin =
      from_m9 ? Eigen::Vector2d(m9_local - pose.Rotation() * g.b9)
              : Eigen::Vector2d(m10_local - pose.Rotation() * g.b10);
  pose.x = origin.x();
  pose.y = origin.y();
  return pose;
}

// Distance of a local point from the anchor line, positive on the machine side.
double SideDistance(const Geometry& g, const Eigen::Vector2d& p_local) {
  return (p_local - g.a1).dot(g.normal);
}

// Final status: the side condition on the answer's attachments and on the
// reference pose (eq. 21 discussion).
ClosedFormSolution Finish(const Geometry& g, const Layout& layout,
                          const ClosedFormTopology& topo, const Pose2& pose,
                          const Eigen::Vector2d& m9_local,
                          const Eigen::Vector2d& m10_local,
                          const ClosedFormOptions& options) {
  ClosedFormSolution s;
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) ||
      !std::isfinite(pose.heading_rad)) {
    // Cannot happen for checked input; never hand out a NaN pose regardless.
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: the geometry gave no finite pose");
  }
  s.pose = pose;
  s.status = ClosedFormStatus::kOk;
  const std::string& id9 = layout.attachments[topo.attachment9].id;
  const std::string& id10 = layout.attachments[topo.attachment10].id;
  const double s9 = SideDistance(g, m9_local), s10 = SideDistance(g, m10_local);
  if (!(s9 > options.side_margin) || !(s10 > options.side_margin)) {
    s.status = ClosedFormStatus::kSideConditionViolated;
    s.message = "closed form: attachment " +
                (s9 <= options.side_margin ? id9 : id10) +
                " of the solution is on or across the anchor line (distance " +
                Num(std::min(s9, s10)) + "): the pose is ambiguous";
    return s;
  }
  if (options.reference.has_value() &&
      !SideConditionHolds(layout, topo, *options.reference,
                          options.side_margin)) {
    s.status = ClosedFormStatus::kSideConditionViolated;
    s.message =
        "closed form: at the reference pose an attachment is on or across the "
        "anchor line; the lengths cannot tell the pose from its mirror image "
        "(the solution is the machine-side one)";
  }
  return s;
}

// Reads the geometry and the horizontal lengths of the roles in `roles`.
ClosedFormSolution Prepare(const Layout& layout, const ClosedFormTopology& topo,
                           const Eigen::VectorXd& readings,
                           const std::vector<int>& roles,
                           const ClosedFormOptions& options, Geometry* g,
                           std::array<double, 4>* h) {
  ClosedFormSolution s = ReadGeometry(layout, topo, g);
  if (!s.ok()) return s;
  if (readings.size() != layout.num_transducers()) {
    return Fail(ClosedFormStatus::kInvalidReading,
                "closed form: " + std::to_string(readings.size()) +
                    " readings for " +
                    std::to_string(layout.num_transducers()) + " transducers");
  }
  for (int role : roles) {
    s = HorizontalOfRole(layout, topo, *g, readings, role,
                         options.triangle_tolerance, &(*h)[role]);
    if (!s.ok()) return s;
  }
  return s;
}

}  // namespace

const char* ClosedFormStatusName(ClosedFormStatus status) {
  switch (status) {
    case ClosedFormStatus::kOk:
      return "ok";
    case ClosedFormStatus::kInvalidReading:
      return "invalid_reading";
    case ClosedFormStatus::kNoTriangle:
      return "no_triangle";
    case ClosedFormStatus::kSideConditionViolated:
      return "side_condition_violated";
    case ClosedFormStatus::kDegenerate:
      return "degenerate";
  }
  return "unknown";
}

Status FindClosedFormTopology(const Layout& layout,
                              ClosedFormTopology* topology) {
  const int na = static_cast<int>(layout.anchors.size());
  const int nm = static_cast<int>(layout.attachments.size());
  // transducer_of[anchor][attachment]: the first transducer joining them.
  std::vector<std::vector<int>> transducer_of(na, std::vector<int>(nm, -1));
  for (int t = 0; t < layout.num_transducers(); ++t) {
    const int a = layout.transducers[t].anchor,
              m = layout.transducers[t].attachment;
    if (a < 0 || a >= na || m < 0 || m >= nm) continue;
    if (transducer_of[a][m] < 0) transducer_of[a][m] = t;
  }
  bool found_degenerate = false;
  for (int i = 0; i < na; ++i) {
    for (int j = i + 1; j < na; ++j) {
      for (int k = 0; k < nm; ++k) {
        for (int l = k + 1; l < nm; ++l) {
          const int t1 = transducer_of[i][k], t2 = transducer_of[i][l];
          const int t3 = transducer_of[j][k], t4 = transducer_of[j][l];
          if (t1 < 0 || t2 < 0 || t3 < 0 || t4 < 0) continue;
          const Eigen::Vector2d r3 = layout.anchors[j].xyz_local.head<2>() -
                                     layout.anchors[i].xyz_local.head<2>();
          const Eigen::Vector2d r8 =
              layout.attachments[k].xyz_machine.head<2>() -
              layout.attachments[l].xyz_machine.head<2>();
          if (!(r3.norm() > 0) || !(r8.norm() > 0)) {
            found_degenerate = true;
            continue;
          }
          ClosedFormTopology topo;
          topo.anchor1 = i;
          topo.anchor2 = j;
          topo.attachment9 = k;
          topo.attachment10 = l;
          topo.transducer = {t1, t2, t3, t4};
          // Machine side: the anchor line's normal with positive local x (the
          // paper's "positive x side"), or positive y if the line runs along x.
          Eigen::Vector2d n(-r3.y(), r3.x());
          n.normalize();
          if (std::abs(n.x()) > 1e-9) {
            if (n.x() < 0) n = -n;
          } else if (n.y() < 0) {
            n = -n;
          }
          topo.machine_side_normal = n;
          *topology = topo;
          return Status::Ok();
        }
      }
    }
  }
  if (found_degenerate) {
    return Status(
        StatusCode::kDegenerate,
        "layout '" + layout.name +
            "': every 2 anchors x 2 attachments group of transducers has two "
            "anchors or two attachments at the same horizontal point");
  }
  return InvalidArgument(
      "layout '" + layout.name +
      "': no two anchors are each joined by a transducer to the same two "
      "attachments (the 2 x 2 topology of IC 9254 loop equations 3-6)");
}

ClosedFormSolution SolveFourTransducer(const Layout& layout,
                                       const ClosedFormTopology& topology,
                                       const Eigen::VectorXd& readings,
                                       const ClosedFormOptions& options) {
  Geometry g;
  std::array<double, 4> h{};
  static const std::vector<int> kAllRoles = {0, 1, 2, 3};
  ClosedFormSolution s =
      Prepare(layout, topology, readings, kAllRoles, options, &g, &h);
  if (!s.ok()) return s;
  const double tol = options.triangle_tolerance;
  // Eqs. 20-21: M9 = A1 + R4 with theta_4 = theta_3 + alpha, alpha the angle at
  // A1 of the triangle (r3, r4 = T1, r6 = T3), signed to the machine side.
  Eigen::Vector2d m9, m10;
  s = ThirdVertex(g.a1, g.a2, h[0], h[2], g.machine_side, tol,
                  g.Triangle(g.id_a1, g.id_a2, g.id_m9, 0, 2), &m9);
  if (!s.ok()) return s;
  // Eqs. 46-47: M10 = A2 + R7 with theta_7 = theta_3 - pi -+ beta, beta the
  // angle at A2 of the triangle (r3, r7 = T4, r5 = T2). Seen from A2 the
  // machine side is on the other hand of A2 -> A1.
  s = ThirdVertex(g.a2, g.a1, h[3], h[1], -g.machine_side, tol,
                  g.Triangle(g.id_a2, g.id_a1, g.id_m10, 3, 1), &m10);
  if (!s.ok()) return s;
  if (!((m9 - m10).norm() > 0)) {
    return Fail(ClosedFormStatus::kDegenerate,
                "closed form: the readings put both attachments at one point");
  }
  // Eq. 54 (atan2 of R4 - R7 - R3 = A_B T R8) and eqs. 55-56 (position from
  // M9).
  const Pose2 pose = PoseFromAttachments(g, m9, m10, /*from_m9=*/true);
  s = Finish(g, layout, topology, pose, m9, m10, options);
  s.closure = (m9 - m10).norm() - g.r8;
  return s;
}

ThreeTransducerSolution SolveThreeTransducer(const Layout& layout,
                                             const ClosedFormTopology& topology,
                                             const Eigen::VectorXd& readings,
                                             int excluded,
                                             const ClosedFormOptions& options) {
  ThreeTransducerSolution out;
  auto fail_both = [&out](const ClosedFormSolution& s) {
    out.branch[0] = s;
    out.branch[1] = s;
    return out;
  };
  if (excluded < 0 || excluded > 3) {
    return fail_both(
        Fail(ClosedFormStatus::kInvalidReading, "closed form: excluded role " +
                                                    std::to_string(excluded) +
                                                    " is not 0..3 (T1..T4)"));
  }
  // Roles used: all but `excluded`.
  static const std::vector<int> kRoles[4] = {
      {1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
  Geometry g;
  std::array<double, 4> h{};
  ClosedFormSolution s =
      Prepare(layout, topology, readings, kRoles[excluded], options, &g, &h);
  if (!s.ok()) return fail_both(s);
  const double tol = options.triangle_tolerance;

  // First triangle: the attachment both used anchors reach, on the machine
  // side. Second triangle: the other attachment, on branch sign a or b.
  Eigen::Vector2d first;
  switch (excluded) {
    case 3:  // psi_4: eqs. 20-21, M9 from A1 (alpha)
      s = ThirdVertex(g.a1, g.a2, h[0], h[2], g.machine_side, tol,
                      g.Triangle(g.id_a1, g.id_a2, g.id_m9, 0, 2), &first);
      break;
    case 2:  // psi_3: eqs. 34-35, M10 from A1 (gamma)
      s = ThirdVertex(g.a1, g.a2, h[1], h[3], g.machine_side, tol,
                      g.Triangle(g.id_a1, g.id_a2, g.id_m10, 1, 3), &first);
      break;
    case 1:  // psi_2: eqs. 40-41, M9 from A2 (delta)
      s = ThirdVertex(g.a2, g.a1, h[2], h[0], -g.machine_side, tol,
                      g.Triangle(g.id_a2, g.id_a1, g.id_m9, 2, 0), &first);
      break;
    case 0:  // psi_1: eqs. 46-47, M10 from A2 (beta)
      s = ThirdVertex(g.a2, g.a1, h[3], h[1], -g.machine_side, tol,
                      g.Triangle(g.id_a2, g.id_a1, g.id_m10, 3, 1), &first);
      break;
  }
  if (!s.ok()) return fail_both(s);

  for (int k = 0; k < 2; ++k) {
    const int sign = k == 0 ? 1 : -1;
    Eigen::Vector2d m9, m10;
    ClosedFormSolution t;
    switch (excluded) {
      case 3:
        // Eqs. 29-30 / 57: psi_4 = a eps - theta_8 + theta_4, eps the angle at
        // A1 between R4 and A_B T R8. a = sign(cross(M10 - A1, M9 - A1)) > 0
        // puts M10 to the right of A1 -> M9.
        m9 = first;
        t = ThirdVertex(g.a1, m9, h[1], g.r8, -sign, tol,
                        g.Triangle(g.id_a1, g.id_m9, g.id_m10, 1, 0), &m10);
        break;
      case 2:
        // Eqs. 36-37 / 58: psi_3 = pi - a nu - theta_8 + theta_5, nu the angle
        // at M10; a > 0 puts M9 to the left of A1 -> M10.
        m10 = first;
        t = ThirdVertex(g.a1, m10, h[0], g.r8, sign, tol,
                        g.Triangle(g.id_a1, g.id_m10, g.id_m9, 0, 1), &m9);
        break;
      case 1:
        // Eqs. 42-43 / 59: psi_2 = b eta - theta_8 + theta_6, eta the angle at
        // A2 between R6 and A_B T R8; b > 0 puts M10 to the right of A2 -> M9.
        m9 = first;
        t = ThirdVertex(g.a2, m9, h[3], g.r8, -sign, tol,
                        g.Triangle(g.id_a2, g.id_m9, g.id_m10, 3, 2), &m10);
        break;
      case 0:
        // Eqs. 48-49 / 60: psi_1 = pi - b zeta - theta_8 + theta_7; b > 0 puts
        // M9 to the left of A2 -> M10.
        m10 = first;
        t = ThirdVertex(g.a2, m10, h[2], g.r8, sign, tol,
                        g.Triangle(g.id_a2, g.id_m10, g.id_m9, 2, 3), &m9);
        break;
    }
    if (!t.ok()) {
      out.branch[k] = t;
      continue;
    }
    // Position from the first attachment: eqs. 32-33 (psi_4, M9), 38-39
    // (psi_3, M10), 44-45 (psi_2, M9), 50-51 (psi_1, M10).
    const bool from_m9 = excluded == 3 || excluded == 1;
    const Pose2 pose = PoseFromAttachments(g, m9, m10, from_m9);
    out.branch[k] = Finish(g, layout, topology, pose, m9, m10, options);
  }
  return out;
}

int ThreeTransducerBranchSign(const Layout& layout,
                              const ClosedFormTopology& topology,
                              const Pose2& pose, int excluded) {
  if (excluded < 0 || excluded > 3 || !TopologyIndexesLayout(layout, topology))
    return 0;
  const Eigen::Vector2d m9 = pose.TransformToLocal(
      layout.attachments[topology.attachment9].xyz_machine.head<2>());
  const Eigen::Vector2d m10 = pose.TransformToLocal(
      layout.attachments[topology.attachment10].xyz_machine.head<2>());
  // a for psi_3, psi_4 (anchor A1); b for psi_1, psi_2 (anchor A2).
  const int anchor = excluded >= 2 ? topology.anchor1 : topology.anchor2;
  const Eigen::Vector2d a = layout.anchors[anchor].xyz_local.head<2>();
  return SignOf(Cross(m10 - a, m9 - a));
}

bool SideConditionHolds(const Layout& layout,
                        const ClosedFormTopology& topology, const Pose2& pose,
                        double margin) {
  if (!TopologyIndexesLayout(layout, topology)) return false;
  const Eigen::Vector2d a1 =
      layout.anchors[topology.anchor1].xyz_local.head<2>();
  const Eigen::Vector2d n = topology.machine_side_normal.normalized();
  for (int m : {topology.attachment9, topology.attachment10}) {
    const Eigen::Vector2d p =
        pose.TransformToLocal(layout.attachments[m].xyz_machine.head<2>());
    if (!((p - a1).dot(n) > margin)) return false;
  }
  return true;
}

ThreeTransducerTracker::ThreeTransducerTracker(
    const Layout& layout, const ClosedFormTopology& topology,
    const ThreeTransducerTrackerOptions& options)
    : layout_(layout), topology_(topology), options_(options) {
  options_.window = std::max(options_.window, 1);
  options_.degree = std::max(options_.degree, 0);
}

void ThreeTransducerTracker::Initialize(double t, const Pose2& pose) {
  for (int e = 0; e < 4; ++e) {
    const int sign = ThreeTransducerBranchSign(layout_, topology_, pose, e);
    sign_[e] = sign == 0 ? 1 : sign;
    history_[e].assign(1, Sample{t, pose});
  }
  initialized_ = true;
}

Pose2 ThreeTransducerTracker::Predict(int e, double t) const {
  const std::vector<Sample>& h = history_[e];
  const int n = static_cast<int>(h.size());
  const Sample& last = h.back();
  const int degree = std::min(options_.degree, n - 1);
  const double span = last.t - h.front().t;
  if (degree <= 0 || !(span > 0)) return last.pose;
  // Least squares in the scaled time tau = (t_i - t_last) / span in [-1, 0].
  Eigen::MatrixXd A(n, degree + 1);
  Eigen::MatrixXd Y(n, 3);
  for (int i = 0; i < n; ++i) {
    const double tau = (h[i].t - last.t) / span;
    double p = 1.0;
    for (int d = 0; d <= degree; ++d, p *= tau) A(i, d) = p;
    Y.row(i) = h[i].pose.ToVector().transpose();
  }
  const Eigen::MatrixXd coeff = A.colPivHouseholderQr().solve(Y);
  const double tau = (t - last.t) / span;
  Eigen::RowVectorXd basis(degree + 1);
  double p = 1.0;
  for (int d = 0; d <= degree; ++d, p *= tau) basis[d] = p;
  const Eigen::Vector3d v = (basis * coeff).transpose();
  if (!v.allFinite()) return last.pose;
  return Pose2::FromVector(v);
}

ClosedFormSolution ThreeTransducerTracker::Update(
    double t, const Eigen::VectorXd& readings, int excluded,
    const std::optional<Pose2>& corroboration) {
  if (excluded < 0 || excluded > 3) {
    return Fail(ClosedFormStatus::kInvalidReading,
                "closed form: excluded role " + std::to_string(excluded) +
                    " is not 0..3 (T1..T4)");
  }
  const int e = excluded;
  ClosedFormOptions options;
  options.triangle_tolerance = options_.triangle_tolerance;
  if (options.triangle_tolerance < 0) {
    double sum_sigma = 0.0;
    for (int role = 0; role < 4; ++role) {
      const int ti = topology_.transducer[role];
      if (role != e && ti >= 0 && ti < layout_.num_transducers()) {
        sum_sigma += layout_.transducers[ti].sigma;
      }
    }
    options.triangle_tolerance = std::max(3.0 * sum_sigma, 1e-9);
  }
  Pose2 predicted;
  if (corroboration.has_value()) {
    predicted = *corroboration;
  } else if (initialized_) {
    predicted = Predict(e, t);
  }
  const bool have_target = corroboration.has_value() || initialized_;
  if (have_target) {
    options.reference =
        Pose2(predicted.x, predicted.y, WrapAngle(predicted.heading_rad));
  }
  const ThreeTransducerSolution both =
      SolveThreeTransducer(layout_, topology_, readings, e, options);
  auto usable = [](const ClosedFormSolution& s) {
    return s.status == ClosedFormStatus::kOk ||
           s.status == ClosedFormStatus::kSideConditionViolated;
  };
  int chosen = sign_[e] > 0 ? 0 : 1;
  if (have_target) {
    // The branch nearest the prediction (or the corroborating pose); heading
    // weighted by r8 so both terms are lengths (the attachment displacement a
    // heading error causes).
    const double r8 =
        (layout_.attachments[topology_.attachment9].xyz_machine.head<2>() -
         layout_.attachments[topology_.attachment10].xyz_machine.head<2>())
            .norm();
    std::array<double, 2> cost;
    for (int k = 0; k < 2; ++k) {
      cost[k] = std::numeric_limits<double>::infinity();
      if (!usable(both.branch[k])) continue;
      const Pose2& p = both.branch[k].pose;
      const double dpos = (p.Translation() - predicted.Translation()).norm();
      const double dh =
          std::abs(WrapAngle(p.heading_rad - predicted.heading_rad)) * r8;
      cost[k] = dpos + dh;
    }
    // Switch only when the other branch is clearly nearer: where the sign
    // flips both branches coincide, and the current sign is kept.
    const int other = 1 - chosen;
    if (cost[other] < cost[chosen] - 1e-12) chosen = other;
  }
  const ClosedFormSolution& result = both.branch[chosen];
  if (!usable(result)) return result;
  if (!initialized_) {
    // Started without a known pose: track every solution from this answer.
    Initialize(t, result.pose);
    sign_[e] = chosen == 0 ? 1 : -1;
    return result;
  }
  sign_[e] = chosen == 0 ? 1 : -1;
  // Append to the history, unwrapping the heading along the track.
  std::vector<Sample>& h = history_[e];
  Sample sample{t, result.pose};
  sample.pose.heading_rad =
      h.back().pose.heading_rad +
      WrapAngle(result.pose.heading_rad - h.back().pose.heading_rad);
  if (t <= h.back().t) h.pop_back();  // a repeated time replaces its sample
  h.push_back(sample);
  if (static_cast<int>(h.size()) > options_.window) h.erase(h.begin());
  return result;
}

}  // namespace wirepose
