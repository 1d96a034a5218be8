#include "estimator/internal/seam_attitude.h"

#include <cmath>

#include "estimator/cable_model.h"
#include "estimator/internal/message.h"
#include "estimator/pose3.h"

namespace wirepose {
namespace internal {

namespace {
// Beyond this the reading is not a machine on a seam (issue 12: +/- 45 deg).
constexpr double kMaxAttitudeDeg = 45.0;

double Square(double v) { return v * v; }

// How far the footprint centre's height, carried along the footprint's plane,
// drifts from the floor's on sinusoidal rolls: the plane's height at the
// centre is the floor's mean over the footprint, whose rate along a roll of
// wavenumber k is the slope's times sin(x) / x (x = k L / 2, L the
// footprint's length along the roll), while the plane's slope is the
// least-squares one, 3 (sin x - x cos x) / x^3 of it; the difference d
// integrates to A d (sin(k s + phase) - sin(phase)), A the roll's amplitude.
// So the drift grows at most at slope * d per unit moved and is at most
// 2 A d. Returns both, the largest over IC 9254's rolls (20 to 50 ft wide,
// amplitude scaled from `floor_sigma`, the rolls' RMS of a 50 ft roll) and
// the footprint's length and width (`lengths`, layout units).
void CentreDriftBounds(double floor_sigma, double feet, const double lengths[2], double* rate,
                       double* bound) {
  *rate = 0.0;
  *bound = 0.0;
  for (int k = 0; k < 2; ++k) {
    if (!(lengths[k] > 0)) continue;
    for (double wavelength_ft = 20.0; wavelength_ft <= 50.0; wavelength_ft += 0.5) {
      const double wavelength = wavelength_ft * feet;
      const double amplitude = std::sqrt(2.0) * floor_sigma * wavelength_ft / 50.0;
      const double slope = amplitude * 2.0 * M_PI / wavelength;
      const double x = M_PI * lengths[k] / wavelength;
      const double mean = std::sin(x) / x;
      const double least_squares = 3.0 * (std::sin(x) - x * std::cos(x)) / (x * x * x);
      const double d = std::abs(least_squares - mean);
      *rate = std::max(*rate, slope * d);
      *bound = std::max(*bound, 2.0 * amplitude * d);
    }
  }
}
}  // namespace

SeamAttitude::SeamAttitude(const Layout& base, const PoseEstimatorOptions& options) : base_(base) {
  has_inclinometer_ = base.inclinometer.has_value();
  level_var_ = Square(DegToRad(options.level_seam_attitude_sigma_deg));
  missing_var_ = Square(DegToRad(options.missing_inclinometer_attitude_sigma_deg));
  floor_var_ = Square(options.floor_height_sigma_m / MetersPerUnit(base.units));
  white_fraction_ = options.white_error_fraction;
  walk_per_unit_ = floor_var_ / (50.0 * 0.3048 / MetersPerUnit(base.units));
  if (has_inclinometer_) {
    roll_offset_ = DegToRad(base.inclinometer->roll_offset_deg);
    pitch_offset_ = DegToRad(base.inclinometer->pitch_offset_deg);
    inclinometer_var_ = Square(DegToRad(base.inclinometer->sigma_deg));
  }
  modelled_ = has_inclinometer_ || level_var_ > 0;
  survey_pending_ = std::isfinite(options.surveyed_start_height_sigma_m);
  if (survey_pending_) {
    survey_z_ = options.surveyed_start_height_m / MetersPerUnit(base.units);
    survey_var_ = Square(options.surveyed_start_height_sigma_m / MetersPerUnit(base.units));
    survey_x_ = options.surveyed_start_position_m.x() / MetersPerUnit(base.units);
    survey_y_ = options.surveyed_start_position_m.y() / MetersPerUnit(base.units);
    survey_radius_ = options.surveyed_start_radius_m / MetersPerUnit(base.units);
  }
  if (base.footprint) {
    const Eigen::Vector2d c = base.footprint->centre();
    footprint_u_ = c.x();
    footprint_v_ = c.y();
    if (survey_pending_) {  // the drift is used from a surveyed start only
      const double lengths[2] = {base.footprint->x_max - base.footprint->x_min,
                                 base.footprint->y_max - base.footprint->y_min};
      CentreDriftBounds(std::sqrt(floor_var_), 0.3048 / MetersPerUnit(base.units), lengths,
                        &drift_rate_, &drift_bound_);
    }
  }
}

double SeamAttitude::FloorZ(double x, double y, double heading_rad,
                            Eigen::Vector2d* dz_dattitude) const {
  // Before a reference the anchors' foot is one: the local origin, z = 0.
  const double rx = has_reference_ ? reference_x_ : 0.0;
  const double ry = has_reference_ ? reference_y_ : 0.0;
  const double rz = has_reference_ ? reference_z_ : 0.0;
  // The plane through the reference whose normal is n = R e_z: in the heading
  // frame (u forward, v left) n = (cos r sin p, -sin r, cos r cos p), so
  //   z = rz - (n_u du + n_v dv) / n_z = rz - tan p du + tan r dv / cos p.
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  const double du = c * (x - rx) + s * (y - ry), dv = -s * (x - rx) + c * (y - ry);
  const double cos_p = std::cos(pitch_), cos_r = std::cos(roll_);
  if (dz_dattitude != nullptr) {
    (*dz_dattitude)[0] = dv / (cos_r * cos_r * cos_p);
    (*dz_dattitude)[1] = (std::tan(roll_) * std::sin(pitch_) * dv - du) / (cos_p * cos_p);
  }
  if (roll_ == 0.0 && pitch_ == 0.0) return rz;
  return rz - std::tan(pitch_) * du + std::tan(roll_) * dv / cos_p;
}

double SeamAttitude::LocateFloor(double x, double y, double heading_rad, std::string* note) {
  if (!has_reference_ && survey_pending_) {
    survey_pending_ = false;
    const double off = std::hypot(x - survey_x_, y - survey_y_);
    if (off <= survey_radius_) {
      // The surveyed start: the first reference, at the machine's origin.
      from_survey_ = true;
      has_reference_ = true;
      reference_x_ = x;
      reference_y_ = y;
      reference_z_ = survey_z_;
      reference_var_ = survey_var_;
      FootprintCentre(x, y, heading_rad, &survey_cx_, &survey_cy_);
    } else if (note != nullptr) {
      // Not where it was surveyed (a restart after the machine moved): the
      // anchors' foot, as without a survey.
      std::string why;
      FormatMessage(&why,
                    "surveyed start height not used: the first pose is %.3g from where it was "
                    "surveyed (more than %.3g, layout units)",
                    off, survey_radius_);
      if (!note->empty()) note->append("; ");
      note->append(why);
    }
  }
  // z's error from this sample's attitude error, whose covariance is N's
  // lower block: linear propagation, with the cross terms.
  Eigen::Vector2d g;
  const double z = FloorZ(x, y, heading_rad, &g);
  N_(0, 0) = FloorVar(x, y, heading_rad) + g[0] * g[0] * N_(1, 1) + g[1] * g[1] * N_(2, 2);
  N_(0, 1) = N_(1, 0) = g[0] * N_(1, 1);
  N_(0, 2) = N_(2, 0) = g[1] * N_(2, 2);
  return z;
}

double AnchorFootHeightVariance(double floor_var, double x, double y) {
  return floor_var + Square(0.5 * std::tan(DegToRad(5.0)) * std::hypot(x, y));
}

double SeamAttitude::FloorVar(double x, double y, double heading_rad) const {
  if (!has_reference_) {
    // The footprint's plane carried back to the anchors' foot: its slope is
    // the floor's under the footprint, whose height it follows at the
    // footprint's centre, so the slope's error acts over the distance from
    // the centre (the origin without a footprint) to the anchors' foot.
    double cx = 0.0, cy = 0.0;
    FootprintCentre(x, y, heading_rad, &cx, &cy);
    return AnchorFootHeightVariance(floor_var_, cx, cy);
  }
  if (from_survey_) {
    // From a surveyed start: the centre's drift on the rolls, half its bound
    // as the 1-sigma (IC 9254's largest as a 2-sigma bound).
    double cx = 0.0, cy = 0.0;
    FootprintCentre(x, y, heading_rad, &cx, &cy);
    const double moved = std::hypot(cx - survey_cx_, cy - survey_cy_);
    return reference_var_ + Square(0.5 * std::min(drift_rate_ * moved, drift_bound_));
  }
  return reference_var_ + walk_per_unit_ * std::hypot(x - reference_x_, y - reference_y_);
}

void SeamAttitude::FootprintCentre(double x, double y, double heading_rad, double* cx,
                                   double* cy) const {
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  *cx = x + c * footprint_u_ - s * footprint_v_;
  *cy = y + s * footprint_u_ + c * footprint_v_;
}

bool SeamAttitude::Locate(const Pose2& pose, Layout* working, std::string* note) {
  if (!modelled_ || located_) return false;
  located_ = true;
  const double z = LocateFloor(pose.x, pose.y, pose.heading_rad, note);
  floor_z_ = z;
  floor_z_var_ = N_(0, 0);
  if (z == z_) return false;
  z_ = z;
  WriteAttachments(working);
  return true;
}

bool SeamAttitude::RefineZ(const Pose2& pose, const Eigen::MatrixXd& lin_A,
                           const Eigen::VectorXd& lin_e, const Eigen::Matrix3d& P,
                           const std::vector<uint8_t>& used, Layout* working) {
  if (!modelled_) return false;
  const Pose3 full(pose.x, pose.y, z_, roll_, pitch_, pose.heading_rad);
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  double btb = 0.0, bte = 0.0;
  Eigen::Matrix<double, 1, 6> J;
  for (int i = 0; i < base_.num_transducers(); ++i) {
    if (!used[i] || !std::isfinite(lin_e[i])) continue;
    CableDistance3(base_.AnchorOf(i), base_.AttachmentOf(i), full, &J);
    const double b = J[kPoseZ] / base_.transducers[i].sigma;
    Atb += lin_A.row(i).transpose() * b;
    btb += b * b;
    bte += b * lin_e[i];
  }
  // |b'|^2 = b.b - (A^T b)^T P (A^T b); b'.e = b.e (e is orthogonal to A at the fit).
  const double info = btb - Atb.dot(P * Atb);
  const double var = N_(0, 0);
  if (!(info > 1e-12 * std::max(1.0, btb)) || !std::isfinite(bte) || !(var > 0)) return false;
  // Only where the cables see z to within about three times the floor model's sigma: a
  // weak view (the nominal layout's equal heights) would only add its noise.
  if (var * info < 0.1) return false;
  const double gain = var * info / (1.0 + var * info);
  const double dz = gain * (bte / info);
  refine_undo_z_ = z_;
  refine_undo_N_ = N_;
  // Not below one sample's information where the cables' view of z is not
  // white: static reading errors (IC 9254's budget, white_error_fraction 0)
  // do not average over samples, and neither does a level attitude assumed
  // for a machine that may be tilted (its error enters every sample alike).
  // White errors with a measured attitude do average (the Kalman update).
  const double white = source_ == AttitudeSource::kInclinometer ? white_fraction_ : 0.0;
  N_(0, 0) = std::max(var * (1.0 - gain), (1.0 - white) * std::min(var, 1.0 / info));
  // The cables' view of z is independent of the attitude's error.
  N_(0, 1) = N_(1, 0) = (1.0 - gain) * N_(0, 1);
  N_(0, 2) = N_(2, 0) = (1.0 - gain) * N_(0, 2);
  if (!(std::abs(dz) > 0.1 * std::sqrt(var))) return false;
  z_ += dz;
  WriteAttachments(working);
  return true;
}

double SeamAttitude::FloorPriorChi2() const {
  const double d = z_ - floor_z_;
  return floor_z_var_ > 0 ? d * d / floor_z_var_ : 0.0;
}

void SeamAttitude::UndoRefineZ(Layout* working) {
  z_ = refine_undo_z_;
  N_ = refine_undo_N_;
  WriteAttachments(working);
}

void SeamAttitude::Follow(const Pose2& pose) {
  if (!modelled_) return;
  // The reference is at the trusted pose, at its height on this sample's
  // plane carried from the last reference: this sample's floor height was
  // taken at the track's prediction, which leads the fit in a turn (0.06 deg
  // of heading at 3 deg/s), and placing that height at the fit accumulated
  // the difference sample by sample. The cables' view of z goes into it only
  // as far as their errors are white: a static error would enter again every
  // sample (exact at both ends, interpolated between).
  const double f = white_fraction_;
  if (from_survey_ && (f <= 0.0 || N_(0, 0) == floor_z_var_)) {
    // From a surveyed start, where this height is the floor model's own: the
    // reference is the footprint's centre, whose height the plane follows on
    // a roll (the origin's, carried, drifts by the slope's change times the
    // 17 ft between them: bench/floor_carry.py), at its height on this
    // sample's plane, with what this sample's attitude error adds there.
    double cx = 0.0, cy = 0.0;
    FootprintCentre(pose.x, pose.y, pose.heading_rad, &cx, &cy);
    // The drift is counted from the survey (FloorVar), not in the reference.
    Eigen::Vector2d g;
    reference_z_ = FloorZ(cx, cy, pose.heading_rad, &g);
    reference_var_ += g[0] * g[0] * N_(1, 1) + g[1] * g[1] * N_(2, 2);
    reference_x_ = cx;
    reference_y_ = cy;
    return;
  }
  // The cables' view of z goes into the reference: from here on the floor
  // model carries the origin with its random walk, as without a survey.
  from_survey_ = false;
  const double floor_z = FloorZ(pose.x, pose.y, pose.heading_rad, nullptr);
  reference_z_ = f >= 1.0 ? floor_z + (z_ - floor_z_)
                          : (f <= 0.0 ? floor_z : floor_z + f * (z_ - floor_z_));
  reference_var_ = f >= 1.0   ? N_(0, 0)
                   : f <= 0.0 ? floor_z_var_
                              : floor_z_var_ + f * (N_(0, 0) - floor_z_var_);
  reference_x_ = pose.x;
  reference_y_ = pose.y;
  has_reference_ = true;
}

bool SeamAttitude::Select(const AttitudeReading& reading, const Pose2* near, Layout* working,
                          bool* accepted, std::string* note) {
  *accepted = true;
  const bool given = !std::isnan(reading.roll_deg) || !std::isnan(reading.pitch_deg);
  if (!has_inclinometer_ && given) {
    *accepted = false;
    note->assign(
        "attitude readings given but the layout declares no inclinometer (FORMATS.md: "
        "\"inclinometer\")");
    return false;
  }
  if (!modelled_) return false;  // planar: the working layout is the base
  double roll = 0.0, pitch = 0.0, var = level_var_;
  source_ = AttitudeSource::kPlanar;
  if (has_inclinometer_) {
    const bool usable = std::isfinite(reading.roll_deg) && std::isfinite(reading.pitch_deg) &&
                        std::abs(reading.roll_deg) <= kMaxAttitudeDeg &&
                        std::abs(reading.pitch_deg) <= kMaxAttitudeDeg;
    if (usable) {
      source_ = AttitudeSource::kInclinometer;
      roll = DegToRad(reading.roll_deg) - roll_offset_;
      pitch = DegToRad(reading.pitch_deg) - pitch_offset_;
      var = inclinometer_var_;
    } else {
      source_ = AttitudeSource::kLevelAssumed;
      var = missing_var_;
      const bool missing = std::isnan(reading.roll_deg) || std::isnan(reading.pitch_deg);
      if (missing) {
        FormatMessage(note,
                      "inclinometer reading missing: machine taken as level (%.3g deg carried)",
                      RadToDeg(std::sqrt(missing_var_)));
      } else {
        FormatMessage(
            note,
            "inclinometer roll %.4g deg, pitch %.4g deg beyond +/-%.0f deg or not finite: "
            "machine taken as level (%.3g deg carried)",
            reading.roll_deg, reading.pitch_deg, kMaxAttitudeDeg,
            RadToDeg(std::sqrt(missing_var_)));
      }
    }
  }
  N_.setZero();
  located_ = near != nullptr;
  N_(1, 1) = var;
  N_(2, 2) = var;
  roll_ = roll;
  pitch_ = pitch;
  double z = has_reference_ ? reference_z_ : 0.0;
  if (near != nullptr) {
    z = LocateFloor(near->x, near->y, near->heading_rad, note);
  } else if (!has_reference_ && survey_pending_) {
    // The surveyed start, a placeholder until Locate places it.
    z = survey_z_;
    N_(0, 0) = survey_var_;
  } else {
    // At the reference itself (before one, a placeholder until Locate).
    N_(0, 0) = has_reference_ ? reference_var_
                              : AnchorFootHeightVariance(floor_var_, reference_x_, reference_y_);
  }
  floor_z_ = z;
  floor_z_var_ = N_(0, 0);
  if (applied_ && z == z_ && roll == applied_roll_ && pitch == applied_pitch_) return false;
  z_ = z;
  applied_roll_ = roll;
  applied_pitch_ = pitch;
  applied_ = true;
  WriteAttachments(working);
  return true;
}

void SeamAttitude::WriteAttachments(Layout* working) const {
  for (size_t k = 0; k < base_.attachments.size(); ++k) {
    Eigen::Vector3d b =
        TiltAttachment(base_.attachments[k].xyz_machine, applied_roll_, applied_pitch_);
    if (z_ != 0.0) b[2] += z_;
    working->attachments[k].xyz_machine = b;
  }
}

void SeamAttitude::Covariance(const Pose2& pose, const std::vector<uint8_t>& used,
                              const Eigen::Matrix3d& P0, Eigen::Matrix3d* P_att,
                              Eigen::Matrix3d* cross) const {
  // sum over used of a_i b_i^T / sigma_i = J_pose^T W J_n.
  Eigen::Matrix3d AtWB = Eigen::Matrix3d::Zero();
  Eigen::Vector3d AtWc = Eigen::Vector3d::Zero();
  const Pose3 full(pose.x, pose.y, z_, roll_, pitch_, pose.heading_rad);
  Eigen::Matrix<double, 1, 6> J;
  for (int i = 0; i < base_.num_transducers(); ++i) {
    if (!used[i]) continue;
    const double length = CableDistance3(base_.AnchorOf(i), base_.AttachmentOf(i), full, &J);
    const Transducer& t = base_.transducers[i];
    const double w = 1.0 / (t.sigma * t.sigma);  // reading = distance / scale: scale cancels
    const Eigen::Vector3d a(J[kPoseX], J[kPoseY], J[kPoseHeading]);
    const Eigen::Vector3d b(J[kPoseZ], J[kPoseRoll], J[kPosePitch]);
    AtWB += w * a * b.transpose();
    if (length > 0) AtWc += w * a * ((1.0 - J[kPoseZ] * J[kPoseZ]) / length);
  }
  const Eigen::Matrix3d G = P0 * AtWB;
  const Eigen::Vector3d G2 = P0 * AtWc;
  *P_att = G * N_ * G.transpose() + (0.75 * N_(0, 0) * N_(0, 0)) * G2 * G2.transpose();
  *cross = -G * N_;
}

}  // namespace internal
}  // namespace wirepose
