// fault_campaign_report: the integrity campaign (docs/FAULT_CAMPAIGN.md,
// summarised in docs/ERROR_ANALYSIS.md).
//
// Random single faults, random pairs of simultaneous faults and fault-free
// runs on the IC 9254 reference maneuvers at 5 Hz, judged row by row:
//   - layouts: the nominal 4-cable layout (ft), a 5-cable and a 6-cable one
//     (in), data/layouts/ic9254_{nominal,five_in,six_in}.json;
//   - readings: the cable model (cable_model.h) at the true pose plus white
//     Gaussian noise of each transducer's sigma, or the paper's error model
//     through the simulator (simulator.h; the estimator told its 5 Hz hold);
//   - faults, generated here (not by the simulator): jump of 0.03-1.5 ft
//     (log-uniform, either sign), drift of 0.003-0.1 ft/s (log-uniform, either
//     sign), stuck (the reading freezes), snapped (reads 0-5 ft), on a random
//     cable from a random onset to the end of the run;
//   - the estimator: wirepose::PoseEstimator with its default options.
// For every row it counts the trusted ones (ok / excluded) whose position
// error exceeds the HPL, whose heading error exceeds the heading PL, or that
// lie more than 5 sigma off in x, y or heading (component-wise, the test
// suite's rule), the availability (trusted rows after the onset), the wrong
// exclusions (a trusted row that uses a faulty cable while leaving out a
// healthy one) and the detection delay (samples from onset to the first row
// that is not ok). Results by layout, fault kind and size; the worst cases
// with everything needed to replay them (--replay).
//
//   build/bin/fault_campaign_report                    # writes docs/FAULT_CAMPAIGN.md
//   build/bin/fault_campaign_report --cases=200 --out=-  # a quick look
//   build/bin/fault_campaign_report --replay="nominal advance drift T1 18.2 -0.097 seed 5"
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "simulator/fault_model.h"
#include "simulator/maneuver.h"
#include "simulator/sensor_model.h"
#include "simulator/simulator.h"

DEFINE_int32(cases, 1250, "single-fault cases per layout and error model (white noise)");
DEFINE_int32(double_cases, 400, "two-fault cases per layout with five or more cables");
DEFINE_int32(paper_cases, 200, "single-fault cases per layout under the paper's error model");
DEFINE_int32(fault_free_runs, 100, "fault-free runs per layout and maneuver (white noise)");
DEFINE_uint64(seed, 20261215, "base seed");
DEFINE_string(out, "", "markdown report (default docs/FAULT_CAMPAIGN.md; - for stdout)");
DEFINE_string(layouts, "nominal,five_in,six_in", "layouts (data/layouts/ic9254_<name>.json)");
DEFINE_string(replay, "",
              "replay one case and print its rows: \"LAYOUT MANEUVER KIND CABLE ONSET SIZE "
              "[KIND CABLE ONSET SIZE] seed N [paper]\" (sizes in ft or ft/s)");
DEFINE_int32(worst, 12, "worst cases listed");
DEFINE_double(false_alarm_probability, -1, "estimator option (negative: its default)");
DEFINE_bool(tell_whiteness, true,
            "tell the estimator how white the errors are (white_error_fraction 1 for the white "
            "noise rows, 0 for the paper model's static errors), as a user who knows the "
            "sensors would; false: the estimator's default (0) everywhere");

namespace wp = wirepose;

namespace {

constexpr double kFt = 0.3048;  // metres per foot

enum class Kind { kJump, kDrift, kStuck, kSnapped };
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
  }
  return "";
}
bool ParseKind(const std::string& s, Kind* k) {
  for (Kind c : {Kind::kJump, Kind::kDrift, Kind::kStuck, Kind::kSnapped}) {
    if (s == KindName(c)) {
      *k = c;
      return true;
    }
  }
  return false;
}

struct FaultSpec {
  Kind kind = Kind::kJump;
  int cable = 0;
  double onset_s = 0.0;
  double size_ft = 0.0;  // jump ft, drift ft/s, snapped reading ft; stuck: unused
};

struct CaseSpec {
  std::string layout;    // "nominal", "five_in", "six_in"
  std::string maneuver;  // "advance", "crosscut"
  std::vector<FaultSpec> faults;
  uint64_t seed = 0;
  bool paper = false;  // the paper's error model (simulator) instead of white noise

  std::string ToString(const wp::Layout& layout) const {
    std::ostringstream o;
    o << this->layout << " " << maneuver;
    for (const FaultSpec& f : faults) {
      o << " " << KindName(f.kind) << " " << layout.transducers[f.cable].id << " "
        << wp::Fmt("%.2f", f.onset_s) << " " << wp::ShortestRoundTrip(f.size_ft);
    }
    o << " seed " << seed << (paper ? " paper" : "");
    return o.str();
  }
};

// A size class for the tables.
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
  }
  return "";
}

struct Tally {
  long cases = 0, rows = 0, rows_after = 0, trusted = 0, trusted_after = 0;
  long beyond_hpl = 0, beyond_heading_pl = 0, beyond_5_sigma = 0, wrong_exclusion = 0;
  long cases_beyond_pl = 0, cases_beyond_5_sigma = 0;
  long non_ok = 0;          // rows not ok
  long alarm_events = 0;    // rows not ok after an ok row (the decisions that raised them)
  std::vector<int> delays;  // samples from onset to the first non-ok row (detected cases)
  long undetected_cases = 0;
  double worst_ratio = 0.0;  // max over trusted rows of max(e/hpl, e_h/hdg_pl)

  void Add(const Tally& o) {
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
    non_ok += o.non_ok;
    alarm_events += o.alarm_events;
    delays.insert(delays.end(), o.delays.begin(), o.delays.end());
    undetected_cases += o.undetected_cases;
    worst_ratio = std::max(worst_ratio, o.worst_ratio);
  }
};

struct CaseResult {
  Tally tally;
  double worst_ratio = 0.0;
  double worst_sigma = 0.0;
  std::string worst_row;
};

struct Setup {
  std::string name;
  wp::Layout layout;
  double ft = 1.0;  // layout units per foot
};

// True poses in layout units along a reference maneuver (SCENARIO.md, feet).
wp::Pose2 ToUnits(const wp::Pose2& p_ft, double ft) {
  return wp::Pose2(p_ft.x * ft, p_ft.y * ft, p_ft.heading_rad);
}

// One case, row by row. `print` writes every row (replay).
CaseResult RunCase(const Setup& setup, const CaseSpec& spec, bool print) {
  const wp::Layout& layout = setup.layout;
  const int n = layout.num_transducers();
  wp::Maneuver maneuver;
  wp::Maneuver::Reference(spec.maneuver, &maneuver);
  const std::vector<double> times = maneuver.SampleTimes(5.0);
  wp::PoseEstimatorOptions options;
  if (FLAGS_false_alarm_probability > 0)
    options.false_alarm_probability = FLAGS_false_alarm_probability;
  if (FLAGS_tell_whiteness) options.white_error_fraction = spec.paper ? 0.0 : 1.0;
  std::vector<Eigen::VectorXd> readings(times.size());
  std::vector<wp::Pose2> truths(times.size());
  if (spec.paper) {
    // The simulator's paper model (static transducer and A/D errors, the 5 Hz
    // hold), its trajectory in layout units; faults added below as for white.
    std::vector<wp::Pose2> poses(times.size());
    for (size_t k = 0; k < times.size(); ++k)
      poses[k] = ToUnits(maneuver.PoseAt(times[k]), setup.ft);
    wp::Trajectory trajectory;
    wp::Status s = wp::Trajectory::FromSamples(times, poses, &trajectory);
    CHECK(s.ok()) << s.message();
    wp::SimulationOptions sim;
    sim.seed = spec.seed;
    wp::SimulationResult run;
    s = wp::Simulate(layout, trajectory, times, sim, &run);
    CHECK(s.ok()) << s.message();
    for (size_t k = 0; k < times.size(); ++k) {
      readings[k] = run.samples[k].readings;
      truths[k] = run.samples[k].truth;
    }
    options.reading_delay_s = 0.1;  // the 5 Hz hold: 1 / (2 rate), 1 / (rate sqrt 12)
    options.reading_time_jitter_s = 0.2 / std::sqrt(12.0);
  } else {
    std::mt19937_64 rng(spec.seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (size_t k = 0; k < times.size(); ++k) {
      truths[k] = ToUnits(maneuver.PoseAt(times[k]), setup.ft);
      wp::PredictReadings(layout, truths[k], &readings[k]);
      for (int i = 0; i < n; ++i) readings[k][i] += layout.transducers[i].sigma * gauss(rng);
    }
  }
  // Faults on the readings (the true reading for the fault's own evolution).
  std::vector<double> frozen(spec.faults.size(), std::nan(""));
  std::vector<std::vector<uint8_t>> faulty(times.size(), std::vector<uint8_t>(n, 0));
  std::vector<double> fault_size(times.size(), 0.0);  // largest |faulty - true| / sigma
  for (size_t k = 0; k < times.size(); ++k) {
    Eigen::VectorXd clean;
    wp::PredictReadings(layout, truths[k], &clean);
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
      }
      faulty[k][f.cable] = 1;
      fault_size[k] =
          std::max(fault_size[k], std::abs(r - clean[f.cable]) / layout.transducers[f.cable].sigma);
    }
  }
  double first_onset = 1e300;
  for (const FaultSpec& f : spec.faults) first_onset = std::min(first_onset, f.onset_s);

  wp::PoseEstimator estimator(layout, options);
  CHECK(estimator.status().ok()) << estimator.status().message();
  CaseResult result;
  Tally& t = result.tally;
  t.cases = 1;
  int delay = -1, sample_after = 0;
  bool previous_ok = true;
  bool beyond_pl = false, beyond_5 = false;
  for (size_t k = 0; k < times.size(); ++k) {
    const wp::PoseReport& r = estimator.Update(times[k], readings[k]);
    const bool after = !spec.faults.empty() && times[k] >= first_onset;
    ++t.rows;
    if (after) ++t.rows_after;
    if (r.status != wp::PoseStatus::kOk) {
      ++t.non_ok;
      if (previous_ok) ++t.alarm_events;
    }
    previous_ok = r.status == wp::PoseStatus::kOk;
    if (after && delay < 0 && r.status != wp::PoseStatus::kOk) delay = sample_after;
    if (after) ++sample_after;
    const bool trusted = r.status == wp::PoseStatus::kOk || r.status == wp::PoseStatus::kExcluded;
    const wp::Pose2& truth = truths[k];
    const double ex = r.pose.x - truth.x, ey = r.pose.y - truth.y;
    const double eh = wp::WrapAngle(r.pose.heading_rad - truth.heading_rad);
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
      if (e > r.hpl || std::abs(eh) > r.heading_pl_rad) beyond_pl = true;
      if (z >= 5.0) {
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
        o << "t " << wp::Fmt("%.1f", times[k]) << " " << wp::PoseStatusName(r.status) << " error "
          << wp::Fmt("%.3g", e) << " (hpl " << wp::Fmt("%.3g", r.hpl) << "), heading "
          << wp::Fmt("%.3g", wp::RadToDeg(eh)) << " deg (PL "
          << wp::Fmt("%.3g", wp::RadToDeg(r.heading_pl_rad)) << "), " << wp::Fmt("%.1f", z)
          << " sigma, excluded '" << r.excluded_ids << "': " << r.message;
        result.worst_row = o.str();
      }
    }
    if (print) {
      std::printf(
          "%7.1f %-8s e %8.4f hpl %8.4g eh %7.3f hpl_h %8.4g z %6.2f f %7.1f U %6.1f [%s] %s\n",
          times[k], wp::PoseStatusName(r.status), e, r.hpl, wp::RadToDeg(eh),
          wp::RadToDeg(r.heading_pl_rad), z, fault_size[k], r.undetected_error_sigmas,
          r.excluded_ids.c_str(), r.message.c_str());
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

FaultSpec RandomFault(std::mt19937_64* rng, int n, const wp::Maneuver& m) {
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
  }
  return f;
}

struct Group {
  std::string title;  // "nominal, single, jump 0.1-0.3 ft"
  Tally tally;
};

struct Worst {
  double ratio = 0.0, sigma = 0.0;
  std::string spec, row;
};

std::string Pct(long a, long b) { return b > 0 ? wp::Fmt("%.3f", 100.0 * a / b) : "n/a"; }

std::string DelayText(std::vector<int> d) {
  if (d.empty()) return "n/a";
  std::sort(d.begin(), d.end());
  auto q = [&](double p) {
    return d[std::min(d.size() - 1, static_cast<size_t>(p * (d.size() - 1) + 0.5))];
  };
  return std::to_string(q(0.5)) + " / " + std::to_string(q(0.95)) + " / " +
         std::to_string(d.back());
}

void TableHeader(std::ostream& o) {
  o << "| group | cases | rows | trusted rows beyond HPL | beyond heading PL | beyond 5 sigma | "
       "cases beyond a PL | cases beyond 5 sigma | wrong exclusions (trusted) | available after "
       "onset | detection delay, samples (median / 95% / max) | undetected cases | worst error / "
       "PL "
       "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
}

void TableRow(std::ostream& o, const std::string& title, const Tally& t) {
  o << "| " << title << " | " << t.cases << " | " << t.rows << " | " << t.beyond_hpl << " | "
    << t.beyond_heading_pl << " | " << t.beyond_5_sigma << " (" << Pct(t.beyond_5_sigma, t.trusted)
    << " pct) | " << t.cases_beyond_pl << " | " << t.cases_beyond_5_sigma << " | "
    << t.wrong_exclusion << " | "
    << (t.rows_after > 0 ? Pct(t.trusted_after, t.rows_after)
                         : Pct(t.rows - t.non_ok, t.rows) + " ok")
    << " pct | " << DelayText(t.delays) << " | " << t.undetected_cases << " | "
    << wp::Fmt("%.2f", t.worst_ratio) << " |\n";
}

bool LoadSetup(const std::string& name, Setup* s) {
  s->name = name;
  const std::string path =
      std::string(WIREPOSE_SOURCE_DIR) + "/data/layouts/ic9254_" + name + ".json";
  const wp::Status st = wp::LoadLayout(path, &s->layout);
  if (!st.ok()) {
    std::cerr << "fault_campaign_report: " << st.message() << "\n";
    return false;
  }
  s->ft = kFt / wp::MetersPerUnit(s->layout.units);
  return true;
}

int Replay(const std::string& text) {
  std::istringstream in(text);
  CaseSpec spec;
  in >> spec.layout >> spec.maneuver;
  Setup setup;
  if (!LoadSetup(spec.layout, &setup)) return 1;
  std::string word;
  while (in >> word) {
    if (word == "seed") {
      in >> spec.seed;
      continue;
    }
    if (word == "paper") {
      spec.paper = true;
      continue;
    }
    FaultSpec f;
    std::string cable;
    if (!ParseKind(word, &f.kind) || !(in >> cable >> f.onset_s >> f.size_ft)) {
      std::cerr << "fault_campaign_report: cannot read the case at \"" << word << "\"\n";
      return 1;
    }
    f.cable = setup.layout.TransducerIndex(cable);
    if (f.cable < 0) {
      std::cerr << "fault_campaign_report: no transducer " << cable << "\n";
      return 1;
    }
    spec.faults.push_back(f);
  }
  const CaseResult r = RunCase(setup, spec, true);
  std::printf("worst error / PL %.3f, worst %.2f sigma: %s\n", r.worst_ratio, r.worst_sigma,
              r.worst_row.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "integrity campaign: random single and double faults (docs/FAULT_CAMPAIGN.md)");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);
  if (!FLAGS_replay.empty()) return Replay(FLAGS_replay);
  const auto started = std::chrono::steady_clock::now();

  std::vector<Setup> setups;
  {
    std::istringstream in(FLAGS_layouts);
    std::string name;
    while (std::getline(in, name, ',')) {
      setups.emplace_back();
      if (!LoadSetup(name, &setups.back())) return 1;
    }
  }
  const std::vector<std::string> maneuver_names = {"advance", "crosscut"};
  std::map<std::string, wp::Maneuver> maneuvers;
  for (const std::string& m : maneuver_names) wp::Maneuver::Reference(m, &maneuvers[m]);

  std::vector<Group> groups;
  std::map<std::string, size_t> group_index;
  auto add = [&](const std::string& title, const Tally& t) {
    auto it = group_index.find(title);
    if (it == group_index.end()) {
      it = group_index.emplace(title, groups.size()).first;
      groups.push_back({title, Tally()});
    }
    groups[it->second].tally.Add(t);
  };
  std::vector<Worst> worst;
  Tally all_faults, all_double, all_free;
  long total_rows = 0;
  uint64_t seed = FLAGS_seed;
  auto run = [&](const Setup& setup, const CaseSpec& spec, const std::string& scenario) {
    const CaseResult r = RunCase(setup, spec, false);
    total_rows += r.tally.rows;
    std::string title = setup.name + ", " + scenario;
    if (spec.faults.size() == 1) {
      title += std::string(", ") + KindName(spec.faults[0].kind) + " " + SizeClass(spec.faults[0]);
    }
    add(title, r.tally);
    if (spec.faults.empty()) {
      all_free.Add(r.tally);
    } else if (spec.faults.size() == 1) {
      all_faults.Add(r.tally);
    } else {
      all_double.Add(r.tally);
    }
    if (r.worst_ratio > 1.0 || r.worst_sigma >= 5.0) {
      worst.push_back({r.worst_ratio, r.worst_sigma, spec.ToString(setup.layout), r.worst_row});
    }
  };
  for (const Setup& setup : setups) {
    const int n = setup.layout.num_transducers();
    for (bool paper : {false, true}) {
      const int count = paper ? FLAGS_paper_cases : FLAGS_cases;
      for (int c = 0; c < count; ++c) {
        std::mt19937_64 rng(++seed * 7919);
        CaseSpec spec;
        spec.layout = setup.name;
        spec.maneuver = maneuver_names[c % 2];
        spec.seed = seed;
        spec.paper = paper;
        spec.faults.push_back(RandomFault(&rng, n, maneuvers[spec.maneuver]));
        run(setup, spec, paper ? "single, paper model" : "single");
      }
      std::fprintf(stderr, "fault_campaign_report: %s %s done, %ld rows so far\n",
                   setup.name.c_str(), paper ? "paper" : "white", total_rows);
    }
    if (n >= 5) {
      for (int c = 0; c < FLAGS_double_cases; ++c) {
        std::mt19937_64 rng(++seed * 7919);
        CaseSpec spec;
        spec.layout = setup.name;
        spec.maneuver = maneuver_names[c % 2];
        spec.seed = seed;
        const wp::Maneuver& m = maneuvers[spec.maneuver];
        FaultSpec a = RandomFault(&rng, n, m), b = RandomFault(&rng, n, m);
        while (b.cable == a.cable) b.cable = std::uniform_int_distribution<int>(0, n - 1)(rng);
        // A roof fall: both at once, or the second within 2 s.
        b.onset_s = a.onset_s + 2.0 * std::uniform_real_distribution<double>(0, 1)(rng);
        spec.faults = {a, b};
        run(setup, spec, "two faults");
      }
    }
    for (int c = 0; c < FLAGS_fault_free_runs * 2; ++c) {
      CaseSpec spec;
      spec.layout = setup.name;
      spec.maneuver = maneuver_names[c % 2];
      spec.seed = ++seed;
      run(setup, spec, "fault-free");
    }
  }
  std::sort(worst.begin(), worst.end(), [](const Worst& a, const Worst& b) {
    return a.ratio != b.ratio ? a.ratio > b.ratio : a.sigma > b.sigma;
  });
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  std::ostringstream o;
  o << "# Integrity campaign\n\n"
    << "Generated by `build/bin/fault_campaign_report` (bench/fault_campaign_report.cc";
  if (FLAGS_cases != 1250 || FLAGS_double_cases != 400 || FLAGS_paper_cases != 200 ||
      FLAGS_fault_free_runs != 100)
    o << "; --cases=" << FLAGS_cases << " --double_cases=" << FLAGS_double_cases
      << " --paper_cases=" << FLAGS_paper_cases << " --fault_free_runs=" << FLAGS_fault_free_runs;
  o << "; seed " << FLAGS_seed << "): " << total_rows << " rows in " << wp::Fmt("%.0f", seconds)
    << " s. The estimator: wirepose::PoseEstimator, default options"
    << (FLAGS_false_alarm_probability > 0
            ? " but false_alarm_probability " + wp::ShortestRoundTrip(FLAGS_false_alarm_probability)
            : std::string())
    << (FLAGS_tell_whiteness ? ", told how white the errors are (white_error_fraction 1 for "
                               "white noise, 0 for the paper model)"
                             : "")
    << " (the paper-model rows told the 5 Hz hold). Row by row: trusted = ok or excluded; beyond "
       "HPL: the position error "
       "exceeds the row's HPL; beyond heading PL likewise; beyond 5 sigma: |error| / sigma >= 5 "
       "in x, y or heading; a wrong exclusion: a trusted row that uses a faulty cable (more than "
       "20 sigma off) while a healthy one is left out; available: trusted rows among those after "
       "the onset; detection delay: samples from the onset to the first row not ok.\n\n";
  o << "## Totals\n\n";
  TableHeader(o);
  TableRow(o, "single faults, all layouts", all_faults);
  TableRow(o, "two faults (5 and 6 cables)", all_double);
  TableRow(o,
           "fault-free (rows not ok: " + std::to_string(all_free.non_ok) + " of " +
               std::to_string(all_free.rows) + ", " + Pct(all_free.non_ok, all_free.rows) +
               " pct, from " + std::to_string(all_free.alarm_events) + " false alarms: " +
               wp::Fmt("%.2g", static_cast<double>(all_free.alarm_events) /
                                   std::max<long>(1, all_free.rows)) +
               " per sample)",
           all_free);
  o << "\n## By layout, fault kind and size\n\n";
  TableHeader(o);
  std::vector<Group> sorted = groups;
  std::sort(sorted.begin(), sorted.end(),
            [](const Group& a, const Group& b) { return a.title < b.title; });
  for (const Group& g : sorted) TableRow(o, g.title, g.tally);
  o << "\n## Worst cases (replay with --replay=\"...\")\n\n";
  for (int i = 0; i < static_cast<int>(worst.size()) && i < FLAGS_worst; ++i) {
    o << "- `" << worst[i].spec << "`: error / PL " << wp::Fmt("%.2f", worst[i].ratio) << ", "
      << wp::Fmt("%.1f", worst[i].sigma) << " sigma; " << worst[i].row << "\n";
  }
  if (worst.empty()) o << "- none: no trusted row beyond a PL or 5 sigma.\n";
  const std::string text = o.str();
  const std::string out =
      FLAGS_out.empty() ? std::string(WIREPOSE_SOURCE_DIR) + "/docs/FAULT_CAMPAIGN.md" : FLAGS_out;
  if (out == "-") {
    std::cout << text;
  } else {
    const wp::Status s = wp::WriteFileAtomically(out, text);
    if (!s.ok()) {
      std::cerr << "fault_campaign_report: " << s.message() << "\n";
      return 1;
    }
    std::fprintf(stderr, "fault_campaign_report: wrote %s\n", out.c_str());
  }
  std::printf(
      "rows=%ld single_beyond_hpl=%ld single_beyond_heading_pl=%ld single_beyond_5sigma_pct=%s "
      "double_beyond_pl=%ld fault_free_not_ok_pct=%s fault_free_alarms_per_sample=%.2g "
      "seconds=%.0f\n",
      total_rows, all_faults.beyond_hpl, all_faults.beyond_heading_pl,
      Pct(all_faults.beyond_5_sigma, all_faults.trusted).c_str(),
      all_double.beyond_hpl + all_double.beyond_heading_pl,
      Pct(all_free.non_ok, all_free.rows).c_str(),
      static_cast<double>(all_free.alarm_events) / std::max<long>(1, all_free.rows), seconds);
  return 0;
}
