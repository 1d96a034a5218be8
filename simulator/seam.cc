#include "simulator/seam.h"

#include <Eigen/Dense>
#include <cmath>

#include "common/text_format.h"

namespace wirepose {
namespace {

constexpr double kMaxSlopeDeg = 45.0;
constexpr double kBodyLengthFt = 34.0;    // SCENARIO.md: 0 <= x <= 34
constexpr double kBodyHalfWidthFt = 5.5;  // |y| <= 5.5
constexpr int kMaxRolls = 4;

Status CheckFinite(double v, const std::string& name) {
  if (!std::isfinite(v)) return InvalidArgument("seam: " + name + " must be a finite number");
  return Status::Ok();
}

Status CheckSlope(double v, const std::string& name) {
  Status s = CheckFinite(v, name);
  if (!s.ok()) return s;
  if (!(v >= 0.0 && v <= kMaxSlopeDeg)) {
    return InvalidArgument("seam: " + name + " = " + Significant(v, 6) +
                           " deg: expected 0 to 45 deg (IC 9254: a seam's gradient does not "
                           "typically exceed 5 deg)");
  }
  return Status::Ok();
}

}  // namespace

const char* SeamKindName(SeamKind kind) {
  switch (kind) {
    case SeamKind::kFlat:
      return "flat";
    case SeamKind::kGradient:
      return "gradient";
    case SeamKind::kRolls:
      return "rolls";
    case SeamKind::kGradientRolls:
      return "gradient+rolls";
  }
  return "?";
}

bool ParseSeamKind(const std::string& name, SeamKind* kind) {
  for (SeamKind k :
       {SeamKind::kFlat, SeamKind::kGradient, SeamKind::kRolls, SeamKind::kGradientRolls}) {
    if (name == SeamKindName(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

Status SeamOptions::Validate() const {
  Status s;
  if (!(s = CheckSlope(slope_deg, "slope_deg")).ok()) return s;
  if (!(s = CheckFinite(direction_deg, "direction_deg")).ok()) return s;
  if (!(s = CheckSlope(roll_slope_deg, "roll_slope_deg")).ok()) return s;
  if (!(s = CheckFinite(roll_direction_deg, "roll_direction_deg")).ok()) return s;
  for (double w : wavelengths) {
    if (!(s = CheckFinite(w, "wavelength")).ok()) return s;
    if (!(w > 0)) {
      return InvalidArgument("seam: wavelength " + Significant(w, 6) + " must be > 0");
    }
  }
  for (double p : phases_deg) {
    if (!(s = CheckFinite(p, "phase_deg")).ok()) return s;
  }
  if (has_rolls()) {
    if (wavelengths.empty()) {
      return InvalidArgument("seam: rolls need at least one wavelength (IC 9254: 20 to 50 ft)");
    }
    if (wavelengths.size() > static_cast<size_t>(kMaxRolls)) {
      return InvalidArgument("seam: at most 4 roll wavelengths, got " +
                             std::to_string(wavelengths.size()));
    }
    if (!phases_deg.empty() && phases_deg.size() != wavelengths.size()) {
      return InvalidArgument("seam: " + std::to_string(phases_deg.size()) + " phases for " +
                             std::to_string(wavelengths.size()) +
                             " wavelengths (one each, or none)");
    }
  }
  // The steepest the floor can be: |grad h| <= tan(slope) + tan(roll_slope).
  const double steepest = (has_gradient() ? std::tan(DegToRad(slope_deg)) : 0.0) +
                          (has_rolls() ? std::tan(DegToRad(roll_slope_deg)) : 0.0);
  if (steepest > 1.0 + 1e-12) {
    return InvalidArgument("seam: gradient and rolls together reach " +
                           Significant(RadToDeg(std::atan(steepest)), 4) + " deg, beyond 45 deg");
  }
  if (!(s = CheckFinite(footprint_length, "footprint_length")).ok()) return s;
  if (!(s = CheckFinite(footprint_half_width, "footprint_half_width")).ok()) return s;
  if (footprint_length < 0 || footprint_half_width < 0) {
    return InvalidArgument("seam: footprint length and half width must be > 0 (0: SCENARIO.md)");
  }
  if (footprint_nx < 2 || footprint_ny < 2 || footprint_nx > 1000 || footprint_ny > 1000) {
    return InvalidArgument("seam: footprint grid must be 2 to 1000 points each way");
  }
  return Status::Ok();
}

Status SeamFloor::Create(const SeamOptions& options, LengthUnit units, SeamFloor* floor) {
  Status s = options.Validate();
  if (!s.ok()) return s;
  SeamFloor f;
  f.options_ = options;
  const double units_per_ft = 0.3048 / MetersPerUnit(units);
  if (f.options_.footprint_length == 0) f.options_.footprint_length = kBodyLengthFt * units_per_ft;
  if (f.options_.footprint_half_width == 0) {
    f.options_.footprint_half_width = kBodyHalfWidthFt * units_per_ft;
  }
  const SeamOptions& o = f.options_;
  if (o.has_gradient()) f.gradient_tan_ = std::tan(DegToRad(o.slope_deg));
  if (o.has_rolls()) {
    const double k = static_cast<double>(o.wavelengths.size());
    const double slope_each = std::tan(DegToRad(o.roll_slope_deg)) / k;
    for (size_t i = 0; i < o.wavelengths.size(); ++i) {
      const double wavenumber = 2.0 * kPi / o.wavelengths[i];
      f.roll_wavenumber_.push_back(wavenumber);
      f.roll_amplitude_.push_back(slope_each / wavenumber);
      f.roll_phase_rad_.push_back(o.phases_deg.empty() ? 0.0 : DegToRad(o.phases_deg[i]));
    }
  }
  // Footprint grid and the least-squares plane h = c0 + cu u + cv v through
  // it: c = (A^T A)^-1 A^T h with rows A_i = (1, u_i, v_i), fixed per grid.
  const int n = o.footprint_nx * o.footprint_ny;
  Eigen::MatrixXd a(n, 3);
  for (int i = 0; i < o.footprint_nx; ++i) {
    for (int j = 0; j < o.footprint_ny; ++j) {
      const double u = o.footprint_length * i / (o.footprint_nx - 1);
      const double v =
          -o.footprint_half_width + 2.0 * o.footprint_half_width * j / (o.footprint_ny - 1);
      a.row(static_cast<int>(f.grid_.size())) << 1.0, u, v;
      f.grid_.emplace_back(u, v);
    }
  }
  const Eigen::Matrix3d normal = a.transpose() * a;
  f.plane_from_heights_ = normal.ldlt().solve(a.transpose());
  *floor = f;
  return Status::Ok();
}

double SeamFloor::Height(double x, double y) const {
  if (flat()) return 0.0;
  double h = 0.0;
  if (options_.has_gradient()) {
    const double d = DegToRad(options_.direction_deg);
    h -= gradient_tan_ * (x * std::cos(d) + y * std::sin(d));
  }
  if (options_.has_rolls()) {
    const double r = DegToRad(options_.roll_direction_deg);
    const double s = x * std::cos(r) + y * std::sin(r);
    for (size_t k = 0; k < roll_amplitude_.size(); ++k) {
      h += roll_amplitude_[k] *
           (std::sin(roll_wavenumber_[k] * s + roll_phase_rad_[k]) - std::sin(roll_phase_rad_[k]));
    }
  }
  return h;
}

Eigen::Vector2d SeamFloor::Gradient(double x, double y) const {
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  if (flat()) return g;
  if (options_.has_gradient()) {
    const double d = DegToRad(options_.direction_deg);
    g -= gradient_tan_ * Eigen::Vector2d(std::cos(d), std::sin(d));
  }
  if (options_.has_rolls()) {
    const double r = DegToRad(options_.roll_direction_deg);
    const double s = x * std::cos(r) + y * std::sin(r);
    double dh_ds = 0.0;
    for (size_t k = 0; k < roll_amplitude_.size(); ++k) {
      dh_ds += roll_amplitude_[k] * roll_wavenumber_[k] *
               std::cos(roll_wavenumber_[k] * s + roll_phase_rad_[k]);
    }
    g += dh_ds * Eigen::Vector2d(std::cos(r), std::sin(r));
  }
  return g;
}

FootprintPlane SeamFloor::PlaneUnder(const Pose2& local_T_machine) const {
  FootprintPlane plane;
  if (flat()) return plane;
  const double c = std::cos(local_T_machine.heading_rad);
  const double s = std::sin(local_T_machine.heading_rad);
  Eigen::VectorXd h(static_cast<int>(grid_.size()));
  for (size_t i = 0; i < grid_.size(); ++i) {
    const Eigen::Vector2d& b = grid_[i];
    h[static_cast<int>(i)] = Height(local_T_machine.x + c * b.x() - s * b.y(),
                                    local_T_machine.y + s * b.x() + c * b.y());
  }
  const Eigen::Vector3d coeff = plane_from_heights_ * h;
  plane.z = coeff[0];
  plane.slope_u = coeff[1];
  plane.slope_v = coeff[2];
  return plane;
}

Pose3 SeamFloor::PoseOn(const Pose2& local_T_machine) const {
  Pose3 pose(local_T_machine);
  if (flat()) return pose;
  const FootprintPlane plane = PlaneUnder(local_T_machine);
  // Body z axis R e_z = Rz (cos(roll) sin(pitch), -sin(roll), cos(pitch) cos(roll))
  // parallel to the plane normal Rz (-cu, -cv, 1): tan(pitch) = -cu,
  // tan(roll) = cv cos(pitch).
  pose.z = plane.z;
  pose.pitch_rad = std::atan(-plane.slope_u);
  pose.roll_rad = std::atan(plane.slope_v * std::cos(pose.pitch_rad));
  return pose;
}

}  // namespace wirepose
