// wirepose_layout: layout design. Searches anchor and attachment positions
// for the smallest worst-case pose error along the maneuvers of a layout
// problem (docs/LAYOUT.md), inside the mine's constraints.
//
//   wirepose_layout --problem=P.json --out=L.json --report=R.svg [--seed=N] [--max_evals=N]
//
// Writes the layout file (FORMATS.md) and an SVG report, each atomically;
// progress goes to stderr; the last stdout line is exactly
//   worst_position_ft=X worst_heading_deg=Y
// (the optimised layout's worst 2-sigma bounds on the dense verification grid,
// as scored by the objective: with the one-transducer-lost and sample-rate
// options when the problem turns them on). Every other printed length carries
// the problem's unit in its key (position_ft=...).
//
// Exit status: 0 when the layout meets the problem's targets (worst score
// <= 1), 2 when it does not (the layout and report are still written: they are
// the best found; one line on stderr says which target is missed and by how
// much), 1 on bad input or a failed search (nothing written).
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "estimator/layout.h"
#include "layout_opt/layout_problem.h"
#include "layout_opt/layout_report.h"
#include "layout_opt/layout_search.h"
#include "layout_opt/layout_verify.h"

DEFINE_string(problem, "", "layout problem JSON (docs/LAYOUT.md)");
DEFINE_string(out, "", "layout JSON to write (FORMATS.md)");
DEFINE_string(report, "", "SVG report to write (empty: none)");
DEFINE_uint32(seed, 1, "random seed of the global stage: the same seed gives the same layout");
DEFINE_int32(max_evals, 20000, "layout evaluations, all stages together");
DEFINE_string(global, "crs2",
              "global stage: crs2 (GN_CRS2_LM, penalised), direct (GN_DIRECT_L, penalised), "
              "isres (GN_ISRES, constrained) or none");
DEFINE_int32(search_poses, 40, "poses searched per maneuver (evenly in time)");
DEFINE_int32(dense_poses, 1000, "poses per maneuver of the dense verification grid");
DEFINE_bool(verify, true, "Monte Carlo of the optimised layout (Gauss-Newton and PoseEstimator)");
DEFINE_int32(mc_draws, 200, "Monte Carlo draws per pose (Gauss-Newton fit)");
DEFINE_int32(estimator_draws, 20, "Monte Carlo runs through PoseEstimator (0: skip)");
DEFINE_bool(progress, true, "progress lines on stderr");

namespace {

const char kUsage[] =
    "layout design: anchor and attachment positions with the smallest worst-case error.\n"
    "  wirepose_layout --problem=P.json --out=L.json --report=R.svg [--seed=N] [--max_evals=N]\n"
    "  exit 0: targets met; 2: targets missed (the best layout is still written); 1: error";

int Fail(const std::string& message) {
  std::cerr << "wirepose_layout: " << message << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_layout", kUsage, &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_problem.empty()) return Fail("--problem is required (see --help)");
  if (FLAGS_out.empty()) return Fail("--out is required (see --help)");
  // Both outputs are checked before the search, so a bad --report never leaves
  // --out written alone.
  for (const std::string* out : {&FLAGS_out, &FLAGS_report}) {
    if (out->empty()) continue;
    const wirepose::Status check = wirepose::CheckOutputPath(*out);
    if (!check.ok()) return Fail(check.message());
  }
  if (FLAGS_max_evals < 10) return Fail("--max_evals must be >= 10");
  if (FLAGS_search_poses < 2 || FLAGS_dense_poses < 2)
    return Fail("--search_poses and --dense_poses must be >= 2");
  if (FLAGS_mc_draws < 2 || FLAGS_estimator_draws < 0)
    return Fail("--mc_draws must be >= 2 and --estimator_draws >= 0");

  wirepose::LayoutProblem problem;
  wirepose::Status s = wirepose::LoadLayoutProblem(FLAGS_problem, &problem);
  if (!s.ok()) return Fail(s.message());

  wirepose::LayoutSearchOptions options;
  options.seed = FLAGS_seed;
  options.max_evals = FLAGS_max_evals;
  options.global_algorithm = FLAGS_global;
  options.search_poses_per_maneuver = FLAGS_search_poses;
  options.dense_poses_per_maneuver = FLAGS_dense_poses;
  if (FLAGS_progress) {
    options.progress = [](const wirepose::LayoutSearchProgress& p) {
      std::fprintf(stderr, "wirepose_layout: %-9s evaluations=%d best_worst=%.5f violation=%.3g\n",
                   p.stage.c_str(), p.evaluations, p.best_worst, p.violation);
    };
  }
  const wirepose::LayoutSearchResult result = wirepose::SearchLayout(problem, options);
  if (!result.status.ok()) return Fail(result.status.message());
  if (!result.dense_agrees)
    std::fprintf(stderr,
                 "wirepose_layout: warning: after %d dense-grid rounds the dense worst score "
                 "%.4f still exceeds the searched %.4f (try more --max_evals or --search_poses)\n",
                 result.refinement_rounds, result.dense.worst_score, result.searched.worst_score);

  wirepose::VerifyResult verify;
  if (FLAGS_verify) {
    wirepose::VerifyOptions vo;
    vo.rate_hz = problem.objective.sample_rate_hz;
    vo.draws = FLAGS_mc_draws;
    vo.estimator_draws = FLAGS_estimator_draws;
    vo.estimator_vertices = FLAGS_estimator_draws > 0;
    vo.seed = FLAGS_seed;
    if (FLAGS_progress) std::fprintf(stderr, "wirepose_layout: Monte Carlo verification\n");
    verify = wirepose::VerifyLayout(problem, result.layout, vo);
    if (!verify.status.ok()) return Fail("verification: " + verify.status.message());
  }

  std::string svg;
  if (!FLAGS_report.empty())
    svg = wirepose::LayoutReportSvg(problem, result, FLAGS_verify ? &verify : nullptr);
  s = wirepose::SaveLayout(result.layout, FLAGS_out);
  if (!s.ok()) return Fail(s.message());
  if (!FLAGS_report.empty()) {
    s = wirepose::WriteFileAtomically(FLAGS_report, svg);
    if (!s.ok()) return Fail(s.message());
  }

  const double ft_per_unit = wirepose::MetersPerUnit(problem.units) / 0.3048;
  const std::string u = wirepose::LengthUnitName(problem.units);
  const char* uc = u.c_str();
  std::printf(
      "search: %d evaluations (%d global), %.2f s, %d dense-grid rounds, global=%s local=%s\n",
      result.evaluations, result.global_evaluations, result.seconds, result.refinement_rounds,
      result.global_result.c_str(), result.local_result.c_str());
  std::printf("nominal:   worst_score=%.4f position_%s=%.4f heading_deg=%.3f\n",
              result.initial_dense.worst_score, uc, result.initial_dense.worst_position,
              wirepose::RadToDeg(result.initial_dense.worst_heading_rad));
  std::printf(
      "optimised: worst_score=%.4f position_%s=%.4f heading_deg=%.3f guaranteed_position_%s=%.4f "
      "guaranteed_heading_deg=%.3f constraints_violated=%s dense_agrees=%d\n",
      result.dense.worst_score, uc, result.dense.worst_position,
      wirepose::RadToDeg(result.dense.worst_heading_rad), uc,
      result.dense.worst_guaranteed_position,
      wirepose::RadToDeg(result.dense.worst_guaranteed_heading_rad),
      result.dense.constraints.Describe(options.constraint_tolerance).c_str(),
      result.dense_agrees ? 1 : 0);
  if (FLAGS_verify) {
    std::printf(
        "monte_carlo: poses=%d predicted_position_%s=%.4f measured_position_%s=%.4f "
        "predicted_heading_deg=%.3f measured_heading_deg=%.3f vertex_position_%s=%.4f "
        "vertex_heading_deg=%.3f\n",
        verify.poses, uc, verify.predicted_position_2sigma, uc,
        verify.gauss_newton.mc_position_2sigma,
        wirepose::RadToDeg(verify.predicted_heading_2sigma_rad),
        wirepose::RadToDeg(verify.gauss_newton.mc_heading_2sigma_rad), uc,
        verify.gauss_newton.vertex_position,
        wirepose::RadToDeg(verify.gauss_newton.vertex_heading_rad));
    if (verify.estimator_run) {
      const auto& n = verify.estimator.by_status;
      std::printf(
          "pose_estimator_check: samples=%d ok=%d excluded=%d alarm=%d invalid=%d "
          "position_2sigma_%s=%.4f heading_2sigma_deg=%.3f\n",
          verify.estimator.samples, n[0], n[1], n[2], n[3], uc, verify.estimator.mc_position_2sigma,
          wirepose::RadToDeg(verify.estimator.mc_heading_2sigma_rad));
    }
  }
  std::printf("worst_position_ft=%.4f worst_heading_deg=%.4f\n",
              result.dense.worst_position * ft_per_unit,
              wirepose::RadToDeg(result.dense.worst_heading_rad));
  std::fflush(stdout);
  // The target: score = max(bound / target) over the poses (and the options
  // the problem turns on); above 1 it is missed.
  if (!(result.dense.worst_score <= 1.0)) {
    const wirepose::ObjectiveSpec& ob = problem.objective;
    std::fprintf(stderr,
                 "wirepose_layout: target missed: worst score %.3f > 1 (position bound %.4f %s "
                 "against the target %.4g %s, heading bound %.3f deg against %.4g deg%s); the "
                 "best layout found is written (exit status 2)\n",
                 result.dense.worst_score, result.dense.worst_position, uc, ob.target_position, uc,
                 wirepose::RadToDeg(result.dense.worst_heading_rad), ob.target_heading_deg,
                 ob.one_transducer_lost || ob.sample_rate_error || ob.fault_target > 0
                     ? ", with the problem's one-lost / sample-rate / fault terms"
                     : "");
    return 2;
  }
  return 0;
}
