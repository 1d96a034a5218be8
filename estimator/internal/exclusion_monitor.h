// Exclusion monitor stage: keeps watching a cable isolated without
// redundancy left (three cables remain).
//
// With no redundancy the remaining fit matches any readings, so a wrong
// isolation (a healthy cable left out, a faulty one kept) would go unseen
// while the kept fault walks the pose away. The excluded cable still reads:
// at the isolation its residual against the remaining fit, r_i(t0), and its
// reading y_i(t0) are recorded, and every later sample must be explained by
// its exclusion: a constant error on it (|r_i(t) - r_i(t0)| within the w
// threshold of their combined sigma) or a frozen reading (|y_i(t) - y_i(t0)|
// within the w threshold of sqrt 2 sigma: stuck, snapped). A change neither
// explains (the cable drifting, or the pose walking with a kept fault: with
// four cables the two look alike) reopens the decision: kAlarm until
// redundancy returns.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_MONITOR_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_MONITOR_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/layout.h"

namespace wirepose {
namespace internal {

class ExclusionMonitor {
 public:
  explicit ExclusionMonitor(const Layout& layout);

  // Starts watching the cables with `isolated[i]` != 0 (finite readings)
  // against `fit`, the three-cable fit that leaves them out.
  void Start(double t, const Eigen::VectorXd& readings, const CableFit& fit,
             const std::vector<uint8_t>& isolated);
  // A sample without redundancy: true when every watched cable is explained
  // (and none was reopened before); else writes *message.
  bool Explained(double t, const Eigen::VectorXd& readings, const CableFit& fit,
                 const std::vector<uint8_t>& used, double w_threshold, std::string* message);
  // Redundancy is back (or a reset): nothing to watch.
  void Clear();
  bool watching() const { return num_watched_ > 0; }

 private:
  const Layout& layout_;
  int n_ = 0;
  int num_watched_ = 0;
  bool reopened_ = false;
  int reopened_cable_ = -1;
  double reopened_t_ = 0.0;
  std::vector<uint8_t> watched_;
  std::vector<double> since_t_, residual0_, residual_var0_, reading0_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_MONITOR_H_
