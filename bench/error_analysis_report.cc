// error_analysis_report: the IC 9254 error analysis redone by Monte Carlo.
//
//   build/bin/error_analysis_report --runs=1000          # writes docs/ERROR_ANALYSIS.md
//   build/bin/error_analysis_report --runs=50 --short    # prints the tables (scripts/demo)
//
// For the nominal layout over both reference maneuvers (SCENARIO.md) it
// simulates (simulator/simulator.h) every error source alone and all together,
// runs the estimator (estimator/pose_estimator.h, or --estimator=gn for a plain
// least-squares fit with the library solver, no fault detection) on every sample, and reports position and
// heading error (RMS, 95th percentile, worst point), the covariance's
// prediction beside the Monte Carlo, a fault campaign, and SVG plots.
// Progress goes to stderr. Seeds are fixed: the same command gives the same
// numbers.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "common/svg.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/robust_fit.h"
#include "layout_opt/layout_problem.h"
#include "simulator/fault_model.h"
#include "simulator/maneuver.h"
#include "simulator/sensor_model.h"
#include "simulator/simulator.h"

DEFINE_int32(runs, 1000, "Monte Carlo runs per error source and maneuver");
DEFINE_int32(fault_runs, 0, "runs per fault type and size (0: runs / 10, at least 20)");
DEFINE_bool(short, false,
            "short mode for scripts/demo: the paper model and one fault (jump 0.5 ft on T2), "
            "both maneuvers; prints the tables to stdout and writes no files");
DEFINE_string(layout, "", "layout JSON (default: data/layouts/ic9254_nominal.json)");
DEFINE_string(out, "", "markdown report (default: docs/ERROR_ANALYSIS.md in the source tree)");
DEFINE_string(figures, "", "SVG directory (default: docs/figures in the source tree)");
DEFINE_string(mine, "",
              "layout problem JSON whose mine.free_space the plan figures draw (default: "
              "data/layout_problems/ic9254_reference.json, SCENARIO.md's entry and crosscut)");
DEFINE_string(estimator, "pose",
              "pose: wirepose::PoseEstimator (default options plus each case's sampling model and "
              "error whiteness, OptionsFor); gn: a plain "
              "least-squares fit of the four cables (no fault detection)");
DEFINE_string(revision, "",
              "source revision to name in the report (default: asked of git in the source tree)");
DEFINE_bool(compensate_sampling, true,
            "tell the estimator each case's sampling model (reading_delay_s, "
            "reading_time_jitter_s: the sample-rate lag removed); false: the readings are "
            "taken as of their row time");
DEFINE_bool(report_fused, false, "the estimator reports its fused track (report_fused)");
DEFINE_uint64(seed, 20260101, "base seed (run r of a case uses a seed derived from it)");

namespace wp = wirepose;

namespace {

// ------------------------------------------------------------------ estimators

// One estimate per sample, whatever the estimator.
struct Estimate {
  wp::PoseStatus status = wp::PoseStatus::kInvalid;
  wp::Pose2 pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  std::string excluded;
  double hpl = std::numeric_limits<double>::quiet_NaN();  // NaN for the plain fit
  double heading_pl_rad = std::numeric_limits<double>::quiet_NaN();
};

// Plain least squares on the readings (layout sigma weights) with the
// library's pose solver, started from the previous estimate; the fallback
// named in the report when asked for.
class LeastSquaresFit {
 public:
  explicit LeastSquaresFit(const wp::Layout& layout)
      : layout_(layout), solver_(layout), used_(layout.num_transducers(), 0) {}
  void Reset(const wp::Pose2& start) { pose_ = start; }
  Estimate Update(const Eigen::VectorXd& readings) {
    Estimate e;
    for (int i = 0; i < readings.size(); ++i) used_[i] = std::isfinite(readings[i]) ? 1 : 0;
    wp::RobustFit::Options o;
    o.max_iterations = 20;
    const wp::RobustFit::Result r = solver_.Solve(readings, used_, pose_, o);
    if (!r.ok) return e;
    pose_ = r.pose;
    e.status = wp::PoseStatus::kOk;
    e.pose = pose_;
    e.covariance = wp::PoseCovariance(layout_, pose_).covariance;
    return e;
  }

 private:
  const wp::Layout& layout_;
  wp::RobustFit solver_;
  std::vector<uint8_t> used_;
  wp::Pose2 pose_;
};

// The estimator options that describe a simulated error model: the sampling
// time of the readings (a hold of 1/rate: delay 1/(2 rate), jitter
// 1/(rate sqrt 12); a latency of 1/rate: delay 1/rate) and, for white noise
// only, white_error_fraction = 1. Without --compensate_sampling the
// estimator's defaults (readings taken at their row time).
wp::PoseEstimatorOptions OptionsFor(const wp::SensorErrorModel& model, double rate_hz,
                                    bool compensate = true) {
  wp::PoseEstimatorOptions o;
  if (FLAGS_compensate_sampling && compensate) {
    if (model.sampling == wp::SamplingError::kHold) {
      o.reading_delay_s = 0.5 / rate_hz;
      o.reading_time_jitter_s = 1.0 / (rate_hz * std::sqrt(12.0));
    } else if (model.sampling == wp::SamplingError::kLatency) {
      o.reading_delay_s = 1.0 / rate_hz;
    }
  }
  const bool white_only = model.transducer.kind == wp::TransducerErrorKind::kNone &&
                          !model.adc.enabled && model.transducer.noise_fraction_fs > 0;
  if (white_only) o.white_error_fraction = 1.0;
  o.report_fused = FLAGS_report_fused;
  return o;
}

class AnyEstimator {
 public:
  AnyEstimator(const wp::Layout& layout, bool gn, const wp::PoseEstimatorOptions& options = {})
      : gn_(gn), fit_(layout) {
    if (!gn_) pose_ = std::make_unique<wp::PoseEstimator>(layout, options);
  }
  void Start(const wp::Pose2& start) {
    if (gn_) fit_.Reset(start);
  }
  Estimate Update(double t, const Eigen::VectorXd& readings) {
    if (gn_) return fit_.Update(readings);
    const wp::PoseReport& r = pose_->Update(t, readings);
    Estimate e;
    e.status = r.status;
    e.pose = r.pose;
    e.covariance = r.covariance;
    e.excluded = r.excluded_ids;
    e.hpl = r.hpl;
    e.heading_pl_rad = r.heading_pl_rad;
    return e;
  }

 private:
  bool gn_;
  LeastSquaresFit fit_;
  std::unique_ptr<wp::PoseEstimator> pose_;
};

// ------------------------------------------------------------------ statistics

double Percentile(std::vector<float> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

std::string Pct(double fraction) {
  return std::isfinite(fraction) ? wp::FixedOrNa(100.0 * fraction, 1) + "%" : "n/a";
}

// Small rates (false alarms) with three decimals and the count scale.
std::string PctFine(double fraction) {
  return std::isfinite(fraction) ? wp::FixedOrNa(100.0 * fraction, 3) + "%" : "n/a";
}

// The source tree's commit, and whether estimator/ has uncommitted changes
// (the figures name the estimator that produced them).
std::string SourceRevision(const std::string& source_dir) {
  auto run = [](const std::string& command) {
    std::string out;
    if (FILE* p = popen(command.c_str(), "r")) {
      char buf[256];
      while (std::fgets(buf, sizeof(buf), p)) out += buf;
      pclose(p);
    }
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    return out;
  };
  const std::string head = run("git -C '" + source_dir + "' rev-parse --short HEAD 2>/dev/null");
  if (head.empty()) return "unknown (not a git checkout)";
  const std::string dirty =
      run("git -C '" + source_dir + "' status --porcelain -- estimator 2>/dev/null");
  return "commit " + head + (dirty.empty() ? "" : " with uncommitted changes in estimator/");
}

// ------------------------------------------------------------------ cases

struct SourceCase {
  std::string name;
  std::string what;
  wp::SensorErrorModel model;
  // The efficiency column needs reading errors that are random across runs
  // and independent across transducers (not the deterministic appendix curves
  // or quantisation, not the sampling error, which moves all cables together).
  bool efficiency_defined = false;
  // The estimator is told the sampling model (OptionsFor).
  bool compensate = true;
};

std::vector<SourceCase> SourceCases(bool short_mode, double layout_sigma_fraction_fs) {
  using wp::SamplingError;
  using wp::SensorErrorModel;
  using wp::TransducerErrorKind;
  std::vector<SourceCase> cases;
  auto only = [](auto edit) {
    SensorErrorModel m = SensorErrorModel::None();
    edit(&m);
    return m;
  };
  if (!short_mode) {
    cases.push_back(
        {"transducer typical", "non-linearity within +-0.05 pct FS (+-0.031 ft)",
         only([](SensorErrorModel* m) { m->transducer.kind = TransducerErrorKind::kTypical; })});
    cases.push_back(
        {"transducer stated", "non-linearity within +-0.1 pct FS (+-0.063 ft)",
         only([](SensorErrorModel* m) { m->transducer.kind = TransducerErrorKind::kStated; })});
    cases.push_back(
        {"transducer appendix", "appendix A curves through the appendix B lines",
         only([](SensorErrorModel* m) { m->transducer.kind = TransducerErrorKind::kAppendix; })});
    cases.push_back({"general calibration line", "appendix A curves through the one general line",
                     only([](SensorErrorModel* m) {
                       m->transducer.kind = TransducerErrorKind::kAppendixGeneral;
                     })});
    cases.push_back(
        {"A/D accuracy", "static +-0.035 pct FSR per channel", only([](SensorErrorModel* m) {
           m->adc.enabled = true;
           m->adc.quantize = false;
           m->adc.noise_lsb_rms = 0;
         })});
    cases.push_back(
        {"A/D quantisation", "12 bits over 10 V, +-0.5 LSB", only([](SensorErrorModel* m) {
           m->adc.enabled = true;
           m->adc.noise_lsb_rms = 0;
           m->adc.accuracy_fraction_fsr = 0;
         })});
    cases.push_back({"A/D noise", "0.2 LSB RMS", only([](SensorErrorModel* m) {
                       m->adc.enabled = true;
                       m->adc.quantize = false;
                       m->adc.accuracy_fraction_fsr = 0;
                     })});
    cases.push_back({"A/D all", "accuracy + quantisation + noise",
                     only([](SensorErrorModel* m) { m->adc.enabled = true; })});
    cases.push_back({"sampling hold 5 Hz", "pose used up to 0.2 s after its readings",
                     only([](SensorErrorModel* m) { m->sampling = SamplingError::kHold; })});
    cases.push_back({"sampling latency 5 Hz", "pose always 0.2 s old (worst case)",
                     only([](SensorErrorModel* m) { m->sampling = SamplingError::kLatency; })});
    cases.push_back({"sampling hold 5 Hz, not compensated",
                     "as above, the estimator told nothing of the sampling time",
                     only([](SensorErrorModel* m) { m->sampling = SamplingError::kHold; })});
    cases.back().compensate = false;
    cases.push_back({"white noise = layout sigma",
                     "Gaussian 0.0208 ft per sample (the estimator's own model)",
                     only([&](SensorErrorModel* m) {
                       m->transducer.noise_fraction_fs = layout_sigma_fraction_fs;
                     })});
  }
  cases.push_back(
      {"paper: all together", "typical transducer + A/D + 5 Hz hold", SensorErrorModel::Paper()});
  cases.push_back({"paper, not compensated",
                   "as above, the estimator told nothing of the sampling time",
                   SensorErrorModel::Paper()});
  cases.back().compensate = false;
  if (!short_mode) {
    SensorErrorModel worst = SensorErrorModel::Paper();
    worst.transducer.kind = TransducerErrorKind::kStated;
    worst.sampling = SamplingError::kLatency;
    cases.push_back({"stated + A/D + latency", "the pessimistic reading of the paper", worst});
  }
  for (SourceCase& c : cases) {
    c.efficiency_defined = c.name == "transducer typical" || c.name == "transducer stated" ||
                           c.name == "A/D accuracy" || c.name == "A/D noise" ||
                           c.name == "white noise = layout sigma";
  }
  return cases;
}

// Results of one source case on one maneuver.
struct SourceResult {
  std::string maneuver;
  int runs = 0;
  int samples = 0;
  double rms_pos = 0, p95_pos = 0, max_pos = 0;
  double rms_head_deg = 0, p95_head_deg = 0, max_head_deg = 0;
  // The sample of the maneuver where the RMS position error is largest.
  double worst_t = 0, worst_rms_pos = 0, worst_rms_head_deg = 0;
  wp::Pose2 worst_pose;
  // Fraction of samples not reported ok (false alarms on fault-free data).
  double not_ok_fraction = 0;
  std::map<std::string, long> status_counts;
  // Covariance: per sample, across runs.
  double mean_ratio_sd_x = 0, mean_ratio_sd_y = 0, mean_ratio_sd_h = 0;  // MC / predicted
  double nees = 0;              // mean e^T P^-1 e with the reported covariance (3 if consistent)
  double efficiency = 0;        // trace of the bound with measured reading sd / MC trace
  double max_bias_pos = 0;      // largest |mean error| (position) over the samples
  double reading_error_sd = 0;  // RMS reading error (all transducers, samples, runs)
  // Per sample (for plots).
  std::vector<double> t, rms_pos_t, rms_head_t, pred_pos_t, pred_head_t;
  std::vector<wp::Pose2> truth;
  std::vector<Eigen::Matrix2d> mc_cov_xy, pred_cov_xy;
};

uint64_t CaseSeed(uint64_t base, int case_index, int maneuver_index, int run) {
  return base + 1000003ULL * case_index + 7919ULL * maneuver_index + 1ULL * run * 104729ULL;
}

SourceResult RunSourceCase(const wp::Layout& layout, const wp::Maneuver& maneuver,
                           int maneuver_index, const SourceCase& c, int case_index, int runs,
                           bool gn, uint64_t base_seed) {
  SourceResult out;
  out.maneuver = maneuver.name();
  const wp::Trajectory trajectory = wp::Trajectory::FromManeuver(maneuver);
  const std::vector<double> times = maneuver.SampleTimes(5.0);
  const int n = static_cast<int>(times.size());
  const int m = layout.num_transducers();
  out.runs = runs;
  out.samples = n;
  std::vector<float> pos_err, head_err;
  pos_err.reserve(static_cast<size_t>(runs) * n);
  head_err.reserve(static_cast<size_t>(runs) * n);
  std::vector<Eigen::Vector3d> sum_e(n, Eigen::Vector3d::Zero());
  std::vector<Eigen::Matrix3d> sum_ee(n, Eigen::Matrix3d::Zero());
  std::vector<Eigen::VectorXd> sum_r2(n, Eigen::VectorXd::Zero(m));
  std::vector<Eigen::Matrix3d> reported(n, Eigen::Matrix3d::Zero());
  std::vector<int> reported_count(n, 0);
  double nees_sum = 0;
  long nees_count = 0, not_ok = 0, total = 0;
  double reading_sq = 0;
  long reading_count = 0;

  wp::SimulationOptions options;
  options.errors = c.model;
  options.rate_hz = 5.0;
  for (int r = 0; r < runs; ++r) {
    options.seed = CaseSeed(base_seed, case_index, maneuver_index, r);
    wp::SimulationResult sim;
    const wp::Status s = wp::Simulate(layout, trajectory, times, options, &sim);
    CHECK(s.ok()) << s.ToString();
    AnyEstimator estimator(layout, gn, OptionsFor(c.model, options.rate_hz, c.compensate));
    estimator.Start(sim.samples.front().truth);
    for (int k = 0; k < n; ++k) {
      const wp::SimulatedSample& smp = sim.samples[k];
      Eigen::VectorXd exact;
      wp::PredictReadings(layout, smp.truth, &exact);
      const Eigen::VectorXd dr = smp.readings - exact;
      sum_r2[k] += dr.cwiseAbs2();
      reading_sq += dr.squaredNorm();
      reading_count += m;
      const Estimate e = estimator.Update(smp.t, smp.readings);
      ++total;
      out.status_counts[wp::PoseStatusName(e.status)]++;
      if (e.status != wp::PoseStatus::kOk) ++not_ok;
      if (e.status != wp::PoseStatus::kOk && e.status != wp::PoseStatus::kExcluded) continue;
      Eigen::Vector3d err(e.pose.x - smp.truth.x, e.pose.y - smp.truth.y,
                          wp::WrapAngle(e.pose.heading_rad - smp.truth.heading_rad));
      pos_err.push_back(static_cast<float>(std::hypot(err[0], err[1])));
      head_err.push_back(static_cast<float>(std::abs(wp::RadToDeg(err[2]))));
      sum_e[k] += err;
      sum_ee[k] += err * err.transpose();
      if (e.status == wp::PoseStatus::kOk && e.covariance.determinant() > 0) {
        reported[k] += e.covariance;
        reported_count[k]++;
        nees_sum += err.dot(e.covariance.ldlt().solve(err));
        ++nees_count;
      }
    }
  }

  auto rms = [](const std::vector<float>& v) {
    double s = 0;
    for (float x : v) s += static_cast<double>(x) * x;
    return v.empty() ? std::nan("") : std::sqrt(s / v.size());
  };
  out.rms_pos = rms(pos_err);
  out.rms_head_deg = rms(head_err);
  out.p95_pos = Percentile(pos_err, 0.95);
  out.p95_head_deg = Percentile(head_err, 0.95);
  out.max_pos = pos_err.empty() ? std::nan("") : *std::max_element(pos_err.begin(), pos_err.end());
  out.max_head_deg =
      head_err.empty() ? std::nan("") : *std::max_element(head_err.begin(), head_err.end());
  out.not_ok_fraction = total ? static_cast<double>(not_ok) / total : 0;
  out.nees = nees_count ? nees_sum / nees_count : std::nan("");
  out.reading_error_sd = reading_count ? std::sqrt(reading_sq / reading_count) : 0;

  double ratio_x = 0, ratio_y = 0, ratio_h = 0, eff = 0;
  int used = 0;
  for (int k = 0; k < n; ++k) {
    const wp::Pose2 truth = trajectory.PoseAt(times[k]);
    const wp::PoseCovarianceResult pred = wp::PoseCovariance(layout, truth);
    const double count = runs;  // every sample of every run, unless not ok
    const Eigen::Vector3d mean = sum_e[k] / count;
    const Eigen::Matrix3d mc = sum_ee[k] / count;  // second moment about 0 (includes bias)
    const double rms_pos_k = std::sqrt(mc(0, 0) + mc(1, 1));
    out.t.push_back(times[k]);
    out.truth.push_back(truth);
    out.rms_pos_t.push_back(rms_pos_k);
    out.rms_head_t.push_back(wp::RadToDeg(std::sqrt(mc(2, 2))));
    out.pred_pos_t.push_back(std::sqrt(pred.covariance(0, 0) + pred.covariance(1, 1)));
    out.pred_head_t.push_back(wp::RadToDeg(std::sqrt(pred.covariance(2, 2))));
    out.mc_cov_xy.push_back(mc.block<2, 2>(0, 0));
    out.pred_cov_xy.push_back(pred.covariance.block<2, 2>(0, 0));
    out.max_bias_pos = std::max(out.max_bias_pos, std::hypot(mean[0], mean[1]));
    if (rms_pos_k > out.worst_rms_pos) {
      out.worst_rms_pos = rms_pos_k;
      out.worst_t = times[k];
      out.worst_pose = truth;
      out.worst_rms_head_deg = wp::RadToDeg(std::sqrt(mc(2, 2)));
    }
    if (!pred.ok) continue;
    ratio_x += std::sqrt(mc(0, 0) / pred.covariance(0, 0));
    ratio_y += std::sqrt(mc(1, 1) / pred.covariance(1, 1));
    ratio_h += std::sqrt(mc(2, 2) / pred.covariance(2, 2));
    // The best linear unbiased bound for the reading errors actually seen at
    // this sample (per-transducer RMS across runs, taken as independent).
    Eigen::VectorXd sd = (sum_r2[k] / count).cwiseSqrt();
    Eigen::MatrixXd J;
    Eigen::VectorXd pr;
    wp::PredictReadings(layout, truth, &pr, &J);
    bool sd_ok = true;
    for (int i = 0; i < m; ++i) sd_ok = sd_ok && sd[i] > 1e-12;
    if (sd_ok) {
      const wp::PoseCovarianceResult bound = wp::PoseCovarianceFromJacobian(J, sd);
      if (bound.ok && mc.trace() > 0) eff += bound.covariance.trace() / mc.trace();
    }
    ++used;
  }
  if (used) {
    out.mean_ratio_sd_x = ratio_x / used;
    out.mean_ratio_sd_y = ratio_y / used;
    out.mean_ratio_sd_h = ratio_h / used;
    out.efficiency = eff / used;
  }
  return out;
}

// ------------------------------------------------------------------ faults

struct FaultCell {
  wp::FaultKind kind;
  double size;
};

std::vector<FaultCell> FaultCells(bool short_mode) {
  using wp::FaultKind;
  if (short_mode) return {{FaultKind::kJump, 0.5}};
  return {
      {FaultKind::kJump, 0.05},      {FaultKind::kJump, 0.1},       {FaultKind::kJump, 0.25},
      {FaultKind::kJump, 0.5},       {FaultKind::kJump, 2.0},       {FaultKind::kDrift, 0.005},
      {FaultKind::kDrift, 0.02},     {FaultKind::kDrift, 0.1},      {FaultKind::kStuck, 0.0},
      {FaultKind::kSnapped, 0.0},    {FaultKind::kObstructed, 0.1}, {FaultKind::kObstructed, 0.5},
      {FaultKind::kObstructed, 2.0}, {FaultKind::kDropout, 0.0}};
}

struct FaultResult {
  std::string maneuver;
  FaultCell cell;
  int runs = 0;
  double run_detect = 0;       // runs with any sample flagged during the fault
  double sample_detect = 0;    // faulty samples flagged (not ok, or the faulty id excluded)
  double sample_isolate = 0;   // faulty samples with status excluded and exactly that id
  double wrong_isolation = 0;  // faulty samples where a healthy transducer was excluded
  double median_delay_s = 0;   // first flag after the fault start (runs that flag)
  double max_pos_trusted = 0;  // largest position error of an ok / excluded pose
  double max_head_trusted_deg = 0;
  double max_pos_ok = 0;  // the same, ok poses only (missed detections)
  // Over the same poses: the largest error / protection level (position and
  // heading; integrity holds below 1) and how many were over 5 sigma.
  double max_pos_over_hpl = 0;
  double max_head_over_pl = 0;
  long trusted = 0, over_5_sigma = 0;
};

FaultResult RunFaultCell(const wp::Layout& layout, const wp::Maneuver& maneuver, int maneuver_index,
                         const FaultCell& cell, int cell_index, int runs, bool gn,
                         uint64_t base_seed) {
  // Each run: a 30 s window at a random place of the maneuver, the fault from
  // 10 s into it (the tracker has settled) to the end, on transducer r mod 4;
  // the paper's error model.
  FaultResult out;
  out.maneuver = maneuver.name();
  out.cell = cell;
  out.runs = runs;
  const wp::Trajectory trajectory = wp::Trajectory::FromManeuver(maneuver);
  const double window_s = 30.0, lead_s = 10.0;
  long faulty = 0, detected = 0, isolated = 0, wrong = 0;
  int runs_detected = 0;
  std::vector<double> delays;
  for (int r = 0; r < runs; ++r) {
    const uint64_t seed = CaseSeed(base_seed ^ 0x5eedfa17ULL, cell_index, maneuver_index, r);
    wp::SimRandom pick(seed);
    const double t0 =
        std::floor(pick.Uniform(0.0, std::max(0.0, maneuver.duration() - window_s)) * 5.0) / 5.0;
    std::vector<double> times;
    for (int k = 0; k <= static_cast<int>(window_s * 5.0 + 1e-9); ++k)
      times.push_back(t0 + k / 5.0);
    wp::Fault fault;
    fault.kind = cell.kind;
    fault.transducer = r % layout.num_transducers();
    fault.start_s = t0 + lead_s;
    fault.size = cell.size;
    wp::SimulationOptions options;
    options.seed = seed;
    options.faults = {fault};
    wp::SimulationResult sim;
    const wp::Status s = wp::Simulate(layout, trajectory, times, options, &sim);
    CHECK(s.ok()) << s.ToString();
    AnyEstimator estimator(layout, gn, OptionsFor(options.errors, options.rate_hz));
    estimator.Start(sim.samples.front().truth);
    const std::string& id = layout.transducers[fault.transducer].id;
    bool run_flagged = false;
    for (const wp::SimulatedSample& smp : sim.samples) {
      const Estimate e = estimator.Update(smp.t, smp.readings);
      if (smp.faulty.empty()) continue;
      ++faulty;
      const bool id_out = (";" + e.excluded + ";").find(";" + id + ";") != std::string::npos;
      const bool flagged = e.status != wp::PoseStatus::kOk || id_out;
      if (flagged) {
        ++detected;
        if (!run_flagged) delays.push_back(smp.t - fault.start_s);
        run_flagged = true;
      }
      if (e.status == wp::PoseStatus::kExcluded && e.excluded == id) ++isolated;
      if (!e.excluded.empty() && e.excluded != id) ++wrong;
      if (e.status == wp::PoseStatus::kOk || e.status == wp::PoseStatus::kExcluded) {
        const double dp = std::hypot(e.pose.x - smp.truth.x, e.pose.y - smp.truth.y);
        const double dh =
            std::abs(wp::RadToDeg(wp::WrapAngle(e.pose.heading_rad - smp.truth.heading_rad)));
        out.max_pos_trusted = std::max(out.max_pos_trusted, dp);
        out.max_head_trusted_deg = std::max(out.max_head_trusted_deg, dh);
        if (e.status == wp::PoseStatus::kOk) out.max_pos_ok = std::max(out.max_pos_ok, dp);
        if (e.hpl > 0) out.max_pos_over_hpl = std::max(out.max_pos_over_hpl, dp / e.hpl);
        if (e.heading_pl_rad > 0)
          out.max_head_over_pl =
              std::max(out.max_head_over_pl, wp::DegToRad(dh) / e.heading_pl_rad);
        ++out.trusted;
        const Eigen::Vector3d d(e.pose.x - smp.truth.x, e.pose.y - smp.truth.y,
                                wp::WrapAngle(e.pose.heading_rad - smp.truth.heading_rad));
        for (int k = 0; k < 3; ++k) {
          if (std::abs(d[k]) > 5.0 * std::sqrt(e.covariance(k, k))) {
            ++out.over_5_sigma;
            break;
          }
        }
      }
    }
    if (run_flagged) ++runs_detected;
  }
  out.run_detect = runs ? static_cast<double>(runs_detected) / runs : 0;
  out.sample_detect = faulty ? static_cast<double>(detected) / faulty : 0;
  out.sample_isolate = faulty ? static_cast<double>(isolated) / faulty : 0;
  out.wrong_isolation = faulty ? static_cast<double>(wrong) / faulty : 0;
  if (!delays.empty()) {
    std::sort(delays.begin(), delays.end());
    out.median_delay_s = delays[delays.size() / 2];
  } else {
    out.median_delay_s = std::nan("");
  }
  return out;
}

std::string FaultSizeText(const FaultCell& c, const std::string& units) {
  switch (c.kind) {
    case wp::FaultKind::kJump:
    case wp::FaultKind::kObstructed:
      return wp::FixedOrNa(c.size, 2) + " " + units;
    case wp::FaultKind::kDrift:
      return wp::FixedOrNa(c.size, 3) + " " + units + "/s";
    case wp::FaultKind::kStuck:
      return "held";
    case wp::FaultKind::kSnapped:
      return "reads " + wp::FixedOrNa(c.size, 2);
    case wp::FaultKind::kDropout:
      return "missing";
  }
  return "";
}

// ------------------------------------------------------------------ SVG

// Plan view: the mine's free space (from the problem file), anchors, the
// origin's path with heading marks, the machine outline at start and end, and
// 2-sigma ellipses (predicted and Monte Carlo) magnified.
std::string PlanSvg(const wp::Layout& layout, const std::vector<wp::Polygon2>& free_space,
                    const SourceResult& r, const std::string& title, double magnify) {
  const std::string units = wp::LengthUnitName(layout.units);
  // Extent: anchors, the path and the body at start and end, plus 8 units.
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto extend = [&](const Eigen::Vector2d& p) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  };
  const std::vector<Eigen::Vector2d> body = {{0, -5.5}, {34, -5.5}, {34, 5.5}, {0, 5.5}};
  for (const wp::Anchor& a : layout.anchors) extend(a.xyz_local.head<2>());
  for (const wp::Pose2& p : r.truth) extend(Eigen::Vector2d(p.x, p.y));
  for (const wp::Pose2* p : {&r.truth.front(), &r.truth.back()})
    for (const auto& c : body) extend(p->TransformToLocal(c));
  x0 -= 8, x1 += 8, y0 -= 8, y1 += 8;
  const double W = 860, left = 60, top = 40, right = 20;
  const double s = (W - left - right) / (x1 - x0);
  const double panel_h = (y1 - y0) * s;
  const double H = top + panel_h + 44 + 3 * 16 + 16;
  const wp::SvgScale X{x0, x1, left, W - right};
  const wp::SvgScale Y{y0, y1, top + panel_h, top};
  wp::SvgDocument svg(W, H);
  svg.Text(left, 25, title, wp::SvgTextStyle(15));
  const wp::SvgRect box{left, top, W - right - left, panel_h};
  svg.BeginGroup(svg.ClipRect(box));
  if (!free_space.empty()) {
    svg.Rect(box, wp::SvgStyle::Filled("#c8b89f"));
    for (const wp::Polygon2& poly : free_space) {
      std::vector<wp::SvgPoint> pts;
      for (const auto& v : poly.vertices) pts.push_back({X(v.x()), Y(v.y())});
      svg.Polygon(pts, wp::SvgStyle::Filled("#f7f4ec"));
      pts.push_back(pts.front());
      svg.Polyline(pts, wp::SvgStyle::Line("#8a6d3b", 1.5));
    }
  }
  const std::vector<double> tx = wp::NiceTicks(x0, x1, 12), ty = wp::NiceTicks(y0, y1, 8);
  svg.GridX(X, top, top + panel_h, tx);
  svg.GridY(Y, left, W - right, ty);
  // Machine body outline (0..34, +-5.5, SCENARIO.md) at the first and last pose.
  auto outline = [&](const wp::Pose2& p, const wp::SvgStyle& style) {
    std::vector<wp::SvgPoint> pts;
    for (const auto& c : body) {
      const Eigen::Vector2d q = p.TransformToLocal(c);
      pts.push_back({X(q.x()), Y(q.y())});
    }
    svg.Polygon(pts, style);
  };
  outline(r.truth.front(), wp::SvgStyle::Line("#999", 1).WithDash("4,3"));
  outline(r.truth.back(), wp::SvgStyle::Line("#555", 1));
  // Cables at the last pose.
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Eigen::Vector3d a = layout.AnchorOf(i);
    const Eigen::Vector3d b = wp::AttachmentInLocal(layout.AttachmentOf(i), r.truth.back());
    svg.Line(X(a.x()), Y(a.y()), X(b.x()), Y(b.y()), wp::SvgStyle::Line("#2ca02c", 0.8));
  }
  std::vector<wp::SvgPoint> path;
  for (const wp::Pose2& p : r.truth) path.push_back({X(p.x), Y(p.y)});
  svg.Polyline(path, wp::SvgStyle::Line("black", 1));
  // Ellipses and heading marks every 5 s.
  auto ellipse = [&](const wp::Pose2& p, const Eigen::Matrix2d& cov, const wp::SvgStyle& style) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d sd = es.eigenvalues().cwiseMax(0).cwiseSqrt();
    const Eigen::Vector2d major = es.eigenvectors().col(1);
    // Screen y points down: the angle of the major axis flips sign.
    const double angle_deg = -wp::RadToDeg(std::atan2(major.y(), major.x()));
    svg.Ellipse(X(p.x), Y(p.y), 2 * magnify * sd[1] * s, 2 * magnify * sd[0] * s, angle_deg, style);
  };
  const int step = std::max(1, static_cast<int>(std::lround(5.0 / (r.t[1] - r.t[0]))));
  for (size_t k = 0; k < r.t.size(); k += step) {
    const wp::Pose2& p = r.truth[k];
    svg.Arrow(X(p.x), Y(p.y), X(p.x) + 18 * std::cos(p.heading_rad),
              Y(p.y) - 18 * std::sin(p.heading_rad), 5, wp::SvgStyle::Line("#555", 0.8));
    ellipse(p, r.pred_cov_xy[k], wp::SvgStyle::Line("#1f77b4", 1.2));
    ellipse(p, r.mc_cov_xy[k], wp::SvgStyle::Line("#d62728", 1).WithDash("3,2"));
  }
  svg.EndGroup();
  for (const wp::Anchor& a : layout.anchors) {
    svg.Rect(X(a.xyz_local.x()) - 4, Y(a.xyz_local.y()) - 4, 8, 8, wp::SvgStyle::Filled("black"));
    svg.Text(X(a.xyz_local.x()) - 8, Y(a.xyz_local.y()) + 4, a.id,
             wp::SvgTextStyle(10).Anchor(wp::SvgAnchor::kEnd));
  }
  svg.Rect(box, wp::SvgStyle::Line("#888", 1));
  const double axis_bottom = svg.BottomAxis(X, top + panel_h, tx, "x (" + units + ")");
  svg.LeftAxis(Y, left, ty, "y (" + units + ")");
  svg.TextLines(left, axis_bottom + 16,
                wp::WrapText("Blue: predicted 2-sigma ellipse (layout sigma); red dashed: Monte "
                             "Carlo 2-sigma (second moment about the truth, bias included); both "
                             "magnified x" +
                                 wp::FixedOrNa(magnify, 0) +
                                 ", every 5 s, with a heading mark. Black: path of the machine "
                                 "origin; grey: body at start (dashed) and end; green: cables at "
                                 "the end; brown: pillars, light: the mine's free space.",
                             W - left - right, 11),
                wp::SvgTextStyle(11), 16);
  return svg.Finish();
}

// Error against time: RMS position and heading error (Monte Carlo) and the
// predicted 1-sigma of each as a band.
std::string TimeSvg(const SourceResult& r, const std::string& units, const std::string& title) {
  const double W = 860, H = 560, left = 70, right = 20;
  wp::SvgDocument svg(W, H);
  svg.Text(left, 22, title, wp::SvgTextStyle(15));
  const double t1 = r.t.back();
  const wp::SvgScale X{0, t1, left, W - right};
  const std::vector<double> tt = wp::NiceTicks(0, t1, 12);
  auto panel = [&](double top, double height, const std::vector<double>& mc,
                   const std::vector<double>& pred, const std::string& label,
                   const std::string& axis_title) {
    double ymax = 0;
    for (double v : mc) ymax = std::max(ymax, v);
    for (double v : pred) ymax = std::max(ymax, v);
    ymax *= 1.1;
    if (!(ymax > 0)) ymax = 1;
    const wp::SvgScale Y{0, ymax, top + height, top};
    const std::vector<double> ty = wp::NiceTicks(0, ymax, 5);
    svg.GridY(Y, left, W - right, ty);
    svg.GridX(X, top, top + height, tt);
    std::vector<wp::SvgPoint> band, line;
    for (size_t k = 0; k < r.t.size(); ++k) {
      band.push_back({X(r.t[k]), Y(pred[k])});
      line.push_back({X(r.t[k]), Y(mc[k])});
    }
    band.push_back({X(r.t.back()), Y(0)});
    band.push_back({X(r.t.front()), Y(0)});
    svg.Polygon(band, wp::SvgStyle::Filled("#c6dbef"));
    svg.Polyline(line, wp::SvgStyle::Line("#d62728", 1.2));
    svg.Rect(left, top, W - right - left, height, wp::SvgStyle::Line("#888", 1));
    svg.LeftAxis(Y, left, ty, axis_title, 10);
    svg.Text(left + 8, top + 14, label, wp::SvgTextStyle(12));
  };
  panel(40, 190, r.rms_pos_t, r.pred_pos_t, "position error (" + units + ")", units);
  panel(270, 190, r.rms_head_t, r.pred_head_t, "heading error (deg)", "deg");
  const double bottom = svg.BottomAxis(X, 460, tt, "t (s)", 10);
  svg.Legend(left, bottom + 8,
             {{"Monte Carlo RMS error over the runs", wp::SvgLegendEntry::Kind::kLine,
               wp::SvgStyle::Line("#d62728", 1.2)},
              {"predicted 1-sigma (layout sigma)", wp::SvgLegendEntry::Kind::kBand,
               wp::SvgStyle::Filled("#c6dbef")}},
             11);
  return svg.Finish();
}

// ------------------------------------------------------------------ report

std::string SourceTable(const std::vector<SourceCase>& cases,
                        const std::vector<std::vector<SourceResult>>& results, bool full) {
  std::ostringstream md;
  md << "| source | maneuver | pos RMS (ft) | pos 95% (ft) | pos max (ft) | head RMS (deg) | "
        "head 95% (deg) | head max (deg) | worst point: t (s), pose, RMS pos / head | not ok |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (size_t c = 0; c < cases.size(); ++c) {
    for (const SourceResult& r : results[c]) {
      md << "| " << cases[c].name << " | " << r.maneuver << " | " << wp::FixedOrNa(r.rms_pos, 4)
         << " | " << wp::FixedOrNa(r.p95_pos, 4) << " | " << wp::FixedOrNa(r.max_pos, 4) << " | "
         << wp::FixedOrNa(r.rms_head_deg, 3) << " | " << wp::FixedOrNa(r.p95_head_deg, 3) << " | "
         << wp::FixedOrNa(r.max_head_deg, 3) << " | " << wp::FixedOrNa(r.worst_t, 1) << " s, ("
         << wp::FixedOrNa(r.worst_pose.x, 1) << ", " << wp::FixedOrNa(r.worst_pose.y, 1) << ", "
         << wp::FixedOrNa(wp::RadToDeg(r.worst_pose.heading_rad), 0) << "), "
         << wp::FixedOrNa(r.worst_rms_pos, 4) << " / " << wp::FixedOrNa(r.worst_rms_head_deg, 3)
         << " | " << PctFine(r.not_ok_fraction) << " |\n";
    }
  }
  (void)full;
  return md.str();
}

std::string CovarianceTable(const std::vector<SourceCase>& cases,
                            const std::vector<std::vector<SourceResult>>& results) {
  std::ostringstream md;
  md << "| source | maneuver | reading error RMS (ft) | MC/pred sd x | MC/pred sd y | "
        "MC/pred sd heading | NEES (3 = consistent) | efficiency | largest bias (ft) |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (size_t c = 0; c < cases.size(); ++c) {
    for (const SourceResult& r : results[c]) {
      md << "| " << cases[c].name << " | " << r.maneuver << " | "
         << wp::FixedOrNa(r.reading_error_sd, 4) << " | " << wp::FixedOrNa(r.mean_ratio_sd_x, 2)
         << " | " << wp::FixedOrNa(r.mean_ratio_sd_y, 2) << " | "
         << wp::FixedOrNa(r.mean_ratio_sd_h, 2) << " | " << wp::FixedOrNa(r.nees, 2) << " | "
         << (cases[c].efficiency_defined ? wp::FixedOrNa(r.efficiency, 2) : std::string("n/a"))
         << " | " << wp::FixedOrNa(r.max_bias_pos, 4) << " |\n";
    }
  }
  return md.str();
}

std::string FaultTable(const std::vector<FaultResult>& results, const std::string& units) {
  std::ostringstream md;
  md << "| fault | size | maneuver | runs | runs detected | faulty samples flagged | "
        "correctly isolated | healthy excluded | median delay (s) | max pos err ok/excluded (ft) "
        "| max head err ok/excluded (deg) | max pos err ok (ft) | max err / hpl | "
        "max head err / heading PL | trusted over 5 sigma |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "|\n";
  for (const FaultResult& r : results) {
    md << "| " << wp::FaultKindName(r.cell.kind) << " | " << FaultSizeText(r.cell, units) << " | "
       << r.maneuver << " | " << r.runs << " | " << Pct(r.run_detect) << " | "
       << Pct(r.sample_detect) << " | " << Pct(r.sample_isolate) << " | " << Pct(r.wrong_isolation)
       << " | " << wp::FixedOrNa(r.median_delay_s, 1) << " | "
       << wp::FixedOrNa(r.max_pos_trusted, 3) << " | " << wp::FixedOrNa(r.max_head_trusted_deg, 2)
       << " | " << wp::FixedOrNa(r.max_pos_ok, 3) << " | " << wp::FixedOrNa(r.max_pos_over_hpl, 3)
       << " | " << wp::FixedOrNa(r.max_head_over_pl, 3) << " | " << r.over_5_sigma << " of "
       << r.trusted << " |\n";
  }
  return md.str();
}

int Fail(const std::string& message) {
  std::cerr << "error_analysis_report: " << message << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "Monte Carlo error analysis of the nominal layout (docs/ERROR_ANALYSIS.md).\n"
      "  error_analysis_report --runs=1000            writes the report and figures\n"
      "  error_analysis_report --runs=50 --short      prints the tables only");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);
  if (argc > 1) return Fail(std::string("unexpected argument \"") + argv[1] + "\"");
  if (FLAGS_runs < 2 || FLAGS_runs > 1000000) return Fail("--runs must be in [2, 1e6]");
  if (FLAGS_estimator != "pose" && FLAGS_estimator != "gn") {
    return Fail("--estimator must be pose or gn");
  }
  const bool gn = FLAGS_estimator == "gn";
  const std::string source_dir = WIREPOSE_SOURCE_DIR;
  const std::string layout_path =
      FLAGS_layout.empty() ? source_dir + "/data/layouts/ic9254_nominal.json" : FLAGS_layout;
  wp::Layout layout;
  wp::Status s = wp::LoadLayout(layout_path, &layout);
  if (!s.ok()) return Fail(s.message());
  const std::string units = wp::LengthUnitName(layout.units);
  const int fault_runs = FLAGS_fault_runs > 0 ? FLAGS_fault_runs : std::max(20, FLAGS_runs / 10);

  const auto started = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  };

  std::vector<wp::Maneuver> maneuvers(2);
  wp::Maneuver::Reference("advance", &maneuvers[0]);
  wp::Maneuver::Reference("crosscut", &maneuvers[1]);

  const double layout_sigma_fraction_fs = layout.transducers[0].sigma / layout.transducers[0].range;
  const std::vector<SourceCase> cases = SourceCases(FLAGS_short, layout_sigma_fraction_fs);
  std::vector<std::vector<SourceResult>> results(cases.size());
  for (size_t c = 0; c < cases.size(); ++c) {
    for (size_t m = 0; m < maneuvers.size(); ++m) {
      results[c].push_back(RunSourceCase(layout, maneuvers[m], static_cast<int>(m), cases[c],
                                         static_cast<int>(c), FLAGS_runs, gn, FLAGS_seed));
      std::cerr << "error_analysis_report: " << cases[c].name << " / " << maneuvers[m].name()
                << ": " << FLAGS_runs << " runs, pos RMS "
                << wp::FixedOrNa(results[c].back().rms_pos, 4) << " ft ("
                << wp::FixedOrNa(elapsed(), 1) << " s)\n";
    }
  }
  const std::vector<FaultCell> cells = FaultCells(FLAGS_short);
  std::vector<FaultResult> fault_results;
  for (size_t k = 0; k < cells.size(); ++k) {
    for (size_t m = 0; m < maneuvers.size(); ++m) {
      fault_results.push_back(RunFaultCell(layout, maneuvers[m], static_cast<int>(m), cells[k],
                                           static_cast<int>(k), fault_runs, gn, FLAGS_seed));
      std::cerr << "error_analysis_report: fault " << wp::FaultKindName(cells[k].kind) << " "
                << cells[k].size << " / " << maneuvers[m].name() << " ("
                << wp::FixedOrNa(elapsed(), 1) << " s)\n";
    }
  }
  const double total_s = elapsed();
  const double cpu_s = static_cast<double>(std::clock()) / CLOCKS_PER_SEC;

  // The paper-model case (all together) for the figures.
  size_t paper = 0;
  for (size_t c = 0; c < cases.size(); ++c) {
    if (cases[c].name == "paper: all together") paper = c;
  }
  const std::string estimator_name =
      gn ? "a plain least-squares fit of all readings (RobustFit, no loss) (--estimator=gn; no fault "
           "detection)"
         : "wirepose::PoseEstimator with default options (estimator/pose_estimator.h), told "
           "each case's sampling model (unless the case says not compensated) and, for white "
           "noise, white_error_fraction 1";

  std::ostringstream tables;
  tables << "### Error by source (" << FLAGS_runs << " runs per row, 5 Hz, every sample)\n\n"
         << SourceTable(cases, results, !FLAGS_short) << "\n"
         << "### Covariance prediction against the Monte Carlo\n\n"
         << CovarianceTable(cases, results) << "\n"
         << "### Fault campaign (" << fault_runs << " runs per row, paper error model)\n\n"
         << FaultTable(fault_results, units) << "\n";

  if (FLAGS_short) {
    std::cout << "wirepose error analysis (short): layout " << layout.name
              << ", estimator: " << estimator_name << ", " << wp::FixedOrNa(total_s, 1) << " s\n\n"
              << tables.str();
    return 0;
  }

  const std::string figures_dir =
      FLAGS_figures.empty() ? source_dir + "/docs/figures" : FLAGS_figures;
  const std::string out_path =
      FLAGS_out.empty() ? source_dir + "/docs/ERROR_ANALYSIS.md" : FLAGS_out;
  std::error_code mkdir_error;
  std::filesystem::create_directories(figures_dir, mkdir_error);
  if (mkdir_error) return Fail(figures_dir + ": " + mkdir_error.message());
  wp::LayoutProblem mine;
  s = wp::LoadLayoutProblem(
      FLAGS_mine.empty() ? source_dir + "/data/layout_problems/ic9254_reference.json" : FLAGS_mine,
      &mine);
  if (!s.ok()) return Fail(s.message());
  if (mine.units != layout.units) return Fail("--mine: its units are not the layout's");
  for (size_t m = 0; m < maneuvers.size(); ++m) {
    const SourceResult& r = results[paper][m];
    const std::string name = maneuvers[m].name();
    s = wp::WriteFileAtomically(
        figures_dir + "/error_plan_" + name + ".svg",
        PlanSvg(layout, mine.free_space, r,
                "wirepose " + name + ": 2-sigma position ellipses, paper error model, " +
                    std::to_string(FLAGS_runs) + " runs",
                20.0));
    if (!s.ok()) return Fail(s.message());
    s = wp::WriteFileAtomically(
        figures_dir + "/error_time_" + name + ".svg",
        TimeSvg(r, units,
                "wirepose " + name + ": error against time, paper error model, " +
                    std::to_string(FLAGS_runs) + " runs"));
    if (!s.ok()) return Fail(s.message());
  }

  // Analytic figures quoted in the text, from the same parameters.
  const wp::Transducer& t1 = layout.transducers[0];
  const double slope = t1.calibration ? t1.calibration->slope_v_per_unit : 0.155;
  const wp::AdcErrorModel adc;
  const double lsb_units = adc.lsb_v() / slope;
  std::ostringstream md;
  md << "# Error analysis\n\n"
     << "Generated by `bench/error_analysis_report.cc`; do not edit by hand. Reproduce with\n\n"
     << "```\ncmake --build build --target error_analysis_report\n"
     << "build/bin/error_analysis_report --runs=" << FLAGS_runs << (gn ? " --estimator=gn" : "")
     << (FLAGS_seed != 20260101 ? " --seed=" + std::to_string(FLAGS_seed) : "") << "\n```\n\n"
     << "(" << wp::FixedOrNa(cpu_s, 0) << " s of CPU, " << wp::FixedOrNa(total_s, 0)
     << " s wall on the shared 2-core build machine; `--runs=50 --short` prints a short "
     << "version for scripts/demo.) Layout `" << layout.name << "` ("
     << layout_path.substr(layout_path.rfind('/') + 1)
     << "), maneuvers `advance` and `crosscut` of SCENARIO.md sampled at 5 Hz ("
     << results[0][0].samples << " and " << results[0][1].samples
     << " samples), estimator: " << estimator_name
     << ". Errors are of every pose the estimator reports `ok` or "
     << "`excluded` against the truth at the row time; heading in degrees. Source tree: "
     << (FLAGS_revision.empty() ? SourceRevision(source_dir) : FLAGS_revision) << ".\n\n"
     << "## The error model and its sources (simulator/sensor_model.h)\n\n"
     << "| source | model | parameter | size in length (" << units << ") | IC 9254 source |\n"
     << "| --- | --- | --- | --- | --- |\n"
     << "| transducer, typical | static non-linearity per transducer and run, zero at both "
        "ends: bound * (c1 sin(pi u) + c2 sin(2 pi u)) / (abs(c1) + abs(c2)), c ~ N(0,1) | +-0.05 "
        "pct FS | +-"
     << wp::FixedOrNa(5e-4 * t1.range, 4) << " | ERROR ANALYSIS, linear transducers (typical) |\n"
     << "| transducer, stated | the same | +-0.1 pct FS | +-" << wp::FixedOrNa(1e-3 * t1.range, 4)
     << " | the same (stated) |\n"
     << "| transducer, appendix | appendix A output curve (piecewise linear) through the "
        "transducer's appendix B line | residuals up to 0.35 in | up to 0.029 | appendices A, B |\n"
     << "| general calibration line | appendix A curves through the one general line of "
        "appendix B | residuals up to 1.7 in | up to 0.14 | appendix B |\n"
     << "| A/D accuracy | static offset + gain per channel, each within half the bound | "
        "+-0.035 pct FSR = +-3.5 mV | +-"
     << wp::FixedOrNa(3.5e-3 / slope, 4) << " | appendix C |\n"
     << "| A/D quantisation | 12 bits over 10 V, round to nearest | +-0.5 LSB, LSB = 2.44 mV | LSB "
        "= "
     << wp::FixedOrNa(lsb_units, 4) << ", sd " << wp::FixedOrNa(lsb_units / std::sqrt(12.0), 4)
     << " | appendix C |\n"
     << "| A/D noise | white Gaussian | 0.2 LSB RMS | " << wp::FixedOrNa(0.2 * lsb_units, 4)
     << " | appendix C |\n"
     << "| calibration line | volts <-> travel through the layout's `calibration` (appendix B "
        "lines of transducers 1-4 in the nominal layout) | | exact unless the appendix modes | "
        "appendix B |\n"
     << "| sampling | the readings of a row are of the machine `age` earlier: hold = age "
        "uniform in [0, 0.2 s), latency = 0.2 s | 5 Hz | <= 0.54 * 0.2 = 0.108 ft, 3.23 * 0.2 "
        "= 0.646 deg | SAMPLE RATE |\n\n"
     << "The paper's model (the simulator's default) is transducer typical + all A/D parts + "
        "sampling hold. Appendix A prints the third calibration step as 357 in; its ideal volts "
        "and the appendix B lines (a least-squares fit through 375 in reproduces the printed "
        "offsets and slopes of transducers 1-4) show it is 375 in, which the simulator uses.\n\n"
     << "### The sample-rate figure explained\n\n"
     << "The paper computes a pose about every 0.2 s (5 Hz on the 8051) from readings taken at "
        "one instant and uses it until the next one, so the pose in use is older than the "
        "machine by up to one period. At the Joy 16CM's limits that is 0.54 ft/s * 0.2 s = "
        "0.108 ft and 3.23 deg/s * 0.2 s = 0.646 deg: the paper's \"0.1 ft and 0.6 deg\". It is "
        "a bound at full speed, not an RMS. The reference maneuvers reach the speed limit only "
        "at their midpoint (the smoothstep's peak rate is 1.5 times its mean): the advance "
        "peaks at 0.54 ft/s with no turn; the crosscut is speed-limited (73.07 s), so its peak "
        "turn rate is 1.5 * 90 / 73.07 = "
     << wp::FixedOrNa(1.5 * 90.0 / maneuvers[1].duration(), 2)
     << " deg/s and its sampling heading error "
     << "at most " << wp::FixedOrNa(0.2 * 1.5 * 90.0 / maneuvers[1].duration(), 2)
     << " deg, below the paper's 0.6 deg, which needs the full 3.23 deg/s. With the hold "
        "model the age is uniform, so at the peak the RMS is 0.108 / sqrt(3) = 0.062 ft.\n\n"
     << tables.str()
     << "Column notes. *pos* is the horizontal distance between the estimated and the true "
        "origin, *head* the absolute heading error. *worst point*: the sample of the maneuver "
        "with the largest RMS position error over the runs, its true pose (x, y, heading) and "
        "its RMS errors. *not ok*: fraction of fault-free samples not reported `ok` (false "
        "alarms and exclusions). *MC/pred sd*: the Monte Carlo standard deviation (second "
        "moment about the truth, so bias counts) over the predicted one (PoseCovariance with "
        "the layout sigma "
     << wp::FixedOrNa(t1.sigma, 4) << " " << units
     << "), averaged over the "
        "samples: 1 = the covariance is right, < 1 = it is pessimistic. *NEES*: mean of "
        "e^T P^-1 e with the covariance the estimator reported (3 = consistent). *efficiency*: "
        "trace of the least-squares bound computed with the reading errors actually simulated "
        "at that sample (their RMS per transducer over the runs, as if independent) over the "
        "trace of the Monte Carlo covariance (1 = efficient). Fault campaign: each run is a 30 "
        "s window at a random place of the maneuver with the fault from 10 s on, on T1..T4 in "
        "turn; *flagged*: the pose is not `ok`, or the faulty transducer is among the excluded; "
        "*correctly isolated*: status `excluded` with exactly the faulty id; *healthy "
        "excluded*: a healthy transducer was left out; *max pos err ok/excluded*: the largest "
        "error of any pose reported `ok` or `excluded` while the fault was present; *max err / "
        "hpl*, *max head err / heading PL*: over the same poses, the largest error over the "
        "protection level the estimator reported with it (the integrity promise holds below 1); "
        "*trusted over 5 sigma*: those poses more than 5 of their own sigmas off in x, y or "
        "heading; the false-alarm rate on fault-free runs is the *not ok* column above.\n\n"
     << "## Figures\n\n"
     << "![advance plan](figures/error_plan_advance.svg)\n\n"
     << "![crosscut plan](figures/error_plan_crosscut.svg)\n\n"
     << "![advance error against time](figures/error_time_advance.svg)\n\n"
     << "![crosscut error against time](figures/error_time_crosscut.svg)\n\n";
  md << "## Beside the paper\n\n";
  {
    const SourceResult& a = results[paper][0];
    const SourceResult& c = results[paper][1];
    md << "- Overall, paper \"of the order of 0.25 ft and 3 deg\"; measured with the paper's "
          "model: advance RMS "
       << wp::FixedOrNa(a.rms_pos, 3) << " ft / " << wp::FixedOrNa(a.rms_head_deg, 2)
       << " deg (95%: " << wp::FixedOrNa(a.p95_pos, 3) << " ft / "
       << wp::FixedOrNa(a.p95_head_deg, 2) << " deg, max " << wp::FixedOrNa(a.max_pos, 3)
       << " ft / " << wp::FixedOrNa(a.max_head_deg, 2) << " deg); crosscut RMS "
       << wp::FixedOrNa(c.rms_pos, 3) << " ft / " << wp::FixedOrNa(c.rms_head_deg, 2)
       << " deg (95%: " << wp::FixedOrNa(c.p95_pos, 3) << " ft / "
       << wp::FixedOrNa(c.p95_head_deg, 2) << " deg, max " << wp::FixedOrNa(c.max_pos, 3)
       << " ft / " << wp::FixedOrNa(c.max_head_deg, 2) << " deg).\n";
  }
  for (size_t c = 0; c < cases.size(); ++c) {
    if (cases[c].name != "sampling latency 5 Hz" && cases[c].name != "sampling hold 5 Hz") continue;
    md << "- Sampling, paper 0.1 ft / 0.6 deg at 0.54 ft/s and 3.23 deg/s; measured ("
       << cases[c].name << "): max " << wp::FixedOrNa(results[c][0].max_pos, 4)
       << " ft on the advance, " << wp::FixedOrNa(results[c][1].max_pos, 4) << " ft / "
       << wp::FixedOrNa(results[c][1].max_head_deg, 3) << " deg on the crosscut (RMS "
       << wp::FixedOrNa(results[c][0].rms_pos, 4) << " / "
       << wp::FixedOrNa(results[c][1].rms_pos, 4) << " ft).\n";
  }
  md << "\n";
  // Hand-written discussion below the marker survives regeneration.
  const std::string marker = "<!-- hand-written below: kept when the report is regenerated -->";
  std::string previous, kept;
  if (wp::ReadFileToString(out_path, &previous).ok()) {
    const size_t at = previous.find(marker);
    if (at != std::string::npos) kept = previous.substr(at);
  }
  md << (kept.empty() ? marker + "\n" : kept);
  s = wp::WriteFileAtomically(out_path, md.str());
  if (!s.ok()) return Fail(s.message());
  std::cerr << "error_analysis_report: wrote " << out_path << " and 4 figures in " << figures_dir
            << " (" << wp::FixedOrNa(total_s, 1) << " s)\n";
  return 0;
}
