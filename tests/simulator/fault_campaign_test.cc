// The integrity campaign's worst cases (docs/FAULT_CAMPAIGN.md, issue 18),
// replayed through simulator/fault_campaign.h: each must keep every trusted
// row within its protection levels and never trust a pose that uses a faulty
// cable while leaving out a healthy one. Before the sound exclusion, the
// dual-fault levels and the weak-geometry passages these cases walked the
// pose away as `excluded` (the first: 67 ft under a 1.9 ft HPL, issue 18).
#include "simulator/fault_campaign.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace wirepose {
namespace campaign {
namespace {

LayoutSetup Load(const std::string& name) {
  LayoutSetup s;
  const Status st = LoadSetup(name, WIREPOSE_SOURCE_DIR, &s);
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

CaseResult RunText(const std::string& text) {
  const std::string name = text.substr(0, text.find(' '));
  const LayoutSetup setup = Load(name);
  CaseSpec spec;
  const Status s = ParseCase(text, setup.layout, &spec);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.ToString(setup.layout).substr(0, name.size()), name);
  return RunCase(setup, spec, RunOptions());
}

// Two faults at once can conspire to make a healthy cable look faulty (two
// drifts on the cables of one attachment look like that attachment moving):
// no estimator can then avoid leaving out the healthy one, only bound the
// result, so those cases check the protection levels alone.
void ExpectIntegrity(const std::string& text, bool single_fault = true) {
  const CaseResult r = RunText(text);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.tally.beyond_hpl, 0) << text << ": " << r.worst_row;
  EXPECT_EQ(r.tally.beyond_heading_pl, 0) << text << ": " << r.worst_row;
  if (single_fault) {
    EXPECT_EQ(r.tally.wrong_exclusion, 0) << text;
  }
  EXPECT_GT(r.tally.rows, 300) << text;
}

// Issue 18's worst case: T1 drifting at -0.097 ft/s from 18.2 s on the
// advance; the estimator used to isolate the healthy T2 with the predicted
// pose and walk 67 ft as `excluded`.
TEST(FaultCampaign, SlowDriftIsNotExcludedWrongly) {
  for (int seed : {1, 2, 3}) {
    ExpectIntegrity("nominal advance drift T1 18.2 -0.097 seed " + std::to_string(seed));
  }
}

// A slow drift through the crosscut's weak geometry (T1 and T2 unverifiable
// near heading 79 deg) slid the fit onto another exact solution of the other
// three cables: 28 deg off, reported `ok`.
TEST(FaultCampaign, WeakGeometryPassageIsChecked) {
  ExpectIntegrity("nominal crosscut drift T2 52.97 -0.03992726877980574 seed 20261407");
  ExpectIntegrity("nominal crosscut drift T1 47.75 0.029035315227016387 seed 20261463");
}

// A drift that makes four readings consistent at the 180 deg mirror pose 60 s
// into an alarm: the hold released on the coasted pre-alarm track (its
// covariance by then vouched for anything).
TEST(FaultCampaign, LongHoldIsNotReleasedOnAMirrorPose) {
  ExpectIntegrity("nominal advance drift T3 17.89 0.048753458711943955 seed 20261562 paper");
}

// Two faults at once (IC 9254's roof fall): two drifts on the cables of one
// attachment made the healthy T5 look faulty; a jump and a snapped cable left
// three cables that later slid to another branch; two stuck drums.
TEST(FaultCampaign, TwoFaultsStayWithinTheProtectionLevels) {
  ExpectIntegrity(
      "five_in advance drift T2 46.27 0.08573515724902822 drift T4 46.33 -0.09906418599200263 "
      "seed 20261996",
      false);
  ExpectIntegrity(
      "five_in crosscut jump T1 30.83 1.21869705685769 snapped T2 32.28 2.4046247223074326 seed "
      "20261989",
      false);
  ExpectIntegrity("six_in advance stuck T1 27.99 0 stuck T6 29.27 0 seed 20262468", false);
  ExpectIntegrity("five_in crosscut stuck T1 47.41 0 stuck T2 48.27 0 seed 20261997", false);
}

// A small random campaign (the report's generator, other seeds than the
// report's): every trusted row within both protection levels.
TEST(FaultCampaign, RandomSingleFaultsStayWithinTheProtectionLevels) {
  for (const char* name : {"nominal", "five_in", "six_in"}) {
    const LayoutSetup setup = Load(name);
    std::mt19937_64 rng(77);
    Tally total;
    for (int c = 0; c < 24; ++c) {
      CaseSpec spec;
      spec.layout = name;
      spec.maneuver = c % 2 ? "crosscut" : "advance";
      spec.seed = 1000 + c;
      Maneuver m;
      Maneuver::Reference(spec.maneuver, &m);
      spec.faults.push_back(RandomFault(&rng, setup.layout.num_transducers(), m));
      const CaseResult r = RunCase(setup, spec, RunOptions());
      ASSERT_TRUE(r.error.empty()) << r.error;
      EXPECT_EQ(r.tally.beyond_hpl + r.tally.beyond_heading_pl, 0)
          << spec.ToString(setup.layout) << ": " << r.worst_row;
      total.Add(r.tally);
    }
    EXPECT_EQ(total.cases, 24);
    EXPECT_GT(total.trusted, 0);
  }
}

// Issue 15's case: T3 jumps 1.0 ft at 15 s on the crosscut and is excluded
// for good; three cables carry the pose. Every row where the three cables fix
// the pose within the paper's budget (2 sigma <= 0.25 ft and 3 deg at the
// truth: the Cramer-Rao region) is trusted, none beyond a protection level
// or 5 sigma. Before the branch rule every row from heading 66.8 deg on was a
// held alarm (67 pct of the rows usable). The region holds 82.5 pct of the
// rows (bench/three_cable_region.py, an independent computation: 302 of
// 366); where the geometry only misses the budget the track coasts, so the
// branch is kept and the rows the fit's bound puts back within it are
// trusted: 80.8 pct over 50 seeds (docs/FAULT_CAMPAIGN.md), at least 82 pct
// on each of these three.
TEST(FaultCampaign, ThreeCablesCarryThePoseWhereTheirGeometryAllows) {
  for (int seed : {3, 4, 5}) {
    const CaseResult r = RunText("nominal crosscut jump T3 15 1.0 seed " + std::to_string(seed));
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.tally.cr_trusted, 0.95 * r.tally.cr_rows) << seed;
    EXPECT_GT(r.tally.cr_rows, 200) << seed;
    EXPECT_EQ(r.tally.beyond_hpl + r.tally.beyond_heading_pl, 0) << seed << ": " << r.worst_row;
    EXPECT_EQ(r.tally.beyond_5_sigma, 0) << seed << ": " << r.worst_row;
    EXPECT_GE(r.tally.trusted, 0.82 * r.tally.rows) << seed;
  }
}

// Each cable of the nominal layout lost for good, both maneuvers, the
// paper's error model (static errors): availability in the three-cable
// Cramer-Rao region and integrity. Without the geometry limit the crosscut's
// end gave trusted rows 20-30 sigma off (T1 or T2 lost).
TEST(FaultCampaign, EachCableLostInTurn) {
  const LayoutSetup setup = Load("nominal");
  Tally total;
  for (int cable = 0; cable < 4; ++cable) {
    for (const char* m : {"advance", "crosscut"}) {
      for (int seed = 0; seed < 3; ++seed) {
        CaseSpec spec;
        spec.layout = "nominal";
        spec.maneuver = m;
        spec.seed = 500 + 10 * cable + seed;
        spec.paper = true;
        FaultSpec f;
        f.kind = Kind::kLost;
        f.cable = cable;
        f.onset_s = 6.0 + 4.0 * seed;
        spec.faults.push_back(f);
        const CaseResult r = RunCase(setup, spec, RunOptions());
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_EQ(r.tally.beyond_hpl + r.tally.beyond_heading_pl, 0)
            << spec.ToString(setup.layout) << ": " << r.worst_row;
        EXPECT_EQ(r.tally.beyond_5_sigma, 0) << spec.ToString(setup.layout) << ": " << r.worst_row;
        total.Add(r.tally);
      }
    }
  }
  EXPECT_GT(total.cr_rows, 5000);
  EXPECT_GE(total.cr_trusted, 0.95 * total.cr_rows);
}

// A replayed case on one of the shipped layouts, with or without the
// inclinometer: it must stay within 5 sigma and inside its levels.
void ExpectWithinFiveSigmaAndLevels(const std::string& text, bool inclinometer) {
  const LayoutSetup setup = Load(text.substr(0, text.find(' ')));
  CaseSpec spec;
  ASSERT_TRUE(ParseCase(text, setup.layout, &spec).ok()) << text;
  RunOptions options;
  options.inclinometer = inclinometer;
  const CaseResult r = RunCase(setup, spec, options);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.tally.beyond_5_sigma, 0) << r.worst_row;
  EXPECT_EQ(r.tally.beyond_hpl, 0) << r.worst_row;
  EXPECT_LT(r.worst_sigma, 5.0) << r.worst_row;
}

// Was a known gap (docs/ERROR_ANALYSIS.md, "Faults with an inclinometer"):
// with the inclinometer declared, the cables' view of the height
// (SeamAttitude::RefineZ, five or more cables) took in a drifting cable that
// sees z, and with white errors the height, whose variance never fell below
// one sample's, followed it half way every sample into the floor model's
// reference: the pose ended 27 sigma off (14.3 in, under a 15.2 in HPL) once
// T5 was excluded. With white errors and a measured attitude the height's
// variance now averages over samples (a Kalman update), so a drift shows in
// the residuals instead: the same case stays within 5 sigma, as on the
// planar model (3.3 sigma).
TEST(FaultCampaign, InclinometerHeightDoesNotFollowADrift) {
  const std::string text = "six_in advance drift T5 40.52 -0.07661481166076019 seed 20266074";
  ExpectWithinFiveSigmaAndLevels(text, false);
  ExpectWithinFiveSigmaAndLevels(text, true);
}

// A height the refit cannot reconcile with the floor model is undone: under
// the paper's static errors a stuck T5 (the cable that sees z best) went
// into the height, then a healthy pair was excluded and the pose ended
// 20 sigma off, 1.48 x its HPL. Now the refit with that height and the
// height's prior term fails its chi-square, z is put back, and the stuck
// cable is left to the tests: within 5 sigma and inside the levels.
TEST(FaultCampaign, InclinometerHeightIsUndoneWhenTheRefitDisagrees) {
  ExpectWithinFiveSigmaAndLevels("six_in crosscut stuck T5 55.90 0 seed 20267353 paper", true);
}

TEST(FaultCampaign, CaseTextRoundTripsAndBadTextIsRefused) {
  const LayoutSetup setup = Load("nominal");
  CaseSpec spec;
  ASSERT_TRUE(
      ParseCase("nominal crosscut jump T3 15 1 stuck T1 20 0 seed 7 paper", setup.layout, &spec)
          .ok());
  EXPECT_EQ(spec.ToString(setup.layout),
            "nominal crosscut jump T3 15.00 1 stuck T1 20.00 0 seed 7 paper");
  EXPECT_FALSE(ParseCase("nominal sideways seed 1", setup.layout, &spec).ok());
  EXPECT_FALSE(ParseCase("nominal advance jump T9 1 1", setup.layout, &spec).ok());
  EXPECT_FALSE(ParseCase("nominal advance wobble T1 1 1", setup.layout, &spec).ok());
  EXPECT_FALSE(ParseCase("nominal advance seed", setup.layout, &spec).ok());
}

}  // namespace
}  // namespace campaign
}  // namespace wirepose
