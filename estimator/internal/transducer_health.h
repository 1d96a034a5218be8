// Transducer health stage: which readings may enter this sample's fit.
//
// Each transducer is in or excluded. A reading that fails its reading check
// (reading_checks.h: missing, under / over range, a rate the machine cannot
// explain) is left out of this sample; an out-of-range or rate failure, or an
// isolation by the consistency tests, excludes the transducer until it is
// readmitted: recovery_samples consecutive trusted samples whose residual at
// the reported pose is within the w threshold in the transducer's OWN sigma
// (not inflated by the others' uncertainty about it: where the others cannot
// predict it well, a bias could hide in that uncertainty). When exclusions
// would leave fewer than three candidates, the excluded transducers with a
// passing reading are readmitted at once (the fit must not starve; six for
// the full pose).
//
// The rate check compares each reading with the last reading of that
// transducer that entered a trusted pose (or passed readmission), within
// max_gap_s.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_TRANSDUCER_HEALTH_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_TRANSDUCER_HEALTH_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/reading_checks.h"

namespace wirepose {
namespace internal {

class TransducerHealth {
 public:
  // `min_candidates`: fewer candidates than this readmit the excluded
  // transducers with a passing reading (3 for the planar pose, 6 for the
  // full pose).
  TransducerHealth(const Layout& layout, const PoseEstimatorOptions& options,
                   const ReadingCheckLimits& limits, int min_candidates = 3);

  // Checks every reading of the sample at t and selects the candidates for
  // the fit; writes each transducer's reason into `reports` ("" when a
  // candidate, the check's reason, or while excluded "excluded" - "recovering"
  // once consistent again).
  // Returns the number of candidates.
  int Check(double t, const Eigen::VectorXd& readings, std::vector<TransducerReport>* reports);

  // After Check: candidates[i] != 0 for the transducers the fit may use.
  const std::vector<uint8_t>& candidates() const { return candidates_; }
  // After Check: the transducers whose reading passed its checks (the
  // candidates and those excluded until readmission).
  const std::vector<uint8_t>& passing() const { return passing_; }
  // A reading check excluded transducer i at this sample (it was in).
  bool newly_failed(int i) const { return newly_failed_[i] != 0; }
  bool any_newly_failed() const;
  ReadingCheck check(int i) const { return check_[i]; }

  // The consistency tests isolated transducer i: excluded from now on.
  void Exclude(int i);

  // End of a sample. `trusted`: the reported pose is ok / excluded; `used`:
  // the cables of the reported fit; `just_isolated`: excluded at this sample
  // (no readmission step for them); `residuals`: reading - predicted at the
  // reported pose (layout units). Remembers the readings of a trusted pose
  // for the rate check and steps the excluded transducers' readmission.
  void Finish(double t, const Eigen::VectorXd& readings, bool trusted,
              const std::vector<uint8_t>& used, const std::vector<uint8_t>& just_isolated,
              const std::vector<TransducerReport>& reports, double w_threshold);

  void Reset();

 private:
  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  int n_ = 0;
  int min_candidates_ = 3;
  std::unique_ptr<ReadingChecker> checker_;
  std::vector<double> last_good_reading_, last_good_t_;
  std::vector<uint8_t> excluded_;
  std::vector<uint8_t> newly_failed_;
  std::vector<int> consistent_count_;  // toward readmission
  std::vector<ReadingCheck> check_;
  std::vector<uint8_t> candidates_, passing_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_TRANSDUCER_HEALTH_H_
