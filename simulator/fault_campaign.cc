#include "simulator/fault_campaign.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "simulator/simulator.h"

namespace wirepose {
namespace campaign {
namespace {

constexpr double kFt = 0.3048;  // metres per foot

// True poses in layout units along a reference maneuver (SCENARIO.md, feet).
Pose2 ToUnits(const Pose2& p_ft, double ft) {
  return Pose2(p_ft.x * ft, p_ft.y * ft, p_ft.heading_rad);
}

}  // namespace

CaseResult RunCase(const LayoutSetup& setup, const CaseSpec& spec, const RunOptions& run) {
  CaseResult result;
  const Layout& layout = setup.layout;
  const int n = layout.num_transducers();
  Maneuver maneuver;
  Maneuver::Reference(spec.maneuver, &maneuver);
  const std::vector<double> times = maneuver.SampleTimes(5.0);
  PoseEstimatorOptions options = run.estimator;
  if (run.tell_whiteness) options.white_error_fraction = spec.paper ? 0.0 : 1.0;
  std::vector<Eigen::VectorXd> readings(times.size());
  std::vector<Pose2> truths(times.size());
  if (spec.paper) {
    // The simulator's paper model (static transducer and A/D errors, the 5 Hz
    // hold), its trajectory in layout units; faults added below as for white.
    std::vector<Pose2> poses(times.size());
    for (size_t k = 0; k < times.size(); ++k)
      poses[k] = ToUnits(maneuver.PoseAt(times[k]), setup.ft);
    Trajectory trajectory;
    Status s = Trajectory::FromSamples(times, poses, &trajectory);
    if (!s.ok()) {
      result.error = s.message();
      return result;
    }
    SimulationOptions sim;
    sim.seed = spec.seed;
    SimulationResult simulated;
    s = Simulate(layout, trajectory, times, sim, &simulated);
    if (!s.ok()) {
      result.error = s.message();
      return result;
    }
    for (size_t k = 0; k < times.size(); ++k) {
      readings[k] = simulated.samples[k].readings;
      truths[k] = simulated.samples[k].truth;
    }
    options.reading_delay_s = 0.1;  // the 5 Hz hold: 1 / (2 rate), 1 / (rate sqrt 12)
    options.reading_time_jitter_s = 0.2 / std::sqrt(12.0);
  } else {
    std::mt19937_64 rng(spec.seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (size_t k = 0; k < times.size(); ++k) {
      truths[k] = ToUnits(maneuver.PoseAt(times[k]), setup.ft);
      PredictReadings(layout, truths[k], &readings[k]);
      for (int i = 0; i < n; ++i) readings[k][i] += layout.transducers[i].sigma * gauss(rng);
    }
  }
  // Faults on the readings (the true reading for the fault's own evolution).
  std::vector<double> frozen(spec.faults.size(), std::nan(""));
  std::vector<std::vector<uint8_t>> faulty(times.size(), std::vector<uint8_t>(n, 0));
  std::vector<double> fault_size(times.size(), 0.0);  // largest |faulty - true| / sigma
  for (size_t k = 0; k < times.size(); ++k) {
    Eigen::VectorXd clean;
    PredictReadings(layout, truths[k], &clean);
    for (size_t q = 0; q < spec.faults.size(); ++q) {
      const FaultSpec& f = spec.faults[q];
      if (times[k] < f.onset_s) continue;
      double& r = readings[k][f.cable];
      switch (f.kind) {
        case Kind::kJump:
          r += f.size_ft * setup.ft;
          break;
        case Kind::kDrift:
          r += f.size_ft * setup.ft * (times[k] - f.onset_s);
          break;
        case Kind::kStuck:
          if (std::isnan(frozen[q])) frozen[q] = r;
          r = frozen[q];
          break;
        case Kind::kSnapped:
          r = f.size_ft * setup.ft;
          break;
        case Kind::kLost:
          r = std::numeric_limits<double>::quiet_NaN();
          break;
      }
      faulty[k][f.cable] = 1;
      fault_size[k] = f.kind == Kind::kLost
                          ? 1e9
                          : std::max(fault_size[k], std::abs(r - clean[f.cable]) /
                                                        layout.transducers[f.cable].sigma);
    }
  }
  double first_onset = 1e300;
  for (const FaultSpec& f : spec.faults) first_onset = std::min(first_onset, f.onset_s);

  Layout estimated = layout;
  if (run.inclinometer) estimated.inclinometer = Inclinometer{};
  std::mt19937_64 attitude_rng(spec.seed ^ 0x5eedULL);
  std::normal_distribution<double> attitude_noise(0.0, Inclinometer{}.sigma_deg);
  PoseEstimator estimator(estimated, options);
  if (!estimator.status().ok()) {
    result.error = estimator.status().message();
    return result;
  }
  Tally& t = result.tally;
  t.cases = 1;
  int delay = -1, sample_after = 0;
  bool previous_ok = true;
  bool beyond_pl = false, beyond_5 = false;
  for (size_t k = 0; k < times.size(); ++k) {
    AttitudeReading attitude;
    if (run.inclinometer) {
      attitude.roll_deg = attitude_noise(attitude_rng);
      attitude.pitch_deg = attitude_noise(attitude_rng);
    }
    const PoseReport& r = estimator.Update(times[k], readings[k], attitude);
    const bool after = !spec.faults.empty() && times[k] >= first_onset;
    ++t.rows;
    if (after) ++t.rows_after;
    if (r.status != PoseStatus::kOk) {
      ++t.non_ok;
      if (previous_ok) ++t.alarm_events;
    }
    previous_ok = r.status == PoseStatus::kOk;
    if (after && delay < 0 && r.status != PoseStatus::kOk) delay = sample_after;
    if (after) ++sample_after;
    const bool trusted = r.status == PoseStatus::kOk || r.status == PoseStatus::kExcluded;
    bool in_cr = false;
    if (after) {
      // The Cramer-Rao bound of the cables left, at the truth.
      std::vector<bool> left(n);
      for (int i = 0; i < n; ++i) left[i] = !faulty[k][i];
      const PoseCovarianceResult cr = PoseCovariance(layout, truths[k], &left);
      in_cr = cr.ok && cr.position_bound_2sigma <= 0.25 * setup.ft &&
              cr.heading_bound_2sigma_rad <= DegToRad(3.0);
      if (in_cr) {
        ++t.cr_rows;
        if (trusted) ++t.cr_trusted;
      }
    }
    const Pose2& truth = truths[k];
    const double ex = r.pose.x - truth.x, ey = r.pose.y - truth.y;
    const double eh = WrapAngle(r.pose.heading_rad - truth.heading_rad);
    const double e = std::hypot(ex, ey);
    double z = 0.0, ratio = 0.0;
    if (trusted) {
      ++t.trusted;
      if (after) ++t.trusted_after;
      z = std::max({std::abs(ex) / std::sqrt(r.covariance(0, 0)),
                    std::abs(ey) / std::sqrt(r.covariance(1, 1)),
                    std::abs(eh) / std::sqrt(r.covariance(2, 2))});
      ratio = std::max(e / r.hpl, std::abs(eh) / r.heading_pl_rad);
      if (e > r.hpl) ++t.beyond_hpl;
      if (std::abs(eh) > r.heading_pl_rad) ++t.beyond_heading_pl;
      if (e > r.hpl || std::abs(eh) > r.heading_pl_rad) {
        beyond_pl = true;
        if (in_cr) ++t.cr_beyond_pl;
      }
      if (z >= 5.0) {
        if (in_cr) ++t.cr_beyond_5_sigma;
        ++t.beyond_5_sigma;
        beyond_5 = true;
      }
      bool uses_faulty = false, drops_healthy = false;
      for (int i = 0; i < n; ++i) {
        if (faulty[k][i] && r.transducers[i].used) uses_faulty = true;
        if (!faulty[k][i] && !r.transducers[i].used) drops_healthy = true;
      }
      if (uses_faulty && drops_healthy && fault_size[k] > 20.0) ++t.wrong_exclusion;
      t.worst_ratio = std::max(t.worst_ratio, ratio);
      if (ratio > result.worst_ratio || z > result.worst_sigma) {
        if (ratio > result.worst_ratio) result.worst_ratio = ratio;
        if (z > result.worst_sigma) result.worst_sigma = z;
        std::ostringstream o;
        o << "t " << Fmt("%.1f", times[k]) << " " << PoseStatusName(r.status) << " error "
          << Fmt("%.3g", e) << " (hpl " << Fmt("%.3g", r.hpl) << "), heading "
          << Fmt("%.3g", RadToDeg(eh)) << " deg (PL " << Fmt("%.3g", RadToDeg(r.heading_pl_rad))
          << "), " << Fmt("%.1f", z) << " sigma, excluded '" << r.excluded_ids
          << "': " << r.message;
        result.worst_row = o.str();
      }
    }
    if (run.rows != nullptr) {
      char line[160];
      std::snprintf(line, sizeof(line),
                    "%7.1f %-8s e %8.4f hpl %8.4g eh %7.3f hpl_h %8.4g z %6.2f f %7.1f U %6.1f",
                    times[k], PoseStatusName(r.status), e, r.hpl, RadToDeg(eh),
                    RadToDeg(r.heading_pl_rad), z, fault_size[k], r.undetected_error_sigmas);
      run.rows->push_back(std::string(line) + " [" + r.excluded_ids + "] " + r.message);
    }
  }
  if (!spec.faults.empty()) {
    if (delay >= 0) {
      t.delays.push_back(delay);
    } else {
      ++t.undetected_cases;
    }
  }
  t.cases_beyond_pl = beyond_pl;
  t.cases_beyond_5_sigma = beyond_5;
  return result;
}

const char* KindName(Kind k) {
  switch (k) {
    case Kind::kJump:
      return "jump";
    case Kind::kDrift:
      return "drift";
    case Kind::kStuck:
      return "stuck";
    case Kind::kSnapped:
      return "snapped";
    case Kind::kLost:
      return "lost";
  }
  return "";
}

bool ParseKind(const std::string& s, Kind* k) {
  for (Kind c : {Kind::kJump, Kind::kDrift, Kind::kStuck, Kind::kSnapped, Kind::kLost}) {
    if (s == KindName(c)) {
      *k = c;
      return true;
    }
  }
  return false;
}

std::string SizeClass(const FaultSpec& f) {
  const double a = std::abs(f.size_ft);
  switch (f.kind) {
    case Kind::kJump:
      return a < 0.1 ? "0.03-0.1 ft" : a < 0.3 ? "0.1-0.3 ft" : "0.3-1.5 ft";
    case Kind::kDrift:
      return a < 0.01 ? "0.003-0.01 ft/s" : a < 0.03 ? "0.01-0.03 ft/s" : "0.03-0.1 ft/s";
    case Kind::kStuck:
      return "-";
    case Kind::kSnapped:
      return "0-5 ft";
    case Kind::kLost:
      return "-";
  }
  return "";
}

std::string CaseSpec::ToString(const Layout& layout) const {
  std::ostringstream o;
  o << this->layout << " " << maneuver;
  for (const FaultSpec& f : faults) {
    o << " " << KindName(f.kind) << " " << layout.transducers[f.cable].id << " "
      << Fmt("%.2f", f.onset_s) << " " << ShortestRoundTrip(f.size_ft);
  }
  o << " seed " << seed << (paper ? " paper" : "");
  return o.str();
}

void Tally::Add(const Tally& o) {
  cases += o.cases;
  rows += o.rows;
  rows_after += o.rows_after;
  trusted += o.trusted;
  trusted_after += o.trusted_after;
  beyond_hpl += o.beyond_hpl;
  beyond_heading_pl += o.beyond_heading_pl;
  beyond_5_sigma += o.beyond_5_sigma;
  wrong_exclusion += o.wrong_exclusion;
  cases_beyond_pl += o.cases_beyond_pl;
  cases_beyond_5_sigma += o.cases_beyond_5_sigma;
  cr_rows += o.cr_rows;
  cr_trusted += o.cr_trusted;
  cr_beyond_pl += o.cr_beyond_pl;
  cr_beyond_5_sigma += o.cr_beyond_5_sigma;
  non_ok += o.non_ok;
  alarm_events += o.alarm_events;
  delays.insert(delays.end(), o.delays.begin(), o.delays.end());
  undetected_cases += o.undetected_cases;
  worst_ratio = std::max(worst_ratio, o.worst_ratio);
}

FaultSpec RandomFault(std::mt19937_64* rng, int n, const Maneuver& m) {
  std::uniform_int_distribution<int> kind(0, 3), cable(0, n - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FaultSpec f;
  f.kind = static_cast<Kind>(kind(*rng));
  f.cable = cable(*rng);
  f.onset_s = 2.0 + u(*rng) * (m.duration() - 7.0);
  const double sign = u(*rng) < 0.5 ? -1.0 : 1.0;
  switch (f.kind) {
    case Kind::kJump:
      f.size_ft = sign * 0.03 * std::pow(50.0, u(*rng));  // 0.03 .. 1.5
      break;
    case Kind::kDrift:
      f.size_ft = sign * 0.003 * std::pow(100.0 / 3.0, u(*rng));  // 0.003 .. 0.1
      break;
    case Kind::kStuck:
      f.size_ft = 0.0;
      break;
    case Kind::kSnapped:
      f.size_ft = 5.0 * u(*rng);
      break;
    case Kind::kLost:
      break;
  }
  return f;
}

Status LoadSetup(const std::string& name, const std::string& source_dir, LayoutSetup* setup) {
  setup->name = name;
  const Status s =
      LoadLayout(source_dir + "/data/layouts/ic9254_" + name + ".json", &setup->layout);
  if (!s.ok()) return s;
  setup->ft = kFt / MetersPerUnit(setup->layout.units);
  return Status::Ok();
}

Status ParseCase(const std::string& text, const Layout& layout, CaseSpec* spec) {
  std::istringstream in(text);
  *spec = CaseSpec();
  std::string word;
  if (!(in >> word)) return InvalidArgument("fault campaign: empty case");
  if (word != "advance" && word != "crosscut") {
    spec->layout = word;
    if (!(in >> word)) return InvalidArgument("fault campaign: no maneuver in \"" + text + "\"");
  }
  if (word != "advance" && word != "crosscut")
    return InvalidArgument("fault campaign: unknown maneuver \"" + word + "\"");
  spec->maneuver = word;
  while (in >> word) {
    if (word == "seed") {
      if (!(in >> spec->seed)) return InvalidArgument("fault campaign: seed without a number");
      continue;
    }
    if (word == "paper") {
      spec->paper = true;
      continue;
    }
    FaultSpec f;
    std::string cable;
    if (!ParseKind(word, &f.kind) || !(in >> cable >> f.onset_s >> f.size_ft))
      return InvalidArgument("fault campaign: cannot read a fault at \"" + word + "\"");
    f.cable = layout.TransducerIndex(cable);
    if (f.cable < 0) return InvalidArgument("fault campaign: no transducer " + cable);
    spec->faults.push_back(f);
  }
  return Status::Ok();
}

}  // namespace campaign
}  // namespace wirepose
