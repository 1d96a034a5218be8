// Private to wirepose::calibration: the calibration problem shared by the
// geometric calibration (geometric_calibration.cc), the maneuver planner
// (calibration_planner.cc) and the model selection (model_selection.cc).
//
// A Calibrator holds one calibration problem: the layout's numbers grouped in
// blocks (an anchor, an attachment, a zero length, a scale, the time offset),
// each with the directions that are solved (`basis`), the directions that are
// not solved but carry a survey prior (`consider`: their uncertainty is
// propagated, not estimated), the rows (poses) and the measurements (one per
// finite reading). Columns of the information matrix: the solved tangent
// directions of every block first, then the considered ones.
#ifndef WIREPOSE_CALIBRATION_INTERNAL_CALIBRATOR_H_
#define WIREPOSE_CALIBRATION_INTERNAL_CALIBRATOR_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "calibration/calibration_planner.h"
#include "calibration/geometric_calibration.h"
#include "calibration/survey_log.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {
namespace internal {

// A group of calibration numbers with its free directions.
struct ParamBlock {
  std::string name;  // "A1", "T2", "time_offset_s" (report names)
  LayoutParameter::Kind kind = LayoutParameter::Kind::kAnchor;
  int index = -1;                   // anchor / attachment / transducer index
  // An endpoint term (kind kZeroLength or kScale, index an anchor's or, with
  // of_attachment, an attachment's): added to the transducers that use it.
  bool endpoint = false;
  bool of_attachment = false;
  std::vector<std::string> coords;  // ambient coordinate names ("x", "y", "z" or "")
  std::vector<double> value;
  std::vector<double> initial;
  // Survey prior 1-sigma per ambient coordinate; < 0: none.
  std::vector<double> prior_sigma;
  Eigen::MatrixXd basis;     // ambient x solved tangent
  Eigen::MatrixXd consider;  // ambient x considered directions (prior, not solved)
  bool used = false;         // touched by some reading
  int first_column = -1;     // solved columns
  int first_consider = -1;   // considered columns (after every solved one)
  int tangent() const { return static_cast<int>(basis.cols()); }
  int considered() const { return static_cast<int>(consider.cols()); }
};

struct Row {
  int log_index = 0;
  bool unsurveyed = false;  // from options.unsurveyed (log_index into it): a free pose
  double t = 0.0;
  double pose[3] = {0, 0, 0};
  Eigen::MatrixXd pose_basis;  // 3 x (0, 2 or 3)
  int first_column = -1;       // into the pose columns
};

struct Measurement {
  int row;
  int transducer;
  double reading;
  bool active = true;
};

struct Information {
  // Information of every calibration column (solved, then considered) with
  // the poses eliminated: readings only, and readings plus the solved
  // columns' priors.
  Eigen::MatrixXd data;
  Eigen::MatrixXd with_priors;
  std::vector<std::string> singular_poses;  // rows whose pose is undetermined
  // The solved block (with priors), what identifiability and the planner use.
  Eigen::MatrixXd S;
};

// Columns spanned by the listed free coordinates of an `ambient`-sized block.
Eigen::MatrixXd SubsetBasis(int ambient, const std::vector<bool>& free);
// Smallest eigenvalue of d S d (diagonal scaling d).
double MinNormalizedEigen(const Eigen::MatrixXd& S, const Eigen::VectorXd& d);

class Calibrator {
 public:
  Calibrator(const Layout& layout, const ReadingsLog& log, const TruthLog* truth,
             const GeometricCalibrationOptions& options)
      : layout_(layout), log_(log), truth_(truth), options_(options) {}

  GeometricCalibrationResult Run();
  // Lets Run() take an empty solve list: the layout as it is, with its fit
  // statistics, region, considered priors and (estimate_sigma) sigmas.
  void set_allow_no_unknowns(bool allow) { allow_no_unknowns_ = allow; }

  // For the planner: the blocks and columns of the request (no rows).
  Status Setup();
  int num_calib_columns() const { return num_calib_columns_; }
  const std::vector<ParamBlock>& blocks() const { return blocks_; }
  bool self_calibration() const { return self_calibration_; }
  // Information (solved columns, priors included) one pose adds: one reading
  // per transducer, its own pose eliminated in self-calibration.
  Eigen::MatrixXd CandidateInformation(const Pose2& pose) const;
  // Prior information of the solved columns (diagonal blocks).
  Eigen::MatrixXd PriorInformation() const;
  // Every cable reaches the pose (reading within 0..range).
  bool Reachable(const Pose2& p) const;
  // Predicted 1-sigma per solved column from information S (NaN when
  // singular) and the smallest eigenvalue of the normalised information.
  void Predict(const Eigen::MatrixXd& S, const Eigen::VectorXd& d, Eigen::VectorXd* sd,
               double* min_eig) const;
  // Names of the tangent coordinates of the solved columns ("A1.x", ...).
  std::string ColumnName(int column) const;
  // Length-equivalent factor of a solved column: 1 for lengths, the range
  // for a scale, the rows' RMS speed for the time offset.
  double LengthEquivalent(int column) const;

 private:
  Status SelectRows();
  Status InitialSelfCalibrationPoses();
  void SolvePass(bool robust, ceres::Solver::Summary* summary);
  // A transducer's modelled distance at a pose (the current blocks).
  double Distance(int transducer, const double pose[3]) const;
  double NormalizedResidual(const Measurement& m) const;
  void CurrentPose(const Row& row, double pose[3]) const;
  // Jacobian of one whitened measurement: calibration columns (solved, then
  // considered) and the pose (3 wide, before the row's basis).
  void MeasurementJacobian(int transducer, const double pose[3], double reading, double t,
                           Eigen::RowVectorXd* j_calib, Eigen::RowVector3d* j_pose,
                           double* residual) const;
  Information ComputeInformation() const;
  GeometricCalibrationResult Refuse(const Information& info, const std::vector<int>& bad_columns,
                                    const std::string& why);
  std::vector<Pose2> SuggestPoses(const Eigen::MatrixXd& S) const;
  // Over every row, or (free_only) the rows whose pose is solved.
  int CountDistinctPoses(bool free_only = false);
  const ReadingsLog& LogOf(const Row& row) const {
    return row.unsurveyed ? *options_.unsurveyed : log_;
  }
  // Whether the row's pose is solved (self-calibration, or an unsurveyed
  // row), and whether any row's is.
  bool FreePose(const Row& row) const { return self_calibration_ || row.unsurveyed; }
  bool AnyFreePoses() const { return self_calibration_ || mixed_; }
  // Applies the options' machine height from the truth's z column.
  Status ApplyHeightFromTruth();
  // One robust solve, outlier rejection and the plain refits.
  void SolveWithOutlierRejection(ceres::Solver::Summary* summary);
  double PriorChi2(int* num_priors) const;
  CalibrationRegion Region() const;
  // Integrated autocorrelation time of the residuals over the rows (median
  // over the transducers), >= 1.
  double CorrelationRows() const;

  ParamBlock& AnchorBlock(int a) { return blocks_[anchor_block_[a]]; }
  // The blocks a transducer's zero length (and scale) is the sum of: its
  // own, its anchor's term and its attachment's term.
  std::array<int, 3> ZeroBlocks(int transducer) const;
  std::array<int, 3> ScaleBlocks(int transducer) const;
  double ZeroLength(int transducer) const;
  double Scale(int transducer) const;

  Layout layout_;  // a copy: sigmas and heights may be updated
  const ReadingsLog& log_;
  const TruthLog* truth_;
  const GeometricCalibrationOptions& options_;
  bool self_calibration_ = false;
  // Surveyed rows and options.unsurveyed's rows with free poses.
  bool mixed_ = false;
  bool timed_ = false;
  bool allow_no_unknowns_ = false;
  bool solver_called_ = false;
  double distinct_separation_ = 0.0;
  double rms_speed_ = 0.0;    // of the truth at the rows (timed calibration)
  double data_weight_ = 1.0;  // multiplies every reading's 1 / sigma (correlated errors)

  std::vector<ParamBlock> blocks_;
  std::vector<int> anchor_block_, attachment_block_, zero_block_, scale_block_;
  // Endpoint terms per anchor / attachment.
  std::vector<int> anchor_zero_block_, anchor_scale_block_, attachment_zero_block_,
      attachment_scale_block_;
  std::vector<int> bias_block_;  // bearing bias per attachment
  int dt_block_ = -1;
  int num_calib_columns_ = 0;
  int num_consider_columns_ = 0;
  int num_pose_columns_ = 0;
  std::vector<Row> rows_;
  std::vector<Measurement> measurements_;
  std::string gauge_;
  GeometricCalibrationResult result_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_INTERNAL_CALIBRATOR_H_
