// Fault campaign: random single faults, pairs of simultaneous faults and
// fault-free runs on the IC 9254 reference maneuvers, judged row by row
// against the estimator's protection levels and covariance (issue 18,
// bench/fault_campaign_report.cc writes docs/FAULT_CAMPAIGN.md; the worst
// cases replay in tests/simulator/fault_campaign_test.cc).
//
// Readings: the cable model at the true pose plus white Gaussian noise of
// each transducer's sigma, or the paper's error model through the simulator
// (its 5 Hz hold told to the estimator). Faults are generated here, on the
// readings, not by the simulator: jump (a constant offset), drift (a rate),
// stuck (the reading freezes at its value at the onset), snapped (a constant
// reading), from the onset to the end of the run. Sizes in feet (ft/s) are
// converted to the layout's unit, and so are the maneuvers (SCENARIO.md,
// feet).
//
//   campaign::LayoutSetup setup;
//   campaign::LoadSetup("nominal", WIREPOSE_SOURCE_DIR, &setup);
//   campaign::CaseSpec spec;
//   campaign::ParseCase("nominal advance drift T1 18.2 -0.097 seed 5", setup.layout, &spec);
//   campaign::CaseResult r = campaign::RunCase(setup, spec, {});
//   // r.tally.beyond_hpl: trusted rows whose position error exceeds the HPL
#ifndef WIREPOSE_SIMULATOR_FAULT_CAMPAIGN_H_
#define WIREPOSE_SIMULATOR_FAULT_CAMPAIGN_H_

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "simulator/maneuver.h"

namespace wirepose {
namespace campaign {

// kLost: the reading is missing from the onset (a cable lost for good: the
// three-cable availability campaign of issue 15).
enum class Kind { kJump, kDrift, kStuck, kSnapped, kLost };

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

  // "nominal advance drift T1 18.20 -0.097 seed 5 [paper]": the replay text.
  std::string ToString(const Layout& layout) const;
};

struct Tally {
  long cases = 0, rows = 0, rows_after = 0, trusted = 0, trusted_after = 0;
  long beyond_hpl = 0, beyond_heading_pl = 0, beyond_5_sigma = 0, wrong_exclusion = 0;
  long cases_beyond_pl = 0, cases_beyond_5_sigma = 0;
  long non_ok = 0;          // rows not ok
  long alarm_events = 0;    // rows not ok after an ok row (the decisions that raised them)
  std::vector<int> delays;  // samples from onset to the first non-ok row (detected cases)
  long undetected_cases = 0;
  double worst_ratio = 0.0;  // max over trusted rows of max(e/hpl, e_h/hdg_pl)
  // Rows after the onset where the cables left (all but the faulty ones) fix
  // the pose within 2 sigma <= 0.25 ft and 3 deg at the truth (their
  // Cramer-Rao bound, covariance_model.h), and those of them trusted.
  long cr_rows = 0, cr_trusted = 0;
  long cr_beyond_pl = 0, cr_beyond_5_sigma = 0;  // trusted rows in the region beyond a PL / 5 sigma

  void Add(const Tally& o);
};

struct CaseResult {
  std::string error;  // non-empty when the case could not run (bad layout, simulator)
  Tally tally;
  double worst_ratio = 0.0;
  double worst_sigma = 0.0;
  std::string worst_row;
};

struct LayoutSetup {
  std::string name;
  Layout layout;
  double ft = 1.0;  // layout units per foot
};

// How a case runs.
struct RunOptions {
  PoseEstimatorOptions estimator;  // the base options
  // Tell the estimator how white the errors are (white_error_fraction 1 for
  // white noise, 0 for the paper model's static errors), as a user who knows
  // the sensors would.
  bool tell_whiteness = true;
  // Declare a 0.1 deg inclinometer in the layout (SCENARIO.md) and feed it
  // the level machine's attitude with that noise (seeded from the case), so
  // the estimator models the attitude instead of taking the seam as flat.
  bool inclinometer = false;
  std::vector<std::string>* rows = nullptr;  // when set: one text line per row (replay)
};

const char* KindName(Kind kind);
bool ParseKind(const std::string& name, Kind* kind);
// The size class of the report's tables ("0.1-0.3 ft", ...).
std::string SizeClass(const FaultSpec& fault);

// Loads data/layouts/ic9254_<name>.json under `source_dir`.
Status LoadSetup(const std::string& name, const std::string& source_dir, LayoutSetup* setup);
// The text of CaseSpec::ToString without its layout word, or with it (the
// first word must then be setup's name): "advance drift T1 18.2 -0.097 [KIND
// CABLE ONSET SIZE] seed N [paper]".
Status ParseCase(const std::string& text, const Layout& layout, CaseSpec* spec);
// One case, row by row.
CaseResult RunCase(const LayoutSetup& setup, const CaseSpec& spec, const RunOptions& run);
// A random fault as the campaign draws it: kind uniform, cable uniform, onset
// uniform in [2, duration - 5] s, jump 0.03-1.5 ft and drift 0.003-0.1 ft/s
// log-uniform with either sign, snapped reading 0-5 ft.
FaultSpec RandomFault(std::mt19937_64* rng, int num_transducers, const Maneuver& maneuver);

}  // namespace campaign
}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_FAULT_CAMPAIGN_H_
