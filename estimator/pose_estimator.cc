#include "estimator/pose_estimator.h"

#include <utility>

namespace wirepose {

const char* PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk: return "ok";
    case PoseStatus::kExcluded: return "excluded";
    case PoseStatus::kAlarm: return "alarm";
    case PoseStatus::kInvalid: return "invalid";
  }
  return "invalid";
}

const char* RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "none";
}

namespace internal {
// Placeholder until the estimator lands: every sample is invalid.
class PoseEstimatorImpl {
 public:
  PoseEstimatorImpl(const Layout& layout, const PoseEstimatorOptions& options)
      : layout_(layout), options_(options) {
    status_ = ValidateLayout(layout_, "layout");
    report_.transducers.resize(layout_.transducers.size());
  }
  const PoseReport& Update(double t, const Eigen::VectorXd&) {
    report_.t = t;
    report_.status = PoseStatus::kInvalid;
    report_.message = "estimator not implemented yet";
    return report_;
  }
  Layout layout_;
  PoseEstimatorOptions options_;
  Status status_;
  PoseReport report_;
};
}  // namespace internal

PoseEstimator::PoseEstimator(const Layout& layout, const PoseEstimatorOptions& options)
    : impl_(new internal::PoseEstimatorImpl(layout, options)) {}
PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;
const PoseReport& PoseEstimator::Update(double t, const Eigen::VectorXd& readings) {
  return impl_->Update(t, readings);
}
void PoseEstimator::Reset() {}
const Status& PoseEstimator::status() const { return impl_->status_; }
const Layout& PoseEstimator::layout() const { return impl_->layout_; }
const PoseEstimatorOptions& PoseEstimator::options() const { return impl_->options_; }

}  // namespace wirepose
