// Seam attitude stage: the z, roll and pitch the sample's fit uses, and the
// pose covariance their uncertainty adds (docs/ESTIMATOR.md, "Seam").
//
// The full model is the planar one on tilted attachments (pose3.h), so the
// stage writes b' = Ry(pitch) Rx(roll) b + (0, 0, z) into the estimator's
// working layout, and every later stage (fit, tests, exclusion, protection
// levels) runs unchanged on it; a level attitude writes b itself (bit-
// identical to the planar estimator). The cables do not observe the attitude
// (four cables: none of it; more: little), so it is a considered parameter:
// with n = (z, roll, pitch) of covariance N, B = d readings / d n and the fit's
// P0 and whitened rows A of the cables used,
//   G = P0 A^T W^(1/2) B,   P_att = G N G^T,   cov(pose error, n error) = -G N,
// since a fit with n off by dn moves by -G dn.
//
// The floor model for z (SCENARIO.md: the anchors stand on the floor, local
// z = 0 there): the machine moves on its footprint plane, whose normal is
// R e_z, so from a reference pose its height changes by
//   dz = -(n_x dx + n_y dy) / n_z,
// exact on a constant gradient, bounded on rolls (the body bridges them).
// Before the first reference the anchors' foot (the local origin, z = 0) is
// the reference: the footprint plane the machine stands on is carried back to
// it (exact on a constant gradient: a machine 14 ft out on a 5 deg gradient
// is 1.2 ft below the anchors), with 1-sigma options.floor_height_sigma_m and
// half the rise of a 5 deg slope over the distance from the footprint's centre
// (the layout's footprint; IC 9254: the footprint's slope may be a roll's, not
// the floor's between, and the footprint's plane follows the floor's height
// at its centre: on a 50 ft roll of random phase the origin's height carried
// back is 1.3 ft RMS off 10 ft out, bench/floor_carry.py). The height
// is a one-state filter: carried along the footprint plane with a random walk
// (the rolls' curvature the plane does not follow: floor_height_sigma_m^2
// per 50 ft moved), and updated by the cables where they see z (five or more
// cables, or attachments and anchors at different heights); what the cables
// saw is carried on only as far as their errors are white (Follow).
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_SEAM_ATTITUDE_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_SEAM_ATTITUDE_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace internal {

// The floor height's variance (layout units^2) with the anchors' foot (z = 0)
// as the only reference, the footprint's plane carried back to it from
// (x, y): the rolls' variance `floor_var` and half a 5 deg slope's rise over
// that distance (IC 9254's largest) as a 1-sigma (the footprint's slope may
// be a roll's, not the floor's between). The seam stage passes the
// footprint's centre, where the plane follows the floor's height.
double AnchorFootHeightVariance(double floor_var, double x, double y);

class SeamAttitude {
 public:
  // `base`: the layout as given (untilted); both must outlive the stage.
  SeamAttitude(const Layout& base, const PoseEstimatorOptions& options);

  // Whether any attitude is modelled (an inclinometer declared, or a level
  // seam with an uncertainty); false: planar, nothing to do.
  bool modelled() const { return modelled_; }

  // Chooses this sample's attitude from the inclinometer's reading and writes
  // the tilted attachments into `working` when it changed (returns true
  // then). A finite reading without a declared inclinometer is refused
  // (false from `accepted`, *note says why). An unusable reading of a
  // declared one gives kLevelAssumed and *note says why.
  // `near` (may be null): the machine's pose near this sample (the track's
  // prediction, else the last pose), for the floor height under it.
  bool Select(const AttitudeReading& reading, const Pose2* near, Layout* working, bool* accepted,
              std::string* note);
  // What the snapshot's cables say of z: with whitened rows A (n x 3,
  // `lin_A`) and residuals e (`lin_e`) of the cables `used` at the fit of
  // covariance P, and b their whitened d reading / d z, the part of b the
  // pose cannot absorb, b' = b - A P A^T b, gives the four-parameter
  // least-squares step in z, (b'.e) / |b'|^2 with variance 1 / |b'|^2, fused
  // with the floor model's z where the cables see it (within ~3x its sigma:
  // (|b'|^2 var >= 0.1; else nothing changes), its variance not below
  // (1 - w) / |b'|^2, w = options.white_error_fraction with a measured
  // attitude, else 0: static cable errors, or a level attitude assumed for a
  // machine that may be tilted, do not average over samples; white errors do
  // (the Kalman update), so a cable's slow drift cannot carry the height
  // with it at a gain of a half each sample. When it moves z by more than a
  // tenth of its sigma, the working layout is re-tilted (returns true: refit;
  // the estimator undoes it, UndoRefineZ, when the refit with the height's
  // prior term fails its chi-square once the floor model has a reference).
  // After the sample's first fit, when Select had no `near` (the first
  // sample, or after a track restart): the floor height and its variance at
  // the fitted pose rather than at the reference (the anchors' foot before
  // any): a machine 14 ft out on a 5 deg gradient is 1.2 ft below it. Returns
  // true when z moved (the working layout re-tilted: refit).
  // A surveyed start (options.surveyed_start_height_*) is placed at the
  // first location, by Select or Locate; farther than its radius from where
  // it was surveyed it is not used, and *note (may be null) says so.
  bool Locate(const Pose2& pose, Layout* working, std::string* note = nullptr);
  bool RefineZ(const Pose2& pose, const Eigen::MatrixXd& lin_A, const Eigen::VectorXd& lin_e,
               const Eigen::Matrix3d& P, const std::vector<uint8_t>& used, Layout* working);
  // After a RefineZ that moved z: the floor model's share of the refit's
  // chi-square, (z - floor z)^2 / its variance (the height's prior term), and
  // the undo of that RefineZ (z and its covariance as they were; the working
  // layout re-tilted).
  bool has_reference() const { return has_reference_; }
  double FloorPriorChi2() const;
  void UndoRefineZ(Layout* working);
  // The floor model follows the machine: after a sample whose pose is
  // trusted, that sample's height at that pose becomes the reference the next
  // heights are carried from: the floor model's own (before the cables' view)
  // when the readings' errors are static (options.white_error_fraction 0:
  // a static error would otherwise enter again every sample, and the height
  // would drift to where the errors put it with one sample's variance), the
  // refined one when they are white (1: samples average), that fraction of
  // the way between otherwise. Reset forgets it.
  void Follow(const Pose2& pose);
  // Reset forgets the reference (a surveyed start is not used again).
  void Reset() {
    has_reference_ = false;
    from_survey_ = false;
  }

  AttitudeSource source() const { return source_; }
  double z() const { return z_; }
  double roll_rad() const { return roll_; }
  double pitch_rad() const { return pitch_; }
  // Covariance of (z, roll, pitch) (layout units, radians).
  const Eigen::Matrix3d& covariance() const { return N_; }

  // P_att and the 3 x 3 cross covariance -G N (rows x, y, heading; columns
  // z, roll, pitch) for the fit of `used` at `pose` with covariance P0.
  // The cables run nearly level, so a reading's change with z is not linear
  // over the floor model's sigma (d2 L / dz2 = (1 - u_z^2) / L, while the
  // slope u_z is small): P_att also carries the second-order term
  // G2 E[(dz^2 / 2)^2] G2^T = (3/4) var_z^2 G2 G2^T, G2 = P0 A^T W^(1/2) c,
  // c the whitened second derivatives (uncorrelated with dz: no cross term;
  // the mean of dz^2 / 2 counted as a variance).
  void Covariance(const Pose2& pose, const std::vector<uint8_t>& used, const Eigen::Matrix3d& P0,
                  Eigen::Matrix3d* P_att, Eigen::Matrix3d* cross) const;

 private:
  const Layout& base_;
  bool modelled_ = false;
  bool has_inclinometer_ = false;
  double roll_offset_ = 0.0, pitch_offset_ = 0.0;  // radians
  double inclinometer_var_ = 0.0;                  // rad^2
  double level_var_ = 0.0;                         // rad^2 (no inclinometer)
  double missing_var_ = 0.0;                       // rad^2 (inclinometer unusable)
  double floor_var_ = 0.0;                         // layout units^2
  AttitudeSource source_ = AttitudeSource::kPlanar;
  double z_ = 0.0, roll_ = 0.0, pitch_ = 0.0;
  Eigen::Matrix3d N_ = Eigen::Matrix3d::Zero();
  bool applied_ = false;  // `working` holds the attitude (z_, applied_roll_, applied_pitch_)
  double applied_roll_ = 0.0, applied_pitch_ = 0.0;
  bool located_ = true;  // N_ and z_ are at the machine (Select had `near`)
  bool has_reference_ = false;
  double reference_x_ = 0.0, reference_y_ = 0.0, reference_z_ = 0.0;
  double reference_var_ = 0.0;  // of reference_z_ (layout units^2)
  // options.surveyed_start_height_*: not yet used (pending), and whether the
  // reference descends from it with the floor model's own heights (Follow
  // then carries the footprint's centre, whose drift on the rolls FloorVar
  // counts from the survey's centre, at most drift_rate_ per unit moved and
  // drift_bound_ in all); the reference's variance then excludes that drift.
  bool survey_pending_ = false, from_survey_ = false;
  double survey_z_ = 0.0, survey_var_ = 0.0;  // layout units, units^2
  double survey_cx_ = 0.0, survey_cy_ = 0.0;
  double survey_x_ = 0.0, survey_y_ = 0.0, survey_radius_ = 0.0;  // layout units
  double drift_rate_ = 0.0, drift_bound_ = 0.0;
  // This sample's floor-model height and its variance, before the cables' view.
  double floor_z_ = 0.0, floor_z_var_ = 0.0;
  double white_fraction_ = 0.0;  // options.white_error_fraction
  double refine_undo_z_ = 0.0;  // z_ and N_ before the last RefineZ
  Eigen::Matrix3d refine_undo_N_ = Eigen::Matrix3d::Zero();
  double walk_per_unit_ = 0.0;   // floor height variance growth per unit moved
  // The footprint's centre in the machine frame (the layout's footprint; the
  // origin without one).
  double footprint_u_ = 0.0, footprint_v_ = 0.0;
  // Variance of the floor height under a machine at (x, y, heading) carried
  // from the reference (before one, from the anchors' foot).
  double FloorVar(double x, double y, double heading_rad) const;
  // The footprint's centre of a machine at (x, y, heading) (the origin
  // without a footprint).
  void FootprintCentre(double x, double y, double heading_rad, double* cx, double* cy) const;
  // b' = Ry Rx b + (0, 0, z) of every attachment into `working` (the applied
  // attitude and z_).
  void WriteAttachments(Layout* working) const;
  // z at (x, y) for the current roll and pitch and this heading, and
  // (optional) its derivatives by roll and pitch.
  double FloorZ(double x, double y, double heading_rad, Eigen::Vector2d* dz_dattitude) const;
  // FloorZ at (x, y), and N's first row: the floor's variance there plus what
  // the attitude's error (N's lower block) adds through the plane.
  double LocateFloor(double x, double y, double heading_rad, std::string* note);
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_SEAM_ATTITUDE_H_
