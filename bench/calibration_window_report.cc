// calibration_window_report: does a mine calibrated in part of its workspace
// report honest sigmas everywhere else? (issue 11, docs/CALIBRATION.md)
//
//   build/bin/calibration_window_report [--seeds=20] [--window_ft=10] [--errors=white|paper]
//       [--unsurveyed]
//
// For each seed: the surveyed layout is the nominal one (SCENARIO.md) with
// survey priors (anchors and attachments xyz_sigma, zero_length_sigma); the
// installation's true numbers are drawn from those priors; the machine drives
// the advance (10 -> 50 ft) and the crosscut (SCENARIO.md) with that true
// layout (simulator/simulator.h). The calibration (--solve=auto, truth of
// the rows as surveyed poses) sees only the rows of the advance whose true x
// is within the first --window_ft of it; the estimator (PoseEstimator,
// default options for the error model) runs the whole crosscut with the
// calibrated layout. Over every trusted sample (ok / excluded) of every seed:
// the RMS of the normalised errors (error / sigma) in x, y, heading, the
// samples beyond 5 sigma and beyond the protection levels, as the estimator
// reports them (the calibration's covariance included,
// estimator/calibration_uncertainty.h) and without the calibration's share
// for comparison. With --unsurveyed the rest of the advance joins the
// calibration as unsurveyed rows (their readings, each pose solved:
// GeometricCalibrationOptions::unsurveyed). Seeds are fixed: the same command
// gives the same numbers.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "calibration/geometric_calibration.h"
#include "common/text_format.h"
#include "estimator/calibration_uncertainty.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "simulator/maneuver.h"
#include "simulator/simulator.h"

DEFINE_int32(seeds, 20, "surveys (true layouts and noise) to run");
DEFINE_double(window_ft, 10.0, "the calibration rows: the first this many ft of the advance");
DEFINE_string(errors, "white",
              "white: Gaussian noise 0.03 pct FS per reading (the consistency test of "
              "docs/CALIBRATION.md); paper: the IC 9254 error budget, with the estimator told "
              "the 5 Hz hold");
DEFINE_double(anchor_sigma_ft, 0.05, "survey prior of every anchor coordinate (ft)");
DEFINE_double(attachment_sigma_ft, 0.05, "survey prior of every attachment coordinate (ft)");
DEFINE_double(zero_length_sigma_ft, 0.05, "survey prior of every zero length (ft)");
DEFINE_uint64(seed, 20261215, "base seed");
DEFINE_bool(unsurveyed, false,
            "the advance's rows beyond the window join the calibration as unsurveyed rows");
DEFINE_bool(estimate_with_truth, false,
            "diagnosis: estimate with the true layout (the calibration only reports)");

namespace wp = wirepose;

namespace {

struct Accumulator {
  double sx = 0, sy = 0, sh = 0, position_sq = 0, heading_sq = 0;
  int n = 0, beyond5 = 0, beyond_hpl = 0, beyond_hdg = 0;
  void Add(const Eigen::Vector3d& e, const Eigen::Matrix3d& P, double hpl, double hdg_pl) {
    const double zx = e[0] / std::sqrt(P(0, 0)), zy = e[1] / std::sqrt(P(1, 1)),
                 zh = e[2] / std::sqrt(P(2, 2));
    sx += zx * zx;
    sy += zy * zy;
    sh += zh * zh;
    position_sq += e.head<2>().squaredNorm();
    heading_sq += e[2] * e[2];
    ++n;
    if (std::fabs(zx) > 5 || std::fabs(zy) > 5 || std::fabs(zh) > 5) ++beyond5;
    if (std::hypot(e[0], e[1]) > hpl) ++beyond_hpl;
    if (std::fabs(e[2]) > hdg_pl) ++beyond_hdg;
  }
  std::string Row(const char* name) const {
    char line[256];
    std::snprintf(line, sizeof(line), "| %s | %d | %.2f | %.2f | %.2f | %.2f | %d | %d |\n", name,
                  n, std::sqrt(sx / n), std::sqrt(sy / n), std::sqrt(sh / n), 100.0 * beyond5 / n,
                  beyond_hpl, beyond_hdg);
    return line;
  }
};

wp::Layout Surveyed() {
  wp::Layout l;
  wp::Status s =
      wp::LoadLayout(std::string(WIREPOSE_SOURCE_DIR) + "/data/layouts/ic9254_nominal.json", &l);
  CHECK(s.ok()) << s.message();
  for (wp::Anchor& a : l.anchors) a.xyz_sigma = Eigen::Vector3d::Constant(FLAGS_anchor_sigma_ft);
  for (wp::Attachment& a : l.attachments)
    a.xyz_sigma = Eigen::Vector3d::Constant(FLAGS_attachment_sigma_ft);
  for (wp::Transducer& t : l.transducers) t.zero_length_sigma = FLAGS_zero_length_sigma_ft;
  return l;
}

wp::SensorErrorModel ErrorModel() {
  if (FLAGS_errors == "paper") return wp::SensorErrorModel::Paper();
  wp::SensorErrorModel m = wp::SensorErrorModel::None();
  m.transducer.noise_fraction_fs = 3e-4;
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage("calibrate in a window of the advance, estimate the whole crosscut");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  if (FLAGS_errors != "white" && FLAGS_errors != "paper") {
    std::fprintf(stderr, "calibration_window_report: --errors=white|paper\n");
    return 1;
  }
  const wp::Layout surveyed = Surveyed();
  const wp::SensorErrorModel model = ErrorModel();
  wp::Maneuver advance, crosscut;
  CHECK(wp::Maneuver::Reference("advance", &advance));
  CHECK(wp::Maneuver::Reference("crosscut", &crosscut));
  wp::PoseEstimatorOptions eo;
  if (FLAGS_errors == "paper") {
    eo.reading_delay_s = 0.1;  // the 5 Hz hold (docs/ESTIMATOR.md)
    eo.reading_time_jitter_s = 0.0577;
  }
  // white_error_fraction stays 0 (the default): even with white reading
  // noise, a calibration's error is static.
  Accumulator reported, with_cal;
  std::map<std::string, int> chosen, statuses;
  int outside = 0, refused = 0, trusted_total = 0, samples_total = 0;
  std::mt19937_64 rng(FLAGS_seed);
  std::normal_distribution<double> n01(0, 1);
  for (int seed = 0; seed < FLAGS_seeds; ++seed) {
    wp::Layout truth = surveyed;
    for (wp::Anchor& a : truth.anchors)
      for (int k = 0; k < 3; ++k) a.xyz_local[k] += (*a.xyz_sigma)[k] * n01(rng);
    for (wp::Attachment& a : truth.attachments)
      for (int k = 0; k < 3; ++k) a.xyz_machine[k] += (*a.xyz_sigma)[k] * n01(rng);
    for (wp::Transducer& t : truth.transducers) t.zero_length += *t.zero_length_sigma * n01(rng);
    // The calibration rows: the advance while the machine is in the window.
    wp::SimulationOptions so;
    so.errors = model;
    so.seed = FLAGS_seed + 2 * seed + 1;
    wp::SimulationResult run;
    CHECK(wp::Simulate(truth, wp::Trajectory::FromManeuver(advance), advance.SampleTimes(5.0), so,
                       &run)
              .ok());
    wp::ReadingsLog log, beyond;
    wp::TruthLog truth_log;
    log.source = "advance";
    beyond.source = "advance beyond the window";
    truth_log.source = "advance truth";
    const double x0 = run.samples.front().truth.x;
    for (const wp::SimulatedSample& s : run.samples) {
      if (s.truth.x > x0 + FLAGS_window_ft) {
        beyond.t.push_back(s.t);
        beyond.readings.push_back(s.readings);
        continue;
      }
      log.t.push_back(s.t);
      log.readings.push_back(s.readings);
      truth_log.t.push_back(s.t);
      truth_log.poses.push_back(s.truth);
    }
    wp::GeometricCalibrationOptions co;
    co.solve_auto = true;
    if (FLAGS_unsurveyed) co.unsurveyed = &beyond;
    // The 5 Hz hold: a row stamped t holds readings taken 0.1 s earlier on
    // average (the estimator is told the same, reading_delay_s).
    wp::Layout initial = surveyed;
    if (FLAGS_errors == "paper") initial.time_offset_s = -0.1;
    const wp::GeometricCalibrationResult cal = wp::CalibrateGeometry(initial, log, &truth_log, co);
    if (!cal.status.ok()) {
      ++refused;
      LOG(INFO) << "seed " << seed << ": calibration refused: " << cal.status.message();
      continue;
    }
    for (const wp::CandidateScore& c : cal.candidates)
      if (c.chosen) ++chosen[c.solve];
    // The whole crosscut with the calibrated layout.
    so.seed = FLAGS_seed + 2 * seed + 2;
    CHECK(wp::Simulate(truth, wp::Trajectory::FromManeuver(crosscut), crosscut.SampleTimes(5.0), so,
                       &run)
              .ok());
    wp::PoseEstimator estimator(FLAGS_estimate_with_truth ? truth : cal.layout, eo);
    for (const wp::SimulatedSample& s : run.samples) {
      ++samples_total;
      const wp::PoseReport& r = estimator.Update(s.t, s.readings);
      ++statuses[wp::PoseStatusName(r.status)];
      if (r.status != wp::PoseStatus::kOk && r.status != wp::PoseStatus::kExcluded) continue;
      ++trusted_total;
      const Eigen::Vector3d e(r.pose.x - s.truth.x, r.pose.y - s.truth.y,
                              wp::WrapAngle(r.pose.heading_rad - s.truth.heading_rad));
      // The estimator reports the calibration's share in its covariance and
      // levels (calibration_uncertainty.h); without it for comparison.
      const Eigen::Matrix3d& P_cal = r.calibration_covariance;
      const wp::CalibrationProtectionTerms pl =
          wp::CalibrationProtection(P_cal, r.num_used, eo.integrity_risk);
      with_cal.Add(e, r.covariance, r.hpl, r.heading_pl_rad);
      reported.Add(e, r.covariance - P_cal, r.hpl - pl.position, r.heading_pl_rad - pl.heading_rad);
      outside += r.outside_calibration_region;
    }
  }
  std::printf(
      "calibration_window_report --seeds=%d --window_ft=%g --errors=%s%s (priors: anchors %g, "
      "attachments %g, zero lengths %g ft)\n\n",
      FLAGS_seeds, FLAGS_window_ft, FLAGS_errors.c_str(), FLAGS_unsurveyed ? " --unsurveyed" : "",
      FLAGS_anchor_sigma_ft, FLAGS_attachment_sigma_ft, FLAGS_zero_length_sigma_ft);
  std::printf(
      "| covariance | trusted samples | e/sigma RMS x | y | heading | beyond 5 sigma pct | "
      "beyond HPL | beyond heading PL |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  std::printf("%s", reported.Row("without the calibration's share").c_str());
  std::printf("%s", with_cal.Row("as reported (the calibration's share included)").c_str());
  std::printf(
      "\n%d of %d crosscut samples trusted, %d outside the calibration region; calibrations "
      "refused: %d of %d; lists chosen:",
      trusted_total, samples_total, outside, refused, FLAGS_seeds);
  for (const auto& [list, count] : chosen) std::printf(" %s x%d", list.c_str(), count);
  std::printf("; crosscut statuses:");
  for (const auto& [status, count] : statuses) std::printf(" %s %d", status.c_str(), count);
  std::printf("\ntrusted samples' error RMS: position %.4f ft, heading %.4f deg\n",
              std::sqrt(with_cal.position_sq / std::max(with_cal.n, 1)),
              wp::RadToDeg(std::sqrt(with_cal.heading_sq / std::max(with_cal.n, 1))));
  return 0;
}
