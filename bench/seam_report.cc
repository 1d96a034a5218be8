// seam_report: the estimator on a seam that is not flat (issue 12;
// docs/SEAM.md, summarised in docs/ERROR_ANALYSIS.md).
//
// The IC 9254 reference maneuvers at 5 Hz on floors of the seam model
// (simulator/seam.h: the machine rests on the least-squares plane under its
// 34 ft x 11 ft footprint), for the nominal 4-cable layout (ft), the 5- and
// 6-cable layouts (in) and the ten-cable one with attachments at two heights
// (ft), data/layouts/ic9254_{nominal,five_in,six_in,ten_3d}.json:
//   - readings: the 3-D cable model at the true full pose plus white Gaussian
//     noise of each transducer's sigma (the estimator told the errors are
//     white, so NEES is meaningful), or the paper's error model through the
//     simulator (static errors and the 5 Hz hold, the estimator told the hold);
//   - the estimator: wirepose::PoseEstimator, default options, either planar
//     (the layout as shipped: no inclinometer) or with an inclinometer
//     (sigma 0.1 deg, SCENARIO.md; the simulator's inclinometer model, no lag,
//     no offset) whose readings it is given.
// Per configuration, over every row of every run: the trusted rows (ok /
// excluded), RMS and largest position error of the trusted rows, the largest
// reported 2-sigma position bound (2 sqrt of the largest eigenvalue of the xy
// covariance), RMS heading error, the mean NEES (x, y, heading with the
// reported covariance; 3 when consistent) with its Monte Carlo standard error
// over runs, the trusted rows more than 5 sigma off in x, y or heading (the
// test suite's rule) and beyond the HPL, and the rows not ok (what the
// estimator noticed); the same with the rolls' phase drawn per run (the floor
// prior's consistency over floors, not one floor). Then the full pose from the cables alone
// (options.full_pose_from_cables) on the ten-cable 3-D layout and the 5- and
// 6-cable ones: RMS error over the Cramer-Rao bound per state, the 6-D NEES,
// protection-level misses, availability, and the delay to exclude a 10-sigma
// jump on each cable, both also under the paper's error model (ten_3d, the
// estimator told it as the planar rows are); the six-state undetected-error bound along the
// maneuvers fault-free (ten_3d and its eight-cable subset), and slow faults
// (ramps on each cable of ten_3d) with the rows trusted beyond 5 sigma or a
// level.
//
//   build/bin/seam_report                  # writes docs/SEAM.md
//   build/bin/seam_report --runs=4 --out=-  # a quick look
//   build/bin/seam_report --full_pose_only --out=/tmp/full.md  # the full-pose sections only
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/full_pose_fit.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "simulator/maneuver.h"
#include "simulator/seam.h"
#include "simulator/simulator.h"

DEFINE_int32(runs, 20, "seeds per maneuver, layout, seam, estimator and error model");
DEFINE_string(out, "", "markdown report (default docs/SEAM.md; - for stdout)");
DEFINE_string(revision, "", "source revision written into the report");
DEFINE_bool(full_pose_only, false,
            "only the full-pose sections (the planar and inclinometer tables left out)");
DEFINE_bool(survey_only, false, "only the surveyed start height's table");
DEFINE_int32(slow_runs, 10, "seeds per cable, rate, maneuver and floor of the slow-fault table");

namespace wp = wirepose;

namespace {

struct SeamCase {
  std::string name;
  wp::SeamOptions options;  // lengths in ft (converted per layout)
};

std::vector<SeamCase> Seams() {
  std::vector<SeamCase> seams;
  seams.push_back({"flat", {}});
  wp::SeamOptions o;
  o.kind = wp::SeamKind::kRolls;
  o.roll_slope_deg = 5.0;
  o.roll_direction_deg = 0.0;
  o.wavelengths = {50.0};
  seams.push_back({"rolls 5 deg, 50 ft, along the entry", o});
  o.roll_direction_deg = 90.0;
  seams.push_back({"rolls 5 deg, 50 ft, across the entry", o});
  wp::SeamOptions g;
  g.kind = wp::SeamKind::kGradient;
  g.slope_deg = 5.0;
  g.direction_deg = 0.0;
  seams.push_back({"gradient 5 deg, falling along +x", g});
  g.direction_deg = 90.0;
  seams.push_back({"gradient 5 deg, falling towards +y", g});
  wp::SeamOptions b;
  b.kind = wp::SeamKind::kGradientRolls;
  b.slope_deg = 3.0;
  b.direction_deg = 45.0;
  b.roll_slope_deg = 5.0;
  b.roll_direction_deg = 30.0;
  b.wavelengths = {35.0, 50.0};
  seams.push_back({"gradient 3 deg at 45 deg + rolls 5 deg, 35 and 50 ft", b});
  return seams;
}

wp::SeamOptions InUnits(wp::SeamOptions o, wp::LengthUnit units) {
  const double k = 0.3048 / wp::MetersPerUnit(units);
  for (double& w : o.wavelengths) w *= k;
  return o;
}

struct Stats {
  long rows = 0, trusted = 0, not_ok = 0, beyond_5sigma = 0, beyond_hpl = 0;
  double sum_e2 = 0, max_e = 0, max_bound = 0, sum_h2 = 0;
  double sum_z2 = 0, sum_zvar = 0;  // height error^2 and reported variance (trusted rows)
  std::vector<double> run_nees;     // mean NEES of each run
  double max_attitude_deg = 0;      // largest true |roll| or |pitch|
  // The trusted rows beyond 5 sigma (the first few), to replay and explain.
  std::vector<std::string> worst;
};

std::string Num(double v, int digits = 3) { return wp::Significant(v, digits); }

// Mean of the runs' values and its Monte Carlo standard error.
void MeanAndStandardError(const std::vector<double>& runs, double* mean, double* se) {
  double m = 0, sd = 0;
  const double k = static_cast<double>(runs.size());
  for (double v : runs) m += v / k;
  for (double v : runs) sd += (v - m) * (v - m) / std::max(1.0, k - 1);
  *mean = m;
  *se = std::sqrt(sd / std::max(1.0, k));
}

double Rms(double sum, long n) { return n > 0 ? std::sqrt(sum / n) : NAN; }

struct Config {
  std::string layout_name;
  wp::Layout layout;
  bool inclinometer = false;
  bool paper = false;
  double inclinometer_lag_s = 0.0;  // the simulated sensor's first-order lag
  // No inclinometer, the seam's attitude carried instead
  // (PoseEstimatorOptions::level_seam_attitude_sigma_deg; 0: the flat seam).
  double level_seam_sigma_deg = 0.0;
  // The machine's start height surveyed with this 1-sigma (ft; 0: not
  // surveyed): the estimator told the first sample's true height plus an
  // error drawn with this sigma (PoseEstimatorOptions::surveyed_start_height_m).
  double survey_sigma_ft = 0.0;
};

// The simulated readings of one run of a configuration (a maneuver on a
// seam, one seed): the paper's error model (static errors, the 5 Hz hold) or
// the exact 3-D readings (to which Run adds white noise).
wp::SimulationResult SimulateConfig(const Config& c, const wp::SeamOptions& seam,
                                    const std::string& maneuver_name, int seed) {
  wp::Maneuver m;
  wp::Maneuver::Reference(maneuver_name, &m);
  const wp::Maneuver mu = m.InUnits(c.layout.units);
  wp::SimulationOptions so;
  so.errors = c.paper ? wp::SensorErrorModel::Paper() : wp::SensorErrorModel::None();
  if (!c.paper) so.errors.sampling = wp::SamplingError::kNone;
  so.seed = static_cast<uint64_t>(seed);
  so.seam = InUnits(seam, c.layout.units);
  so.inclinometer.enabled = c.inclinometer;
  so.inclinometer.sigma_deg = 0.1;
  so.inclinometer.lag_s = c.inclinometer_lag_s;
  wp::SimulationResult run;
  const wp::Trajectory trajectory = wp::Trajectory::FromManeuver(mu);
  wp::Status s = wp::Simulate(c.layout, trajectory, trajectory.SampleTimes(5.0), so, &run);
  CHECK(s.ok()) << s.ToString();
  return run;
}

// `eo` told the configuration's error model: white_error_fraction 0 for the
// paper's (its budget is static), 1 for white noise, and the simulated hold
// (reading delay and sampling jitter).
wp::PoseEstimatorOptions ErrorModelOptions(const Config& c, const wp::SimulationResult& run,
                                           wp::PoseEstimatorOptions eo) {
  eo.white_error_fraction = c.paper ? 0.0 : 1.0;
  eo.level_seam_attitude_sigma_deg = c.level_seam_sigma_deg;
  eo.reading_delay_s = run.reading_delay_s;
  eo.reading_time_jitter_s = run.reading_time_jitter_s;
  return eo;
}

// One run: a maneuver on a seam, one seed.
void Run(const Config& c, const wp::SeamOptions& seam, const std::string& maneuver_name, int seed,
         Stats* st) {
  const wp::SimulationResult run = SimulateConfig(c, seam, maneuver_name, seed);
  wp::Layout layout = c.layout;
  if (c.inclinometer) layout.inclinometer = wp::Inclinometer{0.1, 0.0, 0.0};
  wp::PoseEstimatorOptions eo = ErrorModelOptions(c, run, wp::PoseEstimatorOptions());
  if (c.survey_sigma_ft > 0 && !run.samples.empty()) {
    std::mt19937_64 survey_rng(104729ULL * static_cast<uint64_t>(seed) + 11);
    const double sigma_m = c.survey_sigma_ft * 0.3048;
    eo.surveyed_start_height_m = run.samples.front().truth3.z * wp::MetersPerUnit(layout.units) +
                                 sigma_m * std::normal_distribution<double>(0.0, 1.0)(survey_rng);
    eo.surveyed_start_height_sigma_m = sigma_m;
  }
  wp::PoseEstimator estimator(layout, eo);
  CHECK(estimator.status().ok()) << estimator.status().ToString();
  std::mt19937_64 rng(1000003ULL * static_cast<uint64_t>(seed) + 17);
  std::normal_distribution<double> g(0.0, 1.0);
  double nees_sum = 0;
  long nees_n = 0;
  for (const wp::SimulatedSample& smp : run.samples) {
    Eigen::VectorXd r = smp.readings;
    if (!c.paper)
      for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(rng);
    wp::AttitudeReading a;
    if (c.inclinometer) {
      a.roll_deg = smp.roll_reading_deg;
      a.pitch_deg = smp.pitch_reading_deg;
    }
    const wp::PoseReport& rep = estimator.Update(smp.t, r, a);
    ++st->rows;
    st->max_attitude_deg =
        std::max({st->max_attitude_deg, std::abs(wp::RadToDeg(smp.truth3.roll_rad)),
                  std::abs(wp::RadToDeg(smp.truth3.pitch_rad))});
    if (rep.status != wp::PoseStatus::kOk) ++st->not_ok;
    if (rep.status != wp::PoseStatus::kOk && rep.status != wp::PoseStatus::kExcluded) continue;
    ++st->trusted;
    const Eigen::Vector3d e(rep.pose.x - smp.truth.x, rep.pose.y - smp.truth.y,
                            wp::WrapAngle(rep.pose.heading_rad - smp.truth.heading_rad));
    const double pos = e.head<2>().norm();
    st->sum_e2 += pos * pos;
    st->max_e = std::max(st->max_e, pos);
    st->sum_h2 += e[2] * e[2];
    st->sum_z2 += std::pow(rep.full_pose.z - smp.truth3.z, 2);
    st->sum_zvar += rep.full_covariance(2, 2);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(rep.covariance.topLeftCorner<2, 2>());
    st->max_bound = std::max(st->max_bound, 2.0 * std::sqrt(std::max(0.0, es.eigenvalues()[1])));
    const Eigen::Vector3d sd = rep.covariance.diagonal().cwiseSqrt();
    if ((e.cwiseAbs().array() > 5.0 * sd.array()).any()) {
      ++st->beyond_5sigma;
      if (st->worst.size() < 3) {
        const Eigen::Vector3d z = e.cwiseQuotient(sd);
        std::ostringstream w;
        w << maneuver_name << " seed " << seed << " t " << Num(smp.t) << " "
          << wp::PoseStatusName(rep.status) << ": e/sigma " << Num(z[0], 2) << ", " << Num(z[1], 2)
          << ", " << Num(z[2], 2) << "; true roll " << Num(wp::RadToDeg(smp.truth3.roll_rad), 2)
          << " pitch " << Num(wp::RadToDeg(smp.truth3.pitch_rad), 2) << " deg, z "
          << Num(rep.full_pose.z - smp.truth3.z, 2) << " off (sigma "
          << Num(std::sqrt(rep.full_covariance(2, 2)), 2) << ")"
          << (rep.message.empty() ? std::string() : "; " + rep.message);
        st->worst.push_back(w.str());
      }
    }
    if (pos > rep.hpl) ++st->beyond_hpl;
    const double nees = e.dot(rep.covariance.ldlt().solve(e));
    if (std::isfinite(nees)) {
      nees_sum += nees;
      ++nees_n;
    }
  }
  if (nees_n > 0) st->run_nees.push_back(nees_sum / nees_n);
}

// --- The full pose from the cables (options.full_pose_from_cables) ---

struct FullStats {
  long rows = 0, trusted = 0, not_ok = 0, beyond_5sigma = 0, beyond_hpl = 0, beyond_hdg_pl = 0;
  Eigen::Matrix<double, 6, 1> sum_e2 = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> sum_crb = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<double> run_nees;  // mean 6-D NEES of each run
  double max_attitude_deg = 0;
  std::string first_invalid;  // the first invalid row's message
};

// The readings of one run of a maneuver on a seam: the 3-D cable model at
// the true full pose plus white noise of each transducer's sigma.
wp::SimulationResult SimulateWhite(const wp::Layout& layout, const wp::SeamOptions& seam,
                                   const std::string& maneuver_name, int seed) {
  wp::Maneuver m;
  wp::Maneuver::Reference(maneuver_name, &m);
  const wp::Maneuver mu = m.InUnits(layout.units);
  wp::SimulationOptions so;
  so.errors = wp::SensorErrorModel::None();
  so.errors.sampling = wp::SamplingError::kNone;
  so.seed = static_cast<uint64_t>(seed);
  so.seam = InUnits(seam, layout.units);
  wp::SimulationResult run;
  const wp::Trajectory trajectory = wp::Trajectory::FromManeuver(mu);
  const wp::Status s = wp::Simulate(layout, trajectory, trajectory.SampleTimes(5.0), so, &run);
  CHECK(s.ok()) << s.ToString();
  std::mt19937_64 rng(1000003ULL * static_cast<uint64_t>(seed) + 17);
  std::normal_distribution<double> g(0.0, 1.0);
  for (wp::SimulatedSample& smp : run.samples)
    for (int i = 0; i < smp.readings.size(); ++i)
      smp.readings[i] += layout.transducers[i].sigma * g(rng);
  return run;
}

wp::PoseEstimatorOptions FullPoseOptions() {
  wp::PoseEstimatorOptions eo;
  eo.full_pose_from_cables = true;
  eo.white_error_fraction = 1.0;
  return eo;
}

// The full pose's readings of one run: white noise, or (paper) the paper's
// error model through the simulator, exactly as Run's paper configuration.
wp::SimulationResult SimulateFull(const wp::Layout& layout, const wp::SeamOptions& seam,
                                  const std::string& maneuver_name, int seed, bool paper) {
  return paper ? SimulateConfig(Config{"", layout, false, true}, seam, maneuver_name, seed)
               : SimulateWhite(layout, seam, maneuver_name, seed);
}

// The full pose's options for a run of SimulateFull: (paper) told the error
// model's whiteness and hold.
wp::PoseEstimatorOptions FullPoseOptionsFor(const wp::Layout& layout,
                                            const wp::SimulationResult& run, bool paper) {
  return paper ? ErrorModelOptions(Config{"", layout, false, true}, run, FullPoseOptions())
               : FullPoseOptions();
}

Eigen::Matrix<double, 6, 1> FullError(const wp::PoseReport& rep, const wp::Pose3& truth) {
  Eigen::Matrix<double, 6, 1> e = rep.full_pose.ToVector() - truth.ToVector();
  e[wp::kPoseHeading] = wp::WrapAngle(e[wp::kPoseHeading]);
  return e;
}

// One run of the full pose: white reading noise, or (paper) the paper's
// error model through the simulator with the estimator told it, exactly as
// Run's paper configuration.
void RunFull(const wp::Layout& layout, const wp::SeamOptions& seam,
             const std::string& maneuver_name, int seed, bool paper, FullStats* st) {
  const wp::SimulationResult run = SimulateFull(layout, seam, maneuver_name, seed, paper);
  wp::PoseEstimator estimator(layout, FullPoseOptionsFor(layout, run, paper));
  CHECK(estimator.status().ok()) << estimator.status().ToString();
  double nees_sum = 0;
  long nees_n = 0;
  std::vector<uint8_t> used(layout.num_transducers());
  for (const wp::SimulatedSample& smp : run.samples) {
    const wp::PoseReport& rep = estimator.Update(smp.t, smp.readings);
    ++st->rows;
    st->max_attitude_deg =
        std::max({st->max_attitude_deg, std::abs(wp::RadToDeg(smp.truth3.roll_rad)),
                  std::abs(wp::RadToDeg(smp.truth3.pitch_rad))});
    if (rep.status != wp::PoseStatus::kOk) ++st->not_ok;
    if (rep.status == wp::PoseStatus::kInvalid && st->first_invalid.empty())
      st->first_invalid = rep.message;
    if (rep.status != wp::PoseStatus::kOk && rep.status != wp::PoseStatus::kExcluded) continue;
    ++st->trusted;
    const Eigen::Matrix<double, 6, 1> e = FullError(rep, smp.truth3);
    // The Cramer-Rao bound of the cables this row used, at the true pose.
    for (int i = 0; i < layout.num_transducers(); ++i) used[i] = rep.transducers[i].used;
    wp::Matrix6d crb;
    if (wp::FullPoseIdentifiable(layout, wp::FullPoseInformation(layout, smp.truth3, used),
                                 wp::FullPoseFitOptions(), &crb, nullptr)) {
      st->sum_crb += crb.diagonal();
    }
    st->sum_e2 += e.cwiseAbs2();
    const Eigen::Matrix<double, 6, 1> sd = rep.full_covariance.diagonal().cwiseSqrt();
    if ((e.cwiseAbs().array() > 5.0 * sd.array()).any()) ++st->beyond_5sigma;
    if (e.head<2>().norm() > rep.hpl) ++st->beyond_hpl;
    if (std::abs(e[wp::kPoseHeading]) > rep.heading_pl_rad) ++st->beyond_hdg_pl;
    const double nees = e.dot(rep.full_covariance.ldlt().solve(e));
    if (std::isfinite(nees)) {
      nees_sum += nees;
      ++nees_n;
    }
  }
  if (nees_n > 0) st->run_nees.push_back(nees_sum / nees_n);
}

std::string FullRow(const std::string& seam, const std::string& layout_name, const FullStats& st) {
  double nees_mean = 0, nees_se = 0;
  MeanAndStandardError(st.run_nees, &nees_mean, &nees_se);
  std::ostringstream o;
  o << "| " << seam << " | " << layout_name << " | " << Num(st.max_attitude_deg, 2) << " | "
    << Num(100.0 * st.trusted / std::max(1L, st.rows), 4) << " |";
  for (int j = 0; j < 6; ++j) {
    o << " "
      << (st.trusted > 0 && st.sum_crb[j] > 0 ? Num(std::sqrt(st.sum_e2[j] / st.sum_crb[j]))
                                              : std::string("-"))
      << " |";
  }
  if (st.trusted > 0) {
    o << " " << Num(nees_mean) << " +/- " << Num(nees_se, 2) << " | " << st.beyond_5sigma << " ("
      << Num(100.0 * st.beyond_5sigma / std::max(1L, st.trusted), 2) << " pct) | " << st.beyond_hpl
      << " | " << st.beyond_hdg_pl << " |";
  } else {
    o << " - | - | - | - |";
  }
  o << " " << Num(100.0 * st.not_ok / std::max(1L, st.rows), 3) << " | "
    << (st.first_invalid.empty() ? std::string("") : "`" + st.first_invalid + "`") << " |\n";
  return o.str();
}

// A jump of 10 sigma on one cable from 30 s into the advance (to its end):
// samples from the jump until the cable is out of the fit; whether a healthy
// cable was excluded instead; trusted rows after the jump beyond 5 sigma.
struct JumpStats {
  int runs = 0, at[3] = {0, 0, 0}, later = 0, never = 0, wrong = 0, beyond_5sigma = 0;
  int beyond_pl = 0;  // trusted rows after the jump beyond the HPL or the heading PL
  int max_delay = 0;
};

// paper: the readings and the estimator as in RunFull's paper runs.
void RunJump(const wp::Layout& layout, const wp::SeamOptions& seam, int cable, int seed, bool paper,
             JumpStats* st) {
  wp::SimulationResult run = SimulateFull(layout, seam, "advance", seed, paper);
  wp::PoseEstimator estimator(layout, FullPoseOptionsFor(layout, run, paper));
  constexpr double kJumpT = 30.0;
  int delay = -1, k = 0;
  bool wrong = false;
  for (wp::SimulatedSample& smp : run.samples) {
    const bool after = smp.t >= kJumpT - 1e-9;
    if (after) smp.readings[cable] += 10.0 * layout.transducers[cable].sigma;
    const wp::PoseReport& rep = estimator.Update(smp.t, smp.readings);
    if (!after) continue;
    if (delay < 0 && !rep.transducers[cable].used) delay = k;
    for (int i = 0; i < layout.num_transducers(); ++i)
      if (i != cable && rep.transducers[i].reason == "isolated") wrong = true;
    if (rep.status == wp::PoseStatus::kOk || rep.status == wp::PoseStatus::kExcluded) {
      const Eigen::Matrix<double, 6, 1> e = FullError(rep, smp.truth3);
      const Eigen::Matrix<double, 6, 1> sd = rep.full_covariance.diagonal().cwiseSqrt();
      if ((e.cwiseAbs().array() > 5.0 * sd.array()).any()) ++st->beyond_5sigma;
      if (std::hypot(e[0], e[1]) > rep.hpl || std::abs(e[5]) > rep.heading_pl_rad) ++st->beyond_pl;
    }
    ++k;
  }
  ++st->runs;
  if (delay < 0) {
    ++st->never;
  } else if (delay < 3) {
    ++st->at[delay];
  } else {
    ++st->later;
  }
  st->max_delay = std::max(st->max_delay, delay);
  st->wrong += wrong;
}

// --- Weak geometry and slow faults in the full pose ---

// The undetected-error bound of the fit at `pose` over the cables `used`,
// recomputed here from its definition (docs/ESTIMATOR.md step 5b: worst
// cable i and state k of |(P a_i)_k| sqrt(chi2_thr / r_i) / sqrt(P_kk)) with
// the 3-D cable model's Jacobian by central differences, as an independent
// check of the reported value; *worst = the cable attaining it.
double BoundAt(const wp::Layout& layout, const wp::Pose3& pose, const std::vector<uint8_t>& used,
               double chi2_thr, int* worst) {
  const int n = layout.num_transducers();
  Eigen::MatrixXd A(n, 6);
  const Eigen::Matrix<double, 6, 1> x0 = pose.ToVector();
  for (int k = 0; k < 6; ++k) {
    const double h = 1e-6;
    Eigen::Matrix<double, 6, 1> lo = x0, hi = x0;
    lo[k] -= h;
    hi[k] += h;
    Eigen::VectorXd rl, rh;
    wp::PredictReadings3(layout, wp::Pose3::FromVector(lo), &rl);
    wp::PredictReadings3(layout, wp::Pose3::FromVector(hi), &rh);
    for (int i = 0; i < n; ++i) A(i, k) = (rh[i] - rl[i]) / (2 * h) / layout.transducers[i].sigma;
  }
  wp::Matrix6d I = wp::Matrix6d::Zero();
  for (int i = 0; i < n; ++i)
    if (used[i]) I += A.row(i).transpose() * A.row(i);
  const wp::Matrix6d P = I.ldlt().solve(wp::Matrix6d::Identity());
  double bound = 0;
  *worst = -1;
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    const Eigen::Matrix<double, 6, 1> a = A.row(i).transpose(), Pa = P * a;
    const double r = 1.0 - a.dot(Pa);
    for (int k = 0; k < 6; ++k) {
      const double b = r > 1e-12 ? std::abs(Pa[k]) * std::sqrt(chi2_thr / (P(k, k) * r)) : INFINITY;
      if (b > bound) {
        bound = b;
        *worst = i;
      }
    }
  }
  return bound;
}

// The bound the estimator reports on each fault-free row with a fit.
struct BoundStats {
  std::vector<double> values;                               // finite bounds
  long rows = 0, with_bound = 0, infinite = 0, beyond = 0;  // beyond: > the release bound
  double max = 0, max_check = 0;                            // max_check: BoundAt's at the max
  std::string max_at;
  std::vector<std::string> beyond_at;  // the first few rows beyond
};

std::string Where(const std::string& maneuver, int seed, const wp::SimulatedSample& smp) {
  std::ostringstream w;
  w << maneuver << " seed " << seed << " t " << Num(smp.t) << " s at (" << Num(smp.truth3.x) << ", "
    << Num(smp.truth3.y) << ", hdg " << Num(wp::RadToDeg(smp.truth3.heading_rad)) << ")";
  return w.str();
}

void RunBound(const wp::Layout& layout, const wp::SeamOptions& seam,
              const std::string& maneuver_name, int seed, BoundStats* st) {
  const wp::SimulationResult run = SimulateWhite(layout, seam, maneuver_name, seed);
  const wp::PoseEstimatorOptions eo = FullPoseOptions();
  wp::PoseEstimator estimator(layout, eo);
  std::vector<uint8_t> used(layout.num_transducers());
  for (const wp::SimulatedSample& smp : run.samples) {
    const wp::PoseReport& rep = estimator.Update(smp.t, smp.readings);
    ++st->rows;
    const double b = rep.undetected_error_sigmas;
    if (std::isnan(b)) continue;
    ++st->with_bound;
    if (std::isinf(b)) {
      ++st->infinite;
    } else {
      st->values.push_back(b);
    }
    if (!(b <= eo.alarm_release_max_undetected_sigmas)) {
      ++st->beyond;
      if (st->beyond_at.size() < 3)
        st->beyond_at.push_back(Where(maneuver_name, seed, smp) + ": " + Num(b) + " sigma, " +
                                wp::PoseStatusName(rep.status));
    }
    if (std::isfinite(b) && b > st->max) {
      for (int i = 0; i < layout.num_transducers(); ++i) used[i] = rep.transducers[i].used;
      int worst = -1;
      st->max = b;
      st->max_check = BoundAt(layout, rep.full_pose, used, rep.chi2_threshold, &worst);
      st->max_at = Where(maneuver_name, seed, smp) + ", " +
                   (worst >= 0 ? layout.transducers[worst].id : std::string("-"));
    }
  }
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// A slow fault from a random onset (10-40 s) to the run's end: rate ft/s
// (layout units per s) on one cable. After the onset: trusted rows, those
// more than 5 sigma off in any state or beyond the HPL / heading PL, rows
// with the bound beyond the release bound; whether a healthy cable was
// isolated; whether the faulty one was out at the end.
struct SlowStats {
  int runs = 0, wrong_runs = 0, out_runs = 0, beyond_runs = 0;
  long rows_after = 0, trusted_after = 0, beyond_5sigma = 0, beyond_hpl = 0, beyond_hdg_pl = 0;
  long weak_rows = 0;
  // Of the rows beyond 5 sigma: the faulty cable still in the fit; the bound
  // beyond the release bound; after a healthy cable was isolated.
  long beyond_fault_in = 0, beyond_weak = 0, beyond_after_wrong = 0;
  double worst_ratio = 0;          // largest position error / HPL or heading error / PL (trusted)
  std::vector<double> hpl;         // the HPL of the trusted rows after the onset
  std::vector<std::string> cases;  // the first few runs with a row beyond a level
};

// `eo`: the full pose's options (told the error model's whiteness and hold).
void RunSlow(const wp::Layout& layout, const wp::SimulationResult& clean,
             const std::string& maneuver_name, int seed, int cable, double rate,
             const wp::PoseEstimatorOptions& eo, SlowStats* st) {
  std::mt19937_64 rng(7919ULL * static_cast<uint64_t>(seed) + 31ULL * cable + 5);
  const double onset = std::uniform_real_distribution<double>(10.0, 40.0)(rng);
  wp::PoseEstimator estimator(layout, eo);
  bool wrong = false, out = false, beyond = false;
  for (const wp::SimulatedSample& smp : clean.samples) {
    Eigen::VectorXd r = smp.readings;
    const bool after = smp.t >= onset;
    if (after) r[cable] += rate * (smp.t - onset);
    const wp::PoseReport& rep = estimator.Update(smp.t, r);
    if (!after) continue;
    ++st->rows_after;
    for (int i = 0; i < layout.num_transducers(); ++i)
      if (i != cable && rep.transducers[i].reason == "isolated") wrong = true;
    out = !rep.transducers[cable].used;
    if (!(rep.undetected_error_sigmas <= eo.alarm_release_max_undetected_sigmas) &&
        !std::isnan(rep.undetected_error_sigmas))
      ++st->weak_rows;
    if (rep.status != wp::PoseStatus::kOk && rep.status != wp::PoseStatus::kExcluded) continue;
    ++st->trusted_after;
    const Eigen::Matrix<double, 6, 1> e = FullError(rep, smp.truth3);
    const Eigen::Matrix<double, 6, 1> sd = rep.full_covariance.diagonal().cwiseSqrt();
    if ((e.cwiseAbs().array() > 5.0 * sd.array()).any()) {
      ++st->beyond_5sigma;
      st->beyond_fault_in += rep.transducers[cable].used;
      st->beyond_weak += !(rep.undetected_error_sigmas <= eo.alarm_release_max_undetected_sigmas);
      st->beyond_after_wrong += wrong;
    }
    const double ratio = std::max(std::hypot(e[0], e[1]) / rep.hpl,
                                  std::abs(e[wp::kPoseHeading]) / rep.heading_pl_rad);
    st->worst_ratio = std::max(st->worst_ratio, ratio);
    st->hpl.push_back(rep.hpl);
    const bool b_hpl = std::hypot(e[0], e[1]) > rep.hpl;
    const bool b_hdg = std::abs(e[wp::kPoseHeading]) > rep.heading_pl_rad;
    st->beyond_hpl += b_hpl;
    st->beyond_hdg_pl += b_hdg;
    if ((b_hpl || b_hdg) && !beyond && st->cases.size() < 3) {
      std::ostringstream w;
      w << layout.transducers[cable].id << " " << Num(rate) << "/s from " << Num(onset) << " s, "
        << Where(maneuver_name, seed, smp) << " " << wp::PoseStatusName(rep.status) << ": error "
        << Num(std::hypot(e[0], e[1])) << " (HPL " << Num(rep.hpl) << "), hdg "
        << Num(wp::RadToDeg(std::abs(e[wp::kPoseHeading]))) << " deg (PL "
        << Num(wp::RadToDeg(rep.heading_pl_rad)) << "), bound " << Num(rep.undetected_error_sigmas);
      st->cases.push_back(w.str());
    }
    beyond = beyond || b_hpl || b_hdg;
  }
  ++st->runs;
  st->wrong_runs += wrong;
  st->out_runs += out;
  st->beyond_runs += beyond;
}

// The ten-cable layout without T7 and T8 (A5-M4, A6-M3): the eight-cable
// version docs/ESTIMATOR.md names (the nominal four plus A3-M4, A4-M3, A3-M2,
// A4-M1; not shipped).
wp::Layout EightOfTen(const wp::Layout& ten) {
  wp::Layout l = ten;
  l.name = ten.name + "-without-T7-T8";
  l.transducers.clear();
  for (const wp::Transducer& t : ten.transducers)
    if (t.id != "T7" && t.id != "T8") l.transducers.push_back(t);
  return l;
}

// The statistics' cells of a table row: trusted pct, RMS, max, 2σ max, hdg
// RMS, z RMS (σ), NEES, >5σ, >HPL, not ok pct.
std::vector<std::string> Cells(const Config& c, const Stats& st, double unit_to_ft) {
  double nees_mean = 0, nees_se = 0;
  MeanAndStandardError(st.run_nees, &nees_mean, &nees_se);
  return {Num(100.0 * st.trusted / std::max(1L, st.rows), 4),
          Num(Rms(st.sum_e2, st.trusted) * unit_to_ft),
          Num(st.max_e * unit_to_ft),
          Num(st.max_bound * unit_to_ft),
          Num(wp::RadToDeg(Rms(st.sum_h2, st.trusted))),
          c.inclinometer || c.level_seam_sigma_deg > 0
              ? Num(Rms(st.sum_z2, st.trusted) * unit_to_ft, 2) + " (" +
                    Num(Rms(st.sum_zvar, st.trusted) * unit_to_ft, 2) + ")"
              : std::string("-"),
          Num(nees_mean) + " +/- " + Num(nees_se, 2),
          std::to_string(st.beyond_5sigma) + " (" +
              Num(100.0 * st.beyond_5sigma / std::max(1L, st.trusted), 2) + " pct)",
          std::to_string(st.beyond_hpl),
          Num(100.0 * st.not_ok / std::max(1L, st.rows), 3)};
}

std::string Row(const std::string& seam, const Config& c, const Stats& st, double unit_to_ft) {
  std::ostringstream o;
  o << "| " << seam << " | " << c.layout_name << " | "
    << (c.inclinometer && c.survey_sigma_ft > 0
            ? "inclinometer, start surveyed " + Num(c.survey_sigma_ft) + " ft"
        : c.inclinometer             ? std::string("inclinometer")
        : c.level_seam_sigma_deg > 0 ? "planar, seam " + Num(c.level_seam_sigma_deg) + " deg"
                                     : std::string("planar"))
    << " | " << Num(st.max_attitude_deg, 2);
  for (const std::string& cell : Cells(c, st, unit_to_ft)) o << " | " << cell;
  o << " |\n";
  return o.str();
}

// The rolls whose phase each run draws ("random phase" in the name).
std::vector<SeamCase> RandomPhaseSeams() {
  std::vector<SeamCase> seams;
  for (double wavelength : {35.0, 50.0})
    for (double direction : {0.0, 90.0}) {
      wp::SeamOptions o;
      o.kind = wp::SeamKind::kRolls;
      o.roll_slope_deg = 5.0;
      o.roll_direction_deg = direction;
      o.wavelengths = {wavelength};
      seams.push_back({"rolls 5 deg, " + Num(wavelength) + " ft, " +
                           (direction == 0 ? "along" : "across") + " the entry, random phase",
                       o});
    }
  return seams;
}

// Both maneuvers, FLAGS_runs seeds each; a random-phase seam draws its phase
// per seed (the same draws for every configuration).
Stats RunAll(const Config& c, const SeamCase& seam) {
  Stats st;
  const bool random_phase = seam.name.find("random phase") != std::string::npos;
  for (const char* m : {"advance", "crosscut"})
    for (int seed = 1; seed <= FLAGS_runs; ++seed) {
      wp::SeamOptions o = seam.options;
      if (random_phase) {
        std::mt19937_64 draw(7919ULL * static_cast<uint64_t>(seed) + 3);
        o.phases_deg = {std::uniform_real_distribution<double>(0.0, 360.0)(draw)};
      }
      Run(c, o, m, seed, &st);
    }
  return st;
}

// The start height surveyed: every floor, fixed and random phase.
void SurveyTable(const std::vector<std::pair<std::string, wp::Layout>>& layouts,
                 const std::vector<SeamCase>& seams, std::ostringstream* md) {
  constexpr double kSurveySigmaFt = 0.1;
  *md << "## The start height surveyed\n\n"
      << "The machine frame origin's height above the anchors' foot surveyed at the first "
         "sample, 1-sigma "
      << Num(kSurveySigmaFt)
      << " ft (a tape or level to about an inch; the estimator told the true height plus an "
         "error drawn with that sigma per run, PoseEstimatorOptions::surveyed_start_height_m): "
         "the floor model starts from it and carries the footprint centre's height "
         "(docs/ESTIMATOR.md, \"Seam\"). The layouts with their 0.1 deg inclinometer, white "
         "reading noise, "
      << FLAGS_runs
      << " seeds per maneuver, every floor of the first table and the random-phase rolls "
         "(phases drawn as in the table above). Columns as in the first table.\n\n"
      << "| seam | layout | estimator | att | trusted pct | RMS | max | 2σ max | hdg RMS | "
         "z RMS (σ) | NEES | >5σ | >HPL | not ok pct |\n"
      << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  std::vector<SeamCase> all = seams;
  for (const SeamCase& r : RandomPhaseSeams()) all.push_back(r);
  for (int paper = 0; paper < 2; ++paper) {
    if (paper)
      *md << "\n### The start height surveyed, the paper's error model\n\n"
          << "As above, the readings through the paper's error model (static errors, the 5 Hz "
             "hold; the estimator told it, as in \"The paper's error model\"), the floors of "
             "the first table.\n\n"
          << "| seam | layout | estimator | att | trusted pct | RMS | max | 2σ max | hdg RMS | "
             "z RMS (σ) | NEES | >5σ | >HPL | not ok pct |\n"
          << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
             "--- |\n";
    for (const SeamCase& seam : paper ? seams : all) {
      for (size_t li = 0; li < 3; ++li) {  // not ten_3d: it sees the height every sample
        const auto& [name, layout] = layouts[li];
        Config c{name, layout, true, paper == 1};
        c.survey_sigma_ft = kSurveySigmaFt;
        *md << Row(seam.name, c, RunAll(c, seam), wp::MetersPerUnit(layout.units) / 0.3048);
      }
    }
  }
  *md << "\n";
}

// Writes the report (FLAGS_out; - for stdout); the exit code.
int Write(std::ostringstream& md, std::chrono::steady_clock::time_point start,
          const std::string& root) {
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  md << "Run time " << Num(secs, 3) << " s.\n";
  const std::string out = FLAGS_out.empty() ? root + "/docs/SEAM.md" : FLAGS_out;
  if (out == "-") {
    std::cout << md.str();
    return 0;
  }
  const wp::Status s = wp::WriteFileAtomically(out, md.str());
  if (!s.ok()) {
    std::cerr << s.ToString() << "\n";
    return 1;
  }
  std::cerr << "wrote " << out << " (" << Num(secs, 3) << " s)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage("the estimator on a seam that is not flat: writes docs/SEAM.md");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  google::InitGoogleLogging(argv[0]);
  const auto start = std::chrono::steady_clock::now();
  const std::string root = WIREPOSE_SOURCE_DIR;
  std::vector<std::pair<std::string, wp::Layout>> layouts;
  for (const std::string name : {"nominal", "five_in", "six_in", "ten_3d"}) {
    wp::Layout l;
    const wp::Status s = wp::LoadLayout(root + "/data/layouts/ic9254_" + name + ".json", &l);
    CHECK(s.ok()) << s.ToString();
    layouts.push_back({name, l});
  }
  const std::vector<SeamCase> seams = Seams();
  const bool planar_tables = !FLAGS_full_pose_only && !FLAGS_survey_only;
  std::vector<std::string> worst;  // "table row: case" of trusted rows beyond 5 sigma
  std::ostringstream md;
  md << "# The seam: the estimator when the floor is not flat\n\n"
     << "Generated by `build/bin/seam_report";
  if (FLAGS_runs != 20) md << " --runs=" << FLAGS_runs;
  md << "` (bench/seam_report.cc";
  if (!FLAGS_revision.empty()) md << ", revision " << FLAGS_revision;
  md << "); do not edit by hand. Lengths in ft (the inch layouts converted), angles in deg.\n\n"
     << "Both reference maneuvers at 5 Hz, " << FLAGS_runs
     << " seeds each, on each floor of the seam model (simulator/seam.h, docs/SIMULATOR.md); the "
        "machine's roll and pitch are those of the least-squares plane under its 34 x 11 ft "
        "footprint, which bridges short rolls (column `att`: the largest true |roll| or |pitch| "
        "met). `planar`: the layout as shipped, the estimator's flat-seam model; "
        "`inclinometer`: the layout with an inclinometer of 0.1 deg (SCENARIO.md) whose readings "
        "the estimator uses (docs/ESTIMATOR.md, \"Seam\"). Columns: trusted = rows ok or "
        "excluded (pct of all rows); RMS, max = position error of the trusted rows; 2σ max = the "
        "largest reported 2-sigma position bound; hdg RMS = heading error; z RMS (σ) = the "
        "height's RMS error and, in brackets, the RMS of its reported sigma (the inclinometer "
        "rows: the floor model's height, docs/ESTIMATOR.md \"Seam\"); NEES = mean of "
        "(x, y, heading) errors in the reported covariance (3 when consistent) +/- its Monte "
        "Carlo standard error over runs; >5σ = trusted rows more than 5 sigma off in x, y or "
        "heading; >HPL = trusted rows beyond the protection level; not ok = rows the estimator "
        "did not report ok (pct).\n\n";
  for (int paper = 0; paper < (planar_tables ? 2 : 0); ++paper) {
    md << (paper ? "## The paper's error model (static errors, 5 Hz hold)\n\n"
                 : "## White reading noise (each transducer's sigma)\n\n");
    md << "| seam | layout | estimator | att | trusted pct | RMS | max | 2σ max | hdg RMS | "
          "z RMS (σ) | NEES | >5σ | >HPL | not ok pct |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const SeamCase& seam : seams) {
      for (const auto& [name, layout] : layouts) {
        for (int inc = 0; inc < 2; ++inc) {
          Config c{name, layout, inc == 1, paper == 1};
          const Stats st = RunAll(c, seam);
          md << Row(seam.name, c, st, wp::MetersPerUnit(layout.units) / 0.3048);
          for (const std::string& w : st.worst)
            worst.push_back(seam.name + ", " + name + ", " + (inc ? "inclinometer" : "planar") +
                            (paper ? ", paper model" : "") + ": " + w);
        }
      }
    }
    md << "\n";
  }
  if (planar_tables)
    md << "## Trusted rows beyond 5 sigma with an inclinometer (the first three of each row)\n\n";
  int listed = 0;
  for (const std::string& w : worst)
    if (w.find("inclinometer") != std::string::npos) {
      md << "- " << w << "\n";
      ++listed;
    }
  if (listed == 0 && planar_tables) md << "None.\n\n";
  if (listed > 0) md << "\n";
  // The planar model carrying the seam's attitude instead of detecting it.
  if (planar_tables) {
    md << "## No inclinometer, the seam's attitude carried (level_seam_attitude_sigma_deg 2.5)\n\n"
       << "The layouts as shipped (no inclinometer), white reading noise, " << FLAGS_runs
       << " seeds per maneuver, the estimator told that the machine, taken as level, may be "
          "tilted by 2.5 deg (1-sigma; IC 9254's 5 deg as a 2-sigma bound): the attitude and "
          "the floor model's height are carried in the covariance and the protection levels "
          "(docs/ESTIMATOR.md, \"Seam\"), where the cables see the height it is refined by "
          "them, and the attitude hypothesis is off. The alternative, for what the cables "
          "cannot see of a tilt, to the `planar` rows above. Columns as in the first table.\n\n"
       << "| seam | layout | estimator | att | trusted pct | RMS | max | 2σ max | hdg RMS | "
          "z RMS (σ) | NEES | >5σ | >HPL | not ok pct |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const SeamCase& seam : seams) {
      for (const auto& [name, layout] : layouts) {
        if (name == "ten_3d") continue;
        Config c{name, layout, false, false};
        c.level_seam_sigma_deg = 2.5;
        md << Row(seam.name, c, RunAll(c, seam), wp::MetersPerUnit(layout.units) / 0.3048);
      }
    }
    md << "\n";
  }
  // The inclinometer's lag, which the estimator does not model.
  if (planar_tables) {
    md << "## The inclinometer's lag (not modelled by the estimator)\n\n"
       << "The nominal layout with its 0.1 deg inclinometer as above (white reading noise, "
       << FLAGS_runs
       << " seeds per maneuver), the simulated sensor reading the attitude through a first-order "
          "lag of time constant `lag` (docs/SIMULATOR.md, `--inclinometer_lag_s`; its noise "
          "through the same lag, stationary sd 0.1 deg); the estimator takes each reading as the "
          "attitude now. Columns as in the first table.\n\n"
       << "| seam | lag s | trusted pct | RMS | max | hdg RMS | z RMS (σ) | NEES | >5σ | >HPL | "
          "not ok pct |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (int si : {1, 2, 3}) {
      for (double lag : {0.0, 0.5, 1.0, 2.0}) {
        Config c{"nominal", layouts[0].second, true, false, lag};
        const Stats st = RunAll(c, seams[si]);
        const std::vector<std::string> cells =
            Cells(c, st, wp::MetersPerUnit(c.layout.units) / 0.3048);
        md << "| " << seams[si].name << " | " << Num(lag, 2);
        for (size_t k = 0; k < cells.size(); ++k)
          if (k != 3) md << " | " << cells[k];  // not the 2-sigma bound
        md << " |\n";
      }
    }
    md << "\n";
  }
  // The floor drawn per run: rolls of random phase.
  if (planar_tables) {
    md << "## Rolls of random phase (the floor drawn per run)\n\n"
       << "The tables above meet one floor per row: the rolls start at phase 0 at the anchors' "
          "foot. The floor model's height prior (docs/ESTIMATOR.md, \"Seam\") is a statement "
          "about any floor of IC 9254's seam, so its consistency is a figure over floors: here "
          "each run draws the rolls' phase uniformly (seed by seed, the same draws for every "
          "layout), the layouts with their 0.1 deg inclinometer, white reading noise, "
       << FLAGS_runs
       << " seeds per maneuver. bench/floor_carry.py computes the floor model's height error "
          "on such floors without the estimator. Columns as in the first table.\n\n"
       << "| seam | layout | estimator | att | trusted pct | RMS | max | 2σ max | hdg RMS | "
          "z RMS (σ) | NEES | >5σ | >HPL | not ok pct |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const SeamCase& seam : RandomPhaseSeams()) {
      for (size_t li = 0; li < 3; ++li) {  // not ten_3d: it sees the height every sample
        const auto& [name, layout] = layouts[li];
        Config c{name, layout, true, false};
        md << Row(seam.name, c, RunAll(c, seam), wp::MetersPerUnit(layout.units) / 0.3048);
      }
    }
    md << "\n";
  }
  if (!FLAGS_full_pose_only) SurveyTable(layouts, seams, &md);
  if (FLAGS_survey_only) return Write(md, start, root);
  // The full pose from the cables alone (no inclinometer).
  std::vector<std::pair<std::string, wp::Layout>> full_layouts;
  for (const std::string name : {"ten_3d", "five_in", "six_in"}) {
    wp::Layout l;
    const wp::Status s = wp::LoadLayout(root + "/data/layouts/ic9254_" + name + ".json", &l);
    CHECK(s.ok()) << s.ToString();
    full_layouts.push_back({name, l});
  }
  md << "## The full pose from the cables alone (no inclinometer)\n\n"
     << "`full_pose_from_cables` (docs/ESTIMATOR.md, \"Full pose from the cables\"), default "
        "options otherwise, white reading noise of each transducer's sigma, both maneuvers, "
     << FLAGS_runs
     << " seeds each. Layouts: data/layouts/ic9254_ten_3d.json (ten cables, attachments at two "
        "heights) and the 5- and 6-cable layouts. Columns: trusted = rows ok or excluded (pct, "
        "the availability); x ... hdg = RMS error / Cramer-Rao bound per state over the trusted "
        "rows (sqrt of the mean squared error over the mean CRB variance, the CRB from the 6 x 6 "
        "information of the cables each row used at its true pose, same noise: 1 is efficient); "
        "NEES = mean of the 6-D errors in the reported 6 x 6 covariance (6 when consistent) +/- "
        "its Monte Carlo standard error over runs; >5σ = trusted rows more than 5 sigma off in "
        "any state; >HPL, >hdg PL = trusted rows beyond the horizontal and heading protection "
        "levels; not ok pct; the first refusal's message.\n\n"
     << "| seam | layout | att | trusted pct | x | y | z | roll | pitch | hdg | NEES | >5σ | >HPL "
        "| >hdg PL | not ok pct | first invalid |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
        "--- | --- |\n";
  for (const SeamCase& seam : seams) {
    for (const auto& [name, layout] : full_layouts) {
      FullStats st;
      for (const char* m : {"advance", "crosscut"})
        for (int seed = 1; seed <= FLAGS_runs; ++seed)
          RunFull(layout, seam.options, m, seed, false, &st);
      md << FullRow(seam.name, name, st);
    }
  }
  md << "\n### The full pose from the cables alone under the paper's error model\n\n"
     << "ten_3d as above, the readings through the simulator's paper error model (static errors "
        "and the 5 Hz hold, SensorErrorModel::Paper()) and the estimator told it "
        "(white_error_fraction 0, the hold's reading delay and sampling jitter), exactly as the "
        "planar rows of \"The paper's error model\" above; both maneuvers, "
     << FLAGS_runs
     << " seeds each (the 5- and 6-cable layouts are refused by their geometry whatever the "
        "errors). Columns as in the table above, but x ... hdg are the RMS error over the "
        "white-noise Cramer-Rao bound of the same cables at the same true pose (each "
        "transducer's sigma): the static errors are not white, so this ratio is not 1 by "
        "construction; it says how far the paper's errors move the full pose compared with "
        "white noise of the same sigma. The integrity figures are NEES (6 when the reported "
        "covariance covers the error), >5σ, >HPL and >hdg PL.\n\n"
     << "| seam | layout | att | trusted pct | x | y | z | roll | pitch | hdg | NEES | >5σ | >HPL "
        "| >hdg PL | not ok pct | first invalid |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
        "--- | --- |\n";
  for (const SeamCase& seam : seams) {
    FullStats st;
    for (const char* m : {"advance", "crosscut"})
      for (int seed = 1; seed <= FLAGS_runs; ++seed)
        RunFull(full_layouts[0].second, seam.options, m, seed, true, &st);
    md << FullRow(seam.name, full_layouts[0].first, st);
  }
  md << "\nA jump of 10 sigma on one cable under the paper's error model: as in the next "
        "table (the advance on the rolls along the entry and the gradient along +x, "
     << FLAGS_runs
     << " seeds per cable, the step from t = 30 s), the readings and the estimator as above; per "
        "seam, summed over the ten cables. Columns as in the next table.\n\n"
     << "| seam | runs | 0 | 1 | 2 | later | never | max delay | wrong | >5σ | >PL |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (int si : {1, 3}) {
    JumpStats js;
    const wp::Layout& ten = full_layouts[0].second;
    for (int cable = 0; cable < ten.num_transducers(); ++cable)
      for (int seed = 1; seed <= FLAGS_runs; ++seed)
        RunJump(ten, seams[si].options, cable, seed, true, &js);
    md << "| " << seams[si].name << " | " << js.runs << " | " << js.at[0] << " | " << js.at[1]
       << " | " << js.at[2] << " | " << js.later << " | " << js.never << " | " << js.max_delay
       << " | " << js.wrong << " | " << js.beyond_5sigma << " | " << js.beyond_pl << " |\n";
  }
  md << "\n### A jump of 10 sigma on one cable (ten_3d, full pose)\n\n"
     << "The advance on the 5 deg rolls along the entry and on the 5 deg gradient along +x, "
     << FLAGS_runs
     << " seeds per cable: a 10-sigma step on the cable from t = 30 s to the end. Columns: "
        "samples from the step until the cable is out of the fit (0: the step's own sample), "
        "later or never; wrong = runs in which a healthy cable was isolated after the step; "
        ">5σ = trusted rows after the step more than 5 sigma off in any state; >PL = trusted rows "
        "after the step beyond the HPL or the heading PL.\n\n"
     << "| seam | cable | runs | 0 | 1 | 2 | later | never | max delay | wrong | >5σ | >PL |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  const wp::Layout& ten = full_layouts[0].second;
  for (int si : {1, 3}) {
    for (int cable = 0; cable < ten.num_transducers(); ++cable) {
      JumpStats js;
      for (int seed = 1; seed <= FLAGS_runs; ++seed)
        RunJump(ten, seams[si].options, cable, seed, false, &js);
      md << "| " << seams[si].name << " | " << ten.transducers[cable].id << " | " << js.runs
         << " | " << js.at[0] << " | " << js.at[1] << " | " << js.at[2] << " | " << js.later
         << " | " << js.never << " | " << js.max_delay << " | " << js.wrong << " | "
         << js.beyond_5sigma << " | " << js.beyond_pl << " |\n";
    }
  }
  md << "\n";
  // The undetected-error bound along the maneuvers, fault-free.
  const double release = FullPoseOptions().alarm_release_max_undetected_sigmas;
  std::vector<std::pair<std::string, wp::Layout>> bound_layouts = {
      {"ten_3d", ten}, {"ten_3d without T7, T8", EightOfTen(ten)}};
  md << "### The undetected-error bound along the maneuvers (full pose, fault-free)\n\n"
     << "`undetected_error_sigmas` as reported on every row with a fit (six states: worst cable "
        "and state of how far a fault just under the chi-square threshold moves the fit, in its "
        "sigmas), both maneuvers, "
     << FLAGS_runs
     << " seeds each, white noise. Where it exceeds alarm_release_max_undetected_sigmas ("
     << Num(release)
     << ") the planar path has its weak-geometry passage guard (docs/ESTIMATOR.md, "
        "\"Weak-geometry passages\"). `ten_3d without T7, T8`: the eight-cable version "
        "docs/ESTIMATOR.md names (not shipped). Columns: rows with a bound (finite or +inf: "
        "no redundancy left); median, p99, max of the finite ones; check = the bound recomputed "
        "at the max row from its definition with a central-difference Jacobian (independent of "
        "the estimator's code); where the max is, and its worst cable; > "
     << Num(release) << " = rows beyond the release bound (+inf included).\n\n"
     << "| seam | layout | rows with a bound | median | p99 | max | check | max at | > "
     << Num(release) << " |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  std::vector<std::string> weak_at;
  for (int si : {0, 1, 3}) {
    for (const auto& [name, layout] : bound_layouts) {
      BoundStats bs;
      for (const char* m : {"advance", "crosscut"})
        for (int seed = 1; seed <= FLAGS_runs; ++seed)
          RunBound(layout, seams[si].options, m, seed, &bs);
      md << "| " << seams[si].name << " | " << name << " | " << bs.with_bound << " of " << bs.rows
         << " | " << Num(Quantile(bs.values, 0.5)) << " | " << Num(Quantile(bs.values, 0.99))
         << " | " << Num(bs.max) << " | " << Num(bs.max_check) << " | " << bs.max_at << " | "
         << bs.beyond << " (" << bs.infinite << " +inf) |\n";
      for (const std::string& w : bs.beyond_at)
        weak_at.push_back(seams[si].name + ", " + name + ": " + w);
    }
  }
  md << "\n";
  if (!weak_at.empty()) {
    md << "Rows beyond the release bound (the first three of each row):\n\n";
    for (const std::string& w : weak_at) md << "- " << w << "\n";
    md << "\n";
  }
  // Slow faults on each cable of ten_3d.
  const std::vector<double> rates = {0.005, 0.02, 0.1, -0.02};
  md << "### Slow faults (ten_3d, full pose)\n\n"
     << "A ramp of the given rate (ft/s) on one cable from a random onset in 10-40 s to the end "
        "of the run, each of the ten cables, both maneuvers, "
     << FLAGS_slow_runs
     << " seeds per cable (the fault-free readings of the tables above with the ramp added). "
        "0.02 ft/s is about 0.2 sigma per sample. Columns: runs; trusted after = trusted rows "
        "after the onset (pct of the rows after it); >5σ, >HPL, >hdg PL = trusted rows after the "
        "onset more than 5 sigma off in any state (in brackets: of those, with the faulty cable "
        "still in the fit; with the bound beyond the release bound; after a healthy cable was "
        "isolated) / beyond the levels; worst = the largest "
        "position error / HPL or heading error / heading PL of those rows; HPL = median / p99 "
        "of their HPL (ft); weak = rows after the "
        "onset with the bound beyond "
     << Num(release)
     << "; wrong = runs in which a healthy cable was isolated; out = runs ending with the faulty "
        "cable out of the fit.\n\n"
     << "| seam | maneuver | rate | runs | trusted after | >5σ | >HPL | >hdg PL | worst | HPL | "
        "weak | "
        "wrong | out |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  // One table of slow faults: the white readings or the paper's error model.
  auto slow_table = [&](bool paper) {
    std::vector<std::string> slow_cases;
    for (int si : {0, 1}) {
      for (const char* m : {"advance", "crosscut"}) {
        std::vector<wp::SimulationResult> clean;
        for (int seed = 1; seed <= FLAGS_slow_runs; ++seed)
          clean.push_back(SimulateFull(ten, seams[si].options, m, seed, paper));
        for (double rate : rates) {
          SlowStats ss;
          for (int cable = 0; cable < ten.num_transducers(); ++cable)
            for (int seed = 1; seed <= FLAGS_slow_runs; ++seed) {
              const wp::SimulationResult& run = clean[seed - 1];
              RunSlow(ten, run, m, seed, cable, rate, FullPoseOptionsFor(ten, run, paper), &ss);
            }
          md << "| " << seams[si].name << " | " << m << " | " << Num(rate) << " | " << ss.runs
             << " | " << Num(100.0 * ss.trusted_after / std::max(1L, ss.rows_after), 3) << " | "
             << ss.beyond_5sigma << " (" << ss.beyond_fault_in << ", " << ss.beyond_weak << ", "
             << ss.beyond_after_wrong << ") | " << ss.beyond_hpl << " | " << ss.beyond_hdg_pl
             << " | " << Num(ss.worst_ratio, 2) << " | " << Num(Quantile(ss.hpl, 0.5)) << " / "
             << Num(Quantile(ss.hpl, 0.99)) << " | " << ss.weak_rows << " | " << ss.wrong_runs
             << " | " << ss.out_runs << " |\n";
          for (const std::string& w : ss.cases) slow_cases.push_back(seams[si].name + ": " + w);
        }
      }
    }
    md << "\n";
    if (!slow_cases.empty()) {
      md << "Runs with a trusted row beyond a level (the first row of the first three runs of "
            "each row):\n\n";
      for (const std::string& w : slow_cases) md << "- " << w << "\n";
      md << "\n";
    }
  };
  slow_table(false);
  md << "### Slow faults under the paper's error model (ten_3d, full pose)\n\n"
     << "The same ramps on the paper's error model (static transducer and A/D errors, the 5 Hz "
        "hold; the estimator told the hold and white_error_fraction 0), "
     << FLAGS_slow_runs << " seeds per cable. Columns as above.\n\n"
     << "| seam | maneuver | rate | runs | trusted after | >5σ | >HPL | >hdg PL | worst | HPL | "
        "weak | wrong | out |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  slow_table(true);
  return Write(md, start, root);
}
