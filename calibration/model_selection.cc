// Model choice of the geometric calibration (--solve=auto): blocked
// cross-validation over time blocks of the calibration rows.
#include "calibration/internal/model_selection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

#include "calibration/geometric_calibration.h"
#include "calibration/internal/calibrator.h"
#include "estimator/cable_model.h"
#include "estimator/robust_fit.h"

namespace wirepose {
namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The rows a calibration may use (the rule of Calibrator::SelectRows): enough
// readings, and with truth a pose at their time.
std::vector<int> EligibleRows(const Layout& layout, const ReadingsLog& log, const TruthLog* truth,
                              const GeometricCalibrationOptions& options, bool timed) {
  const int min_readings = truth == nullptr ? 3 : 1;
  double t_lo = -std::numeric_limits<double>::infinity(), t_hi = -t_lo;
  if (truth != nullptr && truth->num_rows() > 0) {
    const double margin = timed ? options.max_time_offset_s : 0.0;
    t_lo = truth->t.front() + margin - layout.time_offset_s;
    t_hi = truth->t.back() - margin - layout.time_offset_s;
  }
  std::vector<int> rows;
  for (int r = 0; r < log.num_rows(); ++r) {
    int valid = 0;
    for (int i = 0; i < log.readings[r].size(); ++i) valid += std::isfinite(log.readings[r][i]);
    if (valid < min_readings || log.t[r] < t_lo || log.t[r] > t_hi) continue;
    rows.push_back(r);
  }
  return rows;
}

ReadingsLog SubLog(const ReadingsLog& log, const std::vector<int>& rows) {
  ReadingsLog sub;
  sub.source = log.source;
  for (int r : rows) {
    sub.t.push_back(log.t[r]);
    sub.readings.push_back(log.readings[r]);
  }
  return sub;
}

std::string Name(const CalibrationParameterSet& s) { return s.empty() ? "none" : s.ToString(); }

// A status message cut to a note's length.
std::string Short(const Status& s) {
  const std::string& m = s.message();
  return m.size() > 160 ? m.substr(0, 157) + "..." : m;
}

GeometricCalibrationResult Fit(const Layout& initial, const ReadingsLog& log, const TruthLog* truth,
                               const GeometricCalibrationOptions& options) {
  Calibrator calibrator(initial, log, truth, options);
  calibrator.set_allow_no_unknowns(options.solve.empty());
  return calibrator.Run();
}

}  // namespace

void HeldOutResiduals(const Layout& layout, const Layout& sigma_layout, const ReadingsLog& readings,
                      const TruthLog* truth, const std::vector<int>& rows,
                      std::vector<double>* residuals, double* redundancy) {
  const int m = layout.num_transducers();
  std::unique_ptr<RobustFit> fit;
  RobustFit::Options fit_options;
  fit_options.loss = RobustLoss::kHuber;
  if (truth == nullptr) fit = std::make_unique<RobustFit>(layout);
  std::vector<uint8_t> used(m);
  for (int r : rows) {
    const Eigen::VectorXd& z = readings.readings[r];
    Pose2 pose;
    int n = 0;
    for (int i = 0; i < m; ++i) {
      used[i] = std::isfinite(z[i]);
      n += used[i];
    }
    if (truth != nullptr) {
      if (!InterpolateTruth(*truth, readings.t[r] + layout.time_offset_s, &pose)) continue;
    } else {
      if (n < 4) continue;
      const RobustFit::Result f = fit->SolveGlobal(z, used, fit_options);
      if (!f.ok) continue;
      pose = f.pose;
    }
    for (int i = 0; i < m; ++i) {
      if (!used[i]) continue;
      const Transducer& t = layout.transducers[i];
      const double d = CableDistance(layout, i, pose);
      residuals->push_back((d - t.zero_length - t.scale * z[i]) /
                           sigma_layout.transducers[i].sigma);
    }
    *redundancy += truth != nullptr ? n : n - 3;
  }
}

double HeldOutRms(const std::vector<double>& residuals, double redundancy, double clip) {
  if (!(redundancy > 0)) return kNaN;
  double sum = 0.0;
  for (double e : residuals) sum += std::min(e * e, clip * clip);
  return std::sqrt(sum / redundancy);
}

double HeldOutSigmaFactor(const std::vector<double>& residuals, double redundancy, double clip) {
  if (residuals.empty() || !(redundancy > 0)) return 1.0;
  double f = 1.0;
  for (int round = 0; round < 50; ++round) {
    double sum = 0.0;
    int inside = 0;
    for (double e : residuals)
      if (std::fabs(e) <= clip * f) {
        sum += e * e;
        ++inside;
      }
    if (inside == 0) break;
    // The redundancy of the readings inside (without truth each row's pose
    // took 3 of its readings' worth).
    const double dof = redundancy * inside / static_cast<double>(residuals.size());
    const double next = std::sqrt(sum / dof);
    if (std::fabs(next - f) < 1e-6 * f) return next;
    f = next;
  }
  return f;
}

GeometricCalibrationResult SelectCalibrationModel(const Layout& initial,
                                                  const ReadingsLog& readings,
                                                  const TruthLog* truth,
                                                  const GeometricCalibrationOptions& options) {
  GeometricCalibrationResult failed;
  failed.layout = initial;
  // Without solve_auto (estimate_sigma on a given list): that list alone,
  // cross-validated for its held-out residuals.
  std::vector<CalibrationParameterSet> candidates =
      !options.solve_auto          ? std::vector<CalibrationParameterSet>{options.solve}
      : options.candidates.empty() ? DefaultCalibrationCandidates(initial, options.endpoint_candidates)
                                   : options.candidates;
  if (truth == nullptr || options.unsurveyed != nullptr)
    candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                    [](const CalibrationParameterSet& c) { return c.time_offset; }),
                     candidates.end());
  if (candidates.empty()) {
    failed.status = InvalidArgument(
        "--solve=auto: no candidate (time_offset needs a truth log and no unsurveyed rows)");
    return failed;
  }
  const int K = options.cv_folds;
  if (K < 2) {
    failed.status = InvalidArgument("--solve=auto: cv_folds must be at least 2");
    return failed;
  }
  const std::vector<int> eligible = EligibleRows(initial, readings, truth, options, false);
  if (static_cast<int>(eligible.size()) < 2 * K) {
    failed.status =
        Status(StatusCode::kNotIdentifiable,
               readings.source + ": " + std::to_string(eligible.size()) +
                   " usable rows, too few for " + std::to_string(K) + " cross-validation blocks");
    return failed;
  }
  // K contiguous time blocks of equal row count.
  std::vector<int> block(eligible.size());
  for (size_t k = 0; k < eligible.size(); ++k)
    block[k] = static_cast<int>(k * static_cast<size_t>(K) / eligible.size());

  GeometricCalibrationOptions fold_options = options;
  fold_options.solve_auto = false;
  fold_options.estimate_sigma = false;  // every candidate scored in the same sigmas
  fold_options.max_std_dev_sigmas = std::numeric_limits<double>::infinity();
  fold_options.max_rows_self_calibration =
      std::min(options.max_rows_self_calibration, options.cv_max_rows);
  fold_options.max_rows_with_truth = std::min(options.max_rows_with_truth, options.cv_max_rows);
  const double clip = options.outlier_sigmas;

  std::vector<CandidateScore> scores;
  std::vector<std::vector<double>> held_out(candidates.size());
  std::vector<double> redundancy(candidates.size(), 0.0);
  for (size_t c = 0; c < candidates.size(); ++c) {
    CandidateScore score;
    score.solve = Name(candidates[c]);
    fold_options.solve = candidates[c];
    for (int k = 0; k < K; ++k) {
      std::vector<int> train, test;
      for (size_t j = 0; j < eligible.size(); ++j)
        (block[j] == k ? test : train).push_back(eligible[j]);
      const GeometricCalibrationResult r =
          Fit(initial, SubLog(readings, train), truth, fold_options);
      if (!r.status.ok()) {
        score.note = "block " + std::to_string(k + 1) + ": " + Short(r.status);
        break;
      }
      HeldOutResiduals(r.layout, initial, readings, truth, test, &held_out[c], &redundancy[c]);
      ++score.folds_fitted;
    }
    score.held_out_rms =
        score.folds_fitted == K ? HeldOutRms(held_out[c], redundancy[c], clip) : kNaN;
    scores.push_back(score);
  }

  // Best held-out figure first; the first the full rows accept is chosen.
  std::vector<size_t> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const double sa = scores[a].held_out_rms, sb = scores[b].held_out_rms;
    if (std::isnan(sa) != std::isnan(sb)) return std::isnan(sb);
    return sa < sb;
  });
  GeometricCalibrationResult last_refusal;
  bool any_tried = false;
  for (size_t idx : order) {
    if (std::isnan(scores[idx].held_out_rms)) break;
    // The layout as it is stands only if it predicts best: a better list
    // refused for its std devs is a refusal, not a reason to calibrate nothing.
    if (candidates[idx].empty() && idx != order.front()) {
      scores[idx].note = "not a fallback: a list that predicts better was refused";
      continue;
    }
    GeometricCalibrationOptions final_options = options;
    final_options.solve_auto = false;
    final_options.solve = candidates[idx];
    // estimate_sigma: the sigma the held-out blocks support (the prediction
    // error of the calibrated model on rows it was not fitted to), not the
    // in-sample residuals'.
    Layout start = initial;
    double sigma_factor = 1.0;
    if (options.estimate_sigma) {
      sigma_factor = HeldOutSigmaFactor(held_out[idx], redundancy[idx], clip);
      for (Transducer& t : start.transducers) t.sigma *= sigma_factor;
      final_options.estimate_sigma = false;
    }
    GeometricCalibrationResult r = Fit(start, readings, truth, final_options);
    r.sigma_factor = sigma_factor;
    any_tried = true;
    if (r.status.ok()) {
      scores[idx].chosen = true;
      if (options.solve_auto) r.candidates = scores;
      return r;
    }
    scores[idx].note = "refused on all rows: " + Short(r.status);
    last_refusal = r;
  }
  if (any_tried && !options.solve_auto) return last_refusal;
  if (any_tried) {
    last_refusal.candidates = scores;
    last_refusal.status = Status(last_refusal.status.code(),
                                 "--solve=auto: every candidate that could be cross-validated was "
                                 "refused on all rows; the last: " +
                                     last_refusal.status.message());
    return last_refusal;
  }
  failed.candidates = scores;
  failed.status = Status(StatusCode::kNotIdentifiable,
                         "--solve=auto: no candidate could be fitted in every cross-validation "
                         "block (" +
                             (scores.empty() ? std::string() : scores[0].note) + ")");
  return failed;
}

}  // namespace internal
}  // namespace wirepose
