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
#include <cstdlib>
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
#include "simulator/fault_campaign.h"
#include "simulator/fault_model.h"
#include "simulator/maneuver.h"
#include "simulator/sensor_model.h"
#include "simulator/simulator.h"

DEFINE_int32(cases, 1250, "single-fault cases per layout and error model (white noise)");
DEFINE_int32(double_cases, 400, "two-fault cases per layout with five or more cables");
DEFINE_int32(paper_cases, 200, "single-fault cases per layout under the paper's error model");
DEFINE_int32(fault_free_runs, 100, "fault-free runs per layout and maneuver (white noise)");
DEFINE_int32(lost_runs, 125,
             "three cables left (issue 15): runs per cable and maneuver of the nominal layout "
             "with one cable lost for good at a random onset, paper error model");
DEFINE_int32(t3_jump_runs, 50,
             "issue 15's case: seeds of the nominal crosscut with T3 jumping 1.0 ft at 15 s, "
             "white noise and the paper's error model each");
DEFINE_uint64(seed, 20261215, "base seed");
DEFINE_string(out, "", "markdown report (default docs/FAULT_CAMPAIGN.md; - for stdout)");
DEFINE_string(layouts, "nominal,five_in,six_in", "layouts (data/layouts/ic9254_<name>.json)");
DEFINE_bool(inclinometer, false,
            "declare a 0.1 deg inclinometer in each layout and feed it the level machine's "
            "attitude with that noise (the attitude modelled, not taken as flat)");
DEFINE_double(survey_sigma_ft, 0,
              "with --inclinometer: the machine's start height surveyed with this 1-sigma (ft; "
              "the level floor's 0 exactly; 0: not surveyed; "
              "PoseEstimatorOptions::surveyed_start_height_m)");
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

using wp::campaign::CaseResult;
using wp::campaign::CaseSpec;
using wp::campaign::FaultSpec;
using wp::campaign::Kind;
using wp::campaign::KindName;
using wp::campaign::LayoutSetup;
using wp::campaign::RandomFault;
using wp::campaign::SizeClass;
using wp::campaign::Tally;

wp::campaign::RunOptions BaseRunOptions() {
  wp::campaign::RunOptions run;
  if (FLAGS_false_alarm_probability > 0)
    run.estimator.false_alarm_probability = FLAGS_false_alarm_probability;
  run.tell_whiteness = FLAGS_tell_whiteness;
  run.inclinometer = FLAGS_inclinometer;
  if (FLAGS_survey_sigma_ft > 0) {
    run.estimator.surveyed_start_height_m = 0.0;  // the level floor's
    run.estimator.surveyed_start_height_sigma_m = FLAGS_survey_sigma_ft * 0.3048;
  }
  return run;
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

bool LoadSetup(const std::string& name, LayoutSetup* s) {
  const wp::Status st = wp::campaign::LoadSetup(name, WIREPOSE_SOURCE_DIR, s);
  if (!st.ok()) std::cerr << "fault_campaign_report: " << st.message() << "\n";
  return st.ok();
}

int Replay(const std::string& text) {
  std::istringstream in(text);
  std::string name;
  in >> name;
  LayoutSetup setup;
  if (!LoadSetup(name, &setup)) return 1;
  CaseSpec spec;
  const wp::Status s = wp::campaign::ParseCase(text, setup.layout, &spec);
  if (!s.ok()) {
    std::cerr << "fault_campaign_report: " << s.message() << "\n";
    return 1;
  }
  std::vector<std::string> rows;
  wp::campaign::RunOptions run = BaseRunOptions();
  run.rows = &rows;
  const CaseResult r = wp::campaign::RunCase(setup, spec, run);
  if (!r.error.empty()) {
    std::cerr << "fault_campaign_report: " << r.error << "\n";
    return 1;
  }
  for (const std::string& row : rows) std::printf("%s\n", row.c_str());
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

  std::vector<LayoutSetup> setups;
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
  Tally all_faults, all_white, all_paper, all_double, all_free, all_lost;
  std::vector<Group> lost_groups;
  std::vector<Group> t3_groups;  // issue 15's case
  long total_rows = 0;
  uint64_t seed = FLAGS_seed;
  auto run = [&](const LayoutSetup& setup, const CaseSpec& spec, const std::string& scenario) {
    const CaseResult r = wp::campaign::RunCase(setup, spec, BaseRunOptions());
    if (!r.error.empty()) {
      std::cerr << "fault_campaign_report: " << r.error << "\n";
      std::exit(1);
    }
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
      (spec.paper ? all_paper : all_white).Add(r.tally);
    } else {
      all_double.Add(r.tally);
    }
    if (r.worst_ratio > 1.0 || r.worst_sigma >= 5.0) {
      worst.push_back({r.worst_ratio, r.worst_sigma, spec.ToString(setup.layout), r.worst_row});
    }
  };
  for (const LayoutSetup& setup : setups) {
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
    if (n == 4) {
      // Each cable lost in turn, both maneuvers, the paper's error model.
      for (int cable = 0; cable < n; ++cable) {
        for (const std::string& m : maneuver_names) {
          Tally lost;
          for (int c = 0; c < FLAGS_lost_runs; ++c) {
            std::mt19937_64 rng(++seed * 7919);
            CaseSpec spec;
            spec.layout = setup.name;
            spec.maneuver = m;
            spec.seed = seed;
            spec.paper = true;
            FaultSpec f;
            f.kind = Kind::kLost;
            f.cable = cable;
            f.onset_s = 5.0 + 15.0 * std::uniform_real_distribution<double>(0, 1)(rng);
            spec.faults.push_back(f);
            const CaseResult r = wp::campaign::RunCase(setup, spec, BaseRunOptions());
            if (!r.error.empty()) {
              std::cerr << "fault_campaign_report: " << r.error << "\n";
              std::exit(1);
            }
            total_rows += r.tally.rows;
            lost.Add(r.tally);
            if (r.worst_ratio > 1.0 || r.worst_sigma >= 5.0)
              worst.push_back(
                  {r.worst_ratio, r.worst_sigma, spec.ToString(setup.layout), r.worst_row});
          }
          lost_groups.push_back({setup.name + ", " + setup.layout.transducers[cable].id +
                                     " lost, " + m + ", paper model",
                                 lost});
          all_lost.Add(lost);
        }
      }
      // Issue 15's case: T3 jumps 1.0 ft at 15 s on the crosscut and is
      // excluded for good; three cables carry the pose.
      for (int paper = 0; paper < 2; ++paper) {
        Tally t3;
        for (int c = 1; c <= FLAGS_t3_jump_runs; ++c) {
          CaseSpec spec;
          const std::string text = setup.name + " crosscut jump T3 15 1.0 seed " +
                                   std::to_string(c) + (paper ? " paper" : "");
          const wp::Status ps = wp::campaign::ParseCase(text, setup.layout, &spec);
          const CaseResult r =
              ps.ok() ? wp::campaign::RunCase(setup, spec, BaseRunOptions()) : CaseResult{};
          if (!ps.ok() || !r.error.empty()) {
            std::cerr << "fault_campaign_report: " << (ps.ok() ? r.error : ps.message()) << "\n";
            std::exit(1);
          }
          total_rows += r.tally.rows;
          t3.Add(r.tally);
          if (r.worst_ratio > 1.0 || r.worst_sigma >= 5.0)
            worst.push_back(
                {r.worst_ratio, r.worst_sigma, spec.ToString(setup.layout), r.worst_row});
        }
        t3_groups.push_back({setup.name + ", crosscut, T3 jumps 1.0 ft at 15 s, " +
                                 (paper ? "paper model" : "white noise"),
                             t3});
      }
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
    << (FLAGS_inclinometer ? ", each layout with a 0.1 deg inclinometer reading the level "
                             "machine's attitude"
                           : "")
    << (FLAGS_survey_sigma_ft > 0 ? ", the start height surveyed (1-sigma " +
                                        wp::ShortestRoundTrip(FLAGS_survey_sigma_ft) + " ft)"
                                  : std::string())
    << " (the paper-model rows told the 5 Hz hold). Row by row: trusted = ok or excluded; beyond "
       "HPL: the position error "
       "exceeds the row's HPL; beyond heading PL likewise; beyond 5 sigma: |error| / sigma >= 5 "
       "in x, y or heading; a wrong exclusion: a trusted row that uses a faulty cable (more than "
       "20 sigma off) while a healthy one is left out; available: trusted rows among those after "
       "the onset; detection delay: samples from the onset to the first row not ok.\n\n";
  o << "## Totals\n\n";
  TableHeader(o);
  TableRow(o, "single faults, all layouts", all_faults);
  TableRow(o, "... of which white noise", all_white);
  TableRow(o, "... of which the paper's error model", all_paper);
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
  o << "\n## Three cables left (issue 15)\n\n"
    << "Each cable of the nominal layout lost for good (no reading) at a random onset in 5-20 s, "
       "both maneuvers, the paper's error model, "
    << FLAGS_lost_runs
    << " runs each. The three-cable Cramer-Rao region: rows after the onset where the three "
       "cables left fix the pose within 2 sigma <= 0.25 ft and 3 deg at the truth "
       "(covariance_model.h); availability there = trusted rows among them.\n\n"
    << "| group | runs | rows after onset | in the Cramer-Rao region | trusted there | "
       "availability there | trusted rows beyond HPL | beyond heading PL | beyond 5 sigma | "
       "in the region: beyond a PL / 5 sigma |\n"
       "|---|---|---|---|---|---|---|---|---|---|\n";
  auto lost_row = [&](const std::string& title, const Tally& t) {
    o << "| " << title << " | " << t.cases << " | " << t.rows_after << " | " << t.cr_rows << " | "
      << t.cr_trusted << " | " << Pct(t.cr_trusted, t.cr_rows) << " pct | " << t.beyond_hpl << " | "
      << t.beyond_heading_pl << " | " << t.beyond_5_sigma << " | " << t.cr_beyond_pl << " / "
      << t.cr_beyond_5_sigma << " |\n";
  };
  for (const Group& g : lost_groups) lost_row(g.title, g.tally);
  lost_row("all", all_lost);
  o << "\nIssue 15's case (" << FLAGS_t3_jump_runs
    << " seeds each; replay one with --replay=\"nominal crosscut jump T3 15 1.0 seed 3\"): "
       "every row of the run counted; the region = the rows before the jump (four cables) and "
       "the rows after it in the three cables' Cramer-Rao region (as above). "
       "bench/three_cable_region.py recomputes the region on its own (no wirepose code).\n\n"
    << "| case | runs | rows | trusted | trusted pct of rows | rows in the region | region pct "
       "of rows | trusted there | trusted rows beyond a PL | beyond 5 sigma |\n"
       "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Group& g : t3_groups) {
    const Tally& t = g.tally;
    const long region = (t.rows - t.rows_after) + t.cr_rows;
    const long region_trusted = (t.trusted - t.trusted_after) + t.cr_trusted;
    o << "| " << g.title << " | " << t.cases << " | " << t.rows << " | " << t.trusted << " | "
      << Pct(t.trusted, t.rows) << " | " << region << " | " << Pct(region, t.rows) << " | "
      << region_trusted << " (" << Pct(region_trusted, region) << " pct) | "
      << t.beyond_hpl + t.beyond_heading_pl << " | " << t.beyond_5_sigma << " |\n";
  }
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
      "(white %s, paper %s) lost_cable_cr_availability_pct=%s lost_cable_beyond_pl=%ld "
      "lost_cable_beyond_5sigma=%ld "
      "double_beyond_pl=%ld fault_free_not_ok_pct=%s fault_free_alarms_per_sample=%.2g "
      "seconds=%.0f\n",
      total_rows, all_faults.beyond_hpl, all_faults.beyond_heading_pl,
      Pct(all_faults.beyond_5_sigma, all_faults.trusted).c_str(),
      Pct(all_white.beyond_5_sigma, all_white.trusted).c_str(),
      Pct(all_paper.beyond_5_sigma, all_paper.trusted).c_str(),
      Pct(all_lost.cr_trusted, all_lost.cr_rows).c_str(),
      all_lost.beyond_hpl + all_lost.beyond_heading_pl, all_lost.beyond_5_sigma,
      all_double.beyond_hpl + all_double.beyond_heading_pl,
      Pct(all_free.non_ok, all_free.rows).c_str(),
      static_cast<double>(all_free.alarm_events) / std::max<long>(1, all_free.rows), seconds);
  return 0;
}
