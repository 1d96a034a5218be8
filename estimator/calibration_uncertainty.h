// CalibrationUncertainty: what a layout's calibration adds to a pose.
//
// A calibrated layout (estimator/layout.h) says where it was calibrated
// (calibration_region: the hull of the calibration poses' x, y and the arc of
// their headings) and how well it knows its numbers (calibration_covariance
// P_params over named anchors, attachments, zero lengths, scales, time
// offset). Both matter away from the calibration window: there the pose is
// an extrapolation, and the calibration's errors reach the pose through the
// fit with a larger gain.
//
// The snapshot fit solves the whitened least-squares problem
//   min_pose sum_i w_i (z_i - h_i(pose, params))^2,  w_i = 1 / sigma_i^2,
// over the cables used. An error dParams of the calibrated numbers moves its
// solution by (linearised)
//   dPose = G dParams,   G = -(A^T W A)^-1 A^T W B,
//   A = d h / d pose (cables used x 3),  B = d h / d params (cables used x p),
// so the calibration adds  P_cal = G P_params G^T  to the pose covariance
// (x, y, heading in radians). A time offset error dt moves the pose along
// its velocity (dPose = v dt: the readings were taken dt later than stamped),
// so its column of G is the pose's velocity (zero when none is given).
//
// The protection levels take the calibration term as one more Gaussian
// error shared by every fault hypothesis: since
//   sqrt(lambda_max(P + P_cal)) <= sqrt(lambda_max(P)) + sqrt(lambda_max(P_cal)),
// adding K_md(N) * sqrt(lambda_max(P_cal,xy)) to the horizontal protection
// level and K1(N) * sqrt(P_cal,hh) to the heading one (the multipliers of
// estimator/protection_level.h for N cables used) bounds the levels the
// combined covariance would give.
//
//   CalibrationUncertainty cal(layout);           // once: names resolved, buffers sized
//   Eigen::Matrix3d P_cal;
//   if (cal.PoseCovariance(report.pose, used, nullptr, &P_cal))
//     covariance += P_cal;                        // and the protection terms
//   bool outside = cal.Outside(report.pose);
//
// PoseCovariance allocates nothing once constructed.
#ifndef WIREPOSE_ESTIMATOR_CALIBRATION_UNCERTAINTY_H_
#define WIREPOSE_ESTIMATOR_CALIBRATION_UNCERTAINTY_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

// Whether `pose` lies outside `region`: its (x, y) outside the hull by more
// than `position_tolerance` (layout units), or its heading outside the arc by
// more than `heading_tolerance_deg`. A hull of one or two points is a point
// or a segment (anything farther than the tolerance is outside).
bool OutsideCalibrationRegion(const CalibrationRegion& region, const Pose2& pose,
                              double position_tolerance = 0.0, double heading_tolerance_deg = 0.0);

// Distance (layout units) from (x, y) to the hull; 0 inside.
double DistanceOutsideHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p);

// d reading_i / d parameter_j for every layout transducer i at `pose` (B of
// the header, all transducers: n x parameters.size()), the reading model of
// estimator/cable_model.h: reading = (|anchor - attachment(pose)| + bearing
// bias - zero_length) / scale. Time offset columns are zero (see the header).
void ReadingParameterJacobian(const Layout& layout, const Pose2& pose,
                              const std::vector<LayoutParameter>& parameters, Eigen::MatrixXd* B);

// The protection-level additions for a calibration covariance P_cal with
// `num_used` cables (integrity risk as PoseEstimatorOptions::integrity_risk).
struct CalibrationProtectionTerms {
  double position = 0.0;     // K_md(N) sqrt(lambda_max(P_cal,xy)), layout units
  double heading_rad = 0.0;  // K1(N) sqrt(P_cal,hh)
};
CalibrationProtectionTerms CalibrationProtection(const Eigen::Matrix3d& P_cal, int num_used,
                                                 double integrity_risk);

class CalibrationUncertainty {
 public:
  // Copies what it needs of the layout. Without calibration_covariance every
  // covariance is zero; without calibration_region nothing is outside.
  explicit CalibrationUncertainty(const Layout& layout);

  bool has_covariance() const { return num_parameters_ > 0; }
  bool has_region() const { return has_region_; }

  // P_cal for the cables `used` (one flag per layout transducer) at `pose`;
  // `velocity` (x_dot, y_dot, heading_rate_rad_s; may be null) for a time
  // offset. False (P_cal zero) when the used cables do not fix the pose.
  // `gain` (optional) receives G (3 x parameters, the layout's
  // calibration_covariance order).
  bool PoseCovariance(const Pose2& pose, const std::vector<uint8_t>& used,
                      const Eigen::Vector3d* velocity, Eigen::Matrix3d* covariance,
                      Eigen::MatrixXd* gain = nullptr);

  bool Outside(const Pose2& pose, double position_tolerance = 0.0,
               double heading_tolerance_deg = 0.0) const;
  // What the calibration's error does to the fit's residuals: whitened, the
  // residuals of the cables `used` at `pose` are (I - H)(noise + B_w dParams),
  // H = A_w (A_w^T A_w)^-1 A_w^T, so their covariance is (I - H) + S with
  // S = R P_params R^T, R = (I - H) B_w (a time offset moves the fitted pose
  // and leaves no residual). Returns lambda_max(S) (0 without a covariance or
  // when the used cables do not fix the pose; by a power iteration started
  // from the last call's eigenvector, kept between max_i S_ii and tr S, both
  // bounds of it, and exact when S has rank one): since S lies in the range of
  // (I - H), the residuals' weighted sum of squares divided by 1 + lambda_max
  // is stochastically at most chi-square with m - 3 dof (exactly that with
  // one dof). `diagonal` (optional, n): S_ii, what the calibration adds to
  // each cable's whitened residual variance r_i = (I - H)_ii (0 for cables
  // not used). Allocates nothing once constructed.
  double ResidualVarianceMax(const Pose2& pose, const std::vector<uint8_t>& used,
                             Eigen::VectorXd* diagonal = nullptr);

 private:
  Layout layout_;
  std::vector<LayoutParameter> parameters_;
  Eigen::MatrixXd covariance_;  // p x p
  int num_parameters_ = 0;
  bool has_region_ = false;
  // Buffers sized once.
  Eigen::MatrixXd B_;                      // n x p
  Eigen::MatrixXd A_;                      // n x 3
  Eigen::MatrixXd AtB_;                    // 3 x p
  Eigen::MatrixXd G_;                      // 3 x p
  Eigen::MatrixXd GP_;                     // 3 x p
  Eigen::MatrixXd C_;                      // n x n: B_w P_params B_w^T
  Eigen::MatrixXd S_;                      // n x n: M C M^T
  Eigen::MatrixXd K_;                      // n x 3: A N^-1
  Eigen::MatrixXd CA_;                     // n x 3
  Eigen::MatrixXd KT_;                     // 3 x n
  Eigen::VectorXd power_v_, power_w_;      // n: the power iteration's vectors
  std::vector<std::vector<int>> reaches_;  // per transducer: the parameters it depends on
  // Whitened A_ and B_ of the cables used at `pose` (unused rows zero) and
  // N^-1 = (A_^T A_)^-1; false when the used cables do not fix the pose.
  bool Whitened(const Pose2& pose, const std::vector<uint8_t>& used, Eigen::Matrix3d* N_inv);
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_CALIBRATION_UNCERTAINTY_H_
