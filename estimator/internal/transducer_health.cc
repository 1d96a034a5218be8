#include "estimator/internal/transducer_health.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wirepose {
namespace internal {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TransducerHealth::TransducerHealth(const Layout& layout, const PoseEstimatorOptions& options,
                                   const ReadingCheckLimits& limits, int min_candidates)
    : layout_(layout),
      options_(options),
      n_(layout.num_transducers()),
      min_candidates_(min_candidates) {
  checker_.reset(new ReadingChecker(layout_, limits));
  last_good_reading_.assign(n_, kNaN);
  last_good_t_.assign(n_, kNaN);
  excluded_.assign(n_, 0);
  newly_failed_.assign(n_, 0);
  consistent_count_.assign(n_, 0);
  check_.assign(n_, ReadingCheck::kPass);
  candidates_.assign(n_, 0);
  passing_.assign(n_, 0);
}

void TransducerHealth::Reset() {
  std::fill(last_good_reading_.begin(), last_good_reading_.end(), kNaN);
  std::fill(last_good_t_.begin(), last_good_t_.end(), kNaN);
  std::fill(excluded_.begin(), excluded_.end(), 0);
  std::fill(consistent_count_.begin(), consistent_count_.end(), 0);
}

int TransducerHealth::Check(double t, const Eigen::VectorXd& readings,
                            std::vector<TransducerReport>* reports) {
  int m = 0;
  for (int i = 0; i < n_; ++i) {
    const double dt = t - last_good_t_[i];
    const bool recent = std::isfinite(dt) && dt <= options_.max_gap_s && dt > 0;
    check_[i] =
        checker_->Check(i, readings[i], recent ? last_good_reading_[i] : kNaN, recent ? dt : 0.0);
    newly_failed_[i] = 0;
    if (check_[i] == ReadingCheck::kUnderRange || check_[i] == ReadingCheck::kOverRange ||
        check_[i] == ReadingCheck::kRate) {
      newly_failed_[i] = !excluded_[i];
      excluded_[i] = 1;
      consistent_count_[i] = 0;
    }
    passing_[i] = check_[i] == ReadingCheck::kPass;
    candidates_[i] = passing_[i] && !excluded_[i];
    m += candidates_[i];
  }
  if (m < min_candidates_) {
    // Exclusions must not starve the fit: readmit those with a passing reading.
    for (int i = 0; i < n_; ++i) {
      if (excluded_[i] && check_[i] == ReadingCheck::kPass) {
        excluded_[i] = 0;
        consistent_count_[i] = 0;
        candidates_[i] = 1;
        ++m;
      }
    }
  }
  for (int i = 0; i < n_; ++i) {
    TransducerReport& tr = (*reports)[i];
    if (check_[i] != ReadingCheck::kPass) {
      tr.reason.assign(ReadingCheckReason(check_[i]));
    } else if (!candidates_[i]) {
      // Excluded: "recovering" only while it is converging back (consistent
      // at the last samples), "excluded" while it still disagrees.
      tr.reason.assign(consistent_count_[i] > 0 ? "recovering" : "excluded");
    } else {
      tr.reason.clear();
    }
  }
  return m;
}

bool TransducerHealth::any_newly_failed() const {
  for (int i = 0; i < n_; ++i)
    if (newly_failed_[i]) return true;
  return false;
}

void TransducerHealth::Exclude(int i) {
  excluded_[i] = 1;
  consistent_count_[i] = 0;
}

void TransducerHealth::Finish(double t, const Eigen::VectorXd& readings, bool trusted,
                              const std::vector<uint8_t>& used,
                              const std::vector<uint8_t>& just_isolated,
                              const std::vector<TransducerReport>& reports, double w_threshold) {
  for (int i = 0; i < n_; ++i) {
    if (used[i] && trusted) {
      last_good_reading_[i] = readings[i];
      last_good_t_[i] = t;
    }
    if (!excluded_[i] || just_isolated[i] || check_[i] != ReadingCheck::kPass) continue;
    const double z = reports[i].residual / layout_.transducers[i].sigma;
    if (trusted && std::isfinite(z) && std::abs(z) <= w_threshold) {
      last_good_reading_[i] = readings[i];
      last_good_t_[i] = t;
      if (++consistent_count_[i] >= options_.recovery_samples) {
        excluded_[i] = 0;
        consistent_count_[i] = 0;
      }
    } else {
      consistent_count_[i] = 0;
    }
  }
}

}  // namespace internal
}  // namespace wirepose
