// Seam: the floor of a coal seam that is not flat, and the full pose of a
// machine resting on it (SCENARIO.md "Seam (3-D)", FORMATS.md "Full pose").
//
// The floor is a height field h(x, y) in the local frame (layout units, z up),
// with h(0, 0) = 0: the anchors stand on the floor at the local origin. Kinds:
//   flat            h = 0
//   gradient        h = -tan(slope) * (x cos(dir) + y sin(dir)): a constant
//                   slope falling towards the downhill direction `dir`
//                   (degrees counter-clockwise from local +x)
//   rolls           undulating rolls, IC 9254: "gradient does not typically
//                   exceed 5 deg over an occasional roll between 20 to 50 ft
//                   wide"; a sum of K <= 4 sinusoids along one direction r,
//                     h = sum_k A_k (sin(2 pi s / L_k + phi_k) - sin(phi_k)),
//                     s = x cos(r) + y sin(r),
//                   with A_k 2 pi / L_k = tan(roll_slope) / K, so the rolls'
//                   slope never exceeds roll_slope (a single roll reaches it)
//   gradient+rolls  the sum of both.
//
// The machine rests on its footprint (SCENARIO.md: body 0 <= x <= 34,
// |y| <= 5.5 ft in the machine frame). Its pose: the least-squares plane
// through the floor heights at a regular grid of footprint points, in the
// machine's heading frame (u forward, v left), h ~ c0 + cu u + cv v, gives
//   z = c0 (the plane at the machine-frame origin, the rear centre),
//   pitch = atan(-cu)               (positive pitch lowers the +x end),
//   roll  = atan(cv cos(pitch))     (positive roll lowers the -y side),
// which makes the body's z axis R e_z (R = Rz(heading) Ry(pitch) Rx(roll))
// the plane's normal exactly. The grid is sampled at horizontal offsets
// (u, v) from the origin (the footprint's projection foreshortened by
// cos(tilt) is ignored: at 5 deg it moves the front row by 0.13 ft, which
// changes nothing on a plane and very little on a 20-50 ft roll).
//
//   SeamOptions o;  o.kind = SeamKind::kGradient;  o.slope_deg = 5;
//   SeamFloor floor;
//   Status s = SeamFloor::Create(o, layout.units, &floor);
//   Pose3 truth = floor.PoseOn(planar_pose);   // z, roll, pitch from the floor
#ifndef WIREPOSE_SIMULATOR_SEAM_H_
#define WIREPOSE_SIMULATOR_SEAM_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"

namespace wirepose {

enum class SeamKind { kFlat, kGradient, kRolls, kGradientRolls };
// "flat", "gradient", "rolls", "gradient+rolls".
const char* SeamKindName(SeamKind kind);
bool ParseSeamKind(const std::string& name, SeamKind* kind);

struct SeamOptions {
  SeamKind kind = SeamKind::kFlat;
  // gradient: the floor's slope (degrees, [0, 45]) and the direction it falls
  // towards (degrees counter-clockwise from local +x).
  double slope_deg = 0.0;
  double direction_deg = 0.0;
  // rolls: the largest slope of their sum (degrees, [0, 45]; IC 9254: up to
  // 5), the direction along which the height varies (degrees from local +x;
  // 0 = along the entry, the crests across it), the wavelengths (layout
  // units, > 0, one to four; IC 9254: 20 to 50 ft) and their phases (degrees;
  // empty = all 0, else one per wavelength).
  double roll_slope_deg = 5.0;
  double roll_direction_deg = 0.0;
  std::vector<double> wavelengths;
  std::vector<double> phases_deg;
  // The machine's footprint in its frame, layout units: 0 <= x <= length,
  // |y| <= half_width; 0 means SCENARIO.md's body (34 ft, 5.5 ft) in the
  // layout's units. Grid of nx x ny points, corners included (>= 2 each);
  // the default spaces them 1 ft apart on the SCENARIO body.
  double footprint_length = 0.0;
  double footprint_half_width = 0.0;
  int footprint_nx = 35;
  int footprint_ny = 12;

  bool has_gradient() const {
    return kind == SeamKind::kGradient || kind == SeamKind::kGradientRolls;
  }
  bool has_rolls() const { return kind == SeamKind::kRolls || kind == SeamKind::kGradientRolls; }
  // kInvalidArgument with the field and the rule: a NaN or infinite number, a
  // slope outside [0, 45] deg (or gradient and rolls together steeper than
  // 45 deg), no wavelength or a wavelength <= 0 with rolls, more than four,
  // phases not one per wavelength, a footprint <= 0 or a grid under 2 x 2.
  Status Validate() const;
};

// The least-squares plane under the footprint, in the heading frame.
struct FootprintPlane {
  double z = 0.0;        // plane height at the machine-frame origin
  double slope_u = 0.0;  // dh/du along the machine's heading
  double slope_v = 0.0;  // dh/dv to its left
};

class SeamFloor {
 public:
  // A flat floor (every pose planar).
  SeamFloor() = default;
  // Validates `options`, fills the footprint default from `units`.
  static Status Create(const SeamOptions& options, LengthUnit units, SeamFloor* floor);

  bool flat() const { return options_.kind == SeamKind::kFlat; }
  const SeamOptions& options() const { return options_; }

  // Floor height and its gradient (dh/dx, dh/dy) at a local point.
  double Height(double x, double y) const;
  Eigen::Vector2d Gradient(double x, double y) const;

  FootprintPlane PlaneUnder(const Pose2& local_T_machine) const;
  // The machine at this planar pose resting on the floor: x, y, heading as
  // given, z, roll and pitch from PlaneUnder (see the top of this file). A
  // flat floor gives Pose3(local_T_machine) exactly (z = roll = pitch = 0).
  Pose3 PoseOn(const Pose2& local_T_machine) const;

 private:
  SeamOptions options_;
  double gradient_tan_ = 0.0;            // tan(slope_deg)
  std::vector<double> roll_amplitude_;   // A_k
  std::vector<double> roll_wavenumber_;  // 2 pi / L_k
  std::vector<double> roll_phase_rad_;
  // Footprint grid (heading frame) and the rows of the least-squares
  // pseudo-inverse that give c0, cu, cv from the heights at the grid.
  std::vector<Eigen::Vector2d> grid_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> plane_from_heights_;
};

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_SEAM_H_
