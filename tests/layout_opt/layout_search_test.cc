#include "layout_opt/layout_search.h"

#include <gtest/gtest.h>

#include "layout_opt/layout_verify.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SourcePath;

LayoutProblem Reference() {
  LayoutProblem p;
  Status s = LoadLayoutProblem(SourcePath("data/layout_problems/ic9254_reference.json"), &p);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return p;
}

// A short search: small grids and budget keep the test at about a second.
LayoutSearchOptions Short() {
  LayoutSearchOptions o;
  o.max_evals = 1500;
  o.search_poses_per_maneuver = 12;
  o.dense_poses_per_maneuver = 150;
  o.max_refinement_rounds = 2;
  o.local_starts = 2;
  o.seed = 7;
  return o;
}

TEST(LayoutSearch, ShortSearchImprovesOnNominalAndSatisfiesConstraints) {
  const LayoutProblem p = Reference();
  const LayoutSearchResult r = SearchLayout(p, Short());
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_TRUE(r.feasible);
  EXPECT_LE(r.dense.constraints.MaxViolation(), 1e-6);
  // Nominal: about 0.26 ft / 2.9 deg, score 5.8 (issue 6); even a short
  // search must at least halve it.
  EXPECT_GT(r.initial_dense.worst_score, 5.0);
  EXPECT_LT(r.dense.worst_score, 0.5 * r.initial_dense.worst_score);
  // The layout respects the regions: anchors at x <= 8 inside the entry and
  // the seam, attachments on the body's top (z = 3.5).
  for (const Anchor& a : r.layout.anchors) {
    EXPECT_LE(a.xyz_local.x(), 8.0);
    EXPECT_LE(std::abs(a.xyz_local.y()), 10.0);
    EXPECT_GE(a.xyz_local.z(), 0.0);
    EXPECT_LE(a.xyz_local.z(), 6.0);
  }
  for (const Attachment& m : r.layout.attachments) EXPECT_DOUBLE_EQ(m.xyz_machine.z(), 3.5);
  EXPECT_LE(r.evaluations, Short().max_evals + 2 * 100 + 10);
  // The dense grid's verdict matches its own numbers.
  EXPECT_EQ(r.dense_agrees,
            r.dense.worst_score <= r.searched.worst_score * (1 + Short().agreement_tolerance));
}

TEST(LayoutSearch, SameSeedSameLayout) {
  const LayoutProblem p = Reference();
  const LayoutSearchResult a = SearchLayout(p, Short());
  const LayoutSearchResult b = SearchLayout(p, Short());
  ASSERT_TRUE(a.status.ok() && b.status.ok());
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

TEST(LayoutSearch, NloptExceptionBecomesStatus) {
  const LayoutProblem p = Reference();
  LayoutSearchOptions o = Short();
  // NLopt 2.7.1 refuses nonlinear constraints on CRS2: add_inequality_mconstraint
  // throws std::invalid_argument ("invalid algorithm for constraints"), which
  // must come back as a status, not cross the library boundary.
  o.global_native_constraints = true;
  LayoutSearchResult r = SearchLayout(p, o);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("NLopt"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("constraints"), std::string::npos) << r.status.message();
  o.global_native_constraints = false;
  o.global_algorithm = "simplex";
  r = SearchLayout(p, o);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("unknown global algorithm"), std::string::npos);
}

TEST(LayoutSearch, IsresGlobalStageRuns) {
  const LayoutProblem p = Reference();
  LayoutSearchOptions o = Short();
  o.global_algorithm = "isres";
  const LayoutSearchResult r = SearchLayout(p, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_LT(r.dense.worst_score, r.initial_dense.worst_score);
}

TEST(LayoutSearch, NothingToSearchIsAnError) {
  LayoutProblem p = Reference();
  for (auto& a : p.anchors) a.region.min = a.region.max = a.initial;
  for (auto& m : p.attachments) m.region.min = m.region.max = m.initial;
  const LayoutSearchResult r = SearchLayout(p, Short());
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
}

TEST(LayoutVerify, MonteCarloMatchesCovarianceOnNominal) {
  const LayoutProblem p = Reference();
  VerifyOptions o;
  o.rate_hz = 1.0;
  o.draws = 60;
  o.estimator_draws = 0;
  o.estimator_vertices = false;
  const VerifyResult v = VerifyLayout(p, InitialLayout(p), o);
  ASSERT_TRUE(v.status.ok()) << v.status.ToString();
  // The fit is efficient: measured / predicted 2-sigma is 1 on average
  // (sampling noise of 60 draws: a few pct).
  EXPECT_NEAR(v.gauss_newton.mc_mean_ratio_position, 1.0, 0.1);
  EXPECT_NEAR(v.gauss_newton.mc_mean_ratio_heading, 1.0, 0.1);
  EXPECT_NEAR(v.predicted_position_2sigma, 0.26, 0.01);  // issue 6 figure
  // The non-linear fit's worst vertex error is close to the linearised bound
  // (within 20 pct at these cable lengths) and positive.
  EXPECT_GT(v.gauss_newton.vertex_position, 0.8 * v.predicted_guaranteed_position);
  EXPECT_LT(v.gauss_newton.vertex_position, 1.2 * v.predicted_guaranteed_position);
}

}  // namespace
}  // namespace wirepose
