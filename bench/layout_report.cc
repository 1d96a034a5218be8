// layout_report: the figures of docs/LAYOUT.md.
//
//   build/bin/layout_report [--seeds=5] [--max_evals=20000] [--variant_seeds=3]
//       [--figures_dir=docs/figures]
//
// 1. The nominal layout of SCENARIO.md scored by the objective (the check of
//    the objective against issue 6's 0.26 ft / 2.9 deg).
// 2. The reference problem (4 transducers) searched with --seeds seeds: worst
//    case, time, evaluations, spread across seeds.
// 3. The global stage compared at the same budget (seed 1): CRS2, ISRES,
//    DIRECT, and COBYLA alone from the nominal layout.
// 4. 5 and 6 transducers with the one-transducer-lost worst case in the
//    objective, against the 4-transducer optimum with one lost.
// 5. Monte Carlo (Gauss-Newton fit and PoseEstimator) of the best 4-transducer
//    layout, measured beside predicted.
// Writes the SVG reports of the best 4- and 6-transducer layouts to
// --figures_dir (layout_reference.svg, layout_reference_6t.svg) when given.
#include "layout_opt/layout_report.h"

#include <gflags/gflags.h>
#include <glog/logging.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "layout_opt/layout_objective.h"
#include "layout_opt/layout_problem.h"
#include "layout_opt/layout_search.h"
#include "layout_opt/layout_verify.h"

DEFINE_int32(seeds, 5, "seeds of the reference search");
DEFINE_int32(variant_seeds, 3, "seeds of the 5- and 6-transducer searches");
DEFINE_int32(max_evals, 20000, "evaluations per search");
DEFINE_string(figures_dir, "", "where to write layout_reference*.svg (empty: nowhere)");
DEFINE_bool(compare_algorithms, true, "run section 3");

namespace {

using namespace wirepose;

LayoutProblem Load(const std::string& name) {
  LayoutProblem p;
  Status s =
      LoadLayoutProblem(std::string(WIREPOSE_SOURCE_DIR) + "/data/layout_problems/" + name, &p);
  if (!s.ok()) LOG(FATAL) << s.ToString();
  return p;
}

// The layout's bounds with and without "one transducer lost" on the dense grid.
struct Bounds {
  double position = 0, heading_deg = 0, lost_position = 0, lost_heading_deg = 0;
};
Bounds Score(LayoutProblem problem, const Layout& layout) {
  const std::vector<PoseSample> poses = SamplePoses(problem, 1000);
  Bounds b;
  problem.objective.one_transducer_lost = false;
  {
    const LayoutEvaluator ev(problem);
    const LayoutEvaluation e = ev.Evaluate(layout, poses);
    b.position = e.worst_position;
    b.heading_deg = RadToDeg(e.worst_heading_rad);
  }
  problem.objective.one_transducer_lost = true;
  {
    const LayoutEvaluator ev(problem);
    const LayoutEvaluation e = ev.Evaluate(layout, poses);
    b.lost_position = e.worst_position;
    b.lost_heading_deg = RadToDeg(e.worst_heading_rad);
  }
  return b;
}

LayoutSearchResult Run(const LayoutProblem& p, uint32_t seed, const std::string& global) {
  LayoutSearchOptions o;
  o.seed = seed;
  o.max_evals = FLAGS_max_evals;
  o.global_algorithm = global;
  return SearchLayout(p, o);
}

void PrintRun(const char* label, const LayoutSearchResult& r) {
  std::printf("| %s | %s | %.4f | %.4f | %.3f | %d | %.1f | %d | %s | %d |\n", label,
              r.status.ok() ? "ok" : r.status.ToString().c_str(), r.dense.worst_score,
              r.dense.worst_position, RadToDeg(r.dense.worst_heading_rad), r.evaluations, r.seconds,
              r.refinement_rounds, r.dense.constraints.Describe(1e-6).c_str(),
              r.dense_agrees ? 1 : 0);
}

void WriteFigure(const LayoutProblem& p, const LayoutSearchResult& r, const VerifyResult* v,
                 const std::string& name) {
  if (FLAGS_figures_dir.empty()) return;
  const std::string path = FLAGS_figures_dir + "/" + name;
  Status s = WriteFileAtomically(path, LayoutReportSvg(p, r, v));
  if (!s.ok())
    LOG(ERROR) << s.ToString();
  else
    std::printf("wrote %s\n", path.c_str());
}

const char kHeader[] =
    "| run | status | worst score | worst position (ft) | worst heading (deg) | evaluations | "
    "seconds | dense rounds | violated | dense agrees "
    "|\n|---|---|---|---|---|---|---|---|---|---|\n";

}  // namespace

int main(int argc, char** argv) {
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);

  // 1. Nominal.
  const LayoutProblem ref = Load("ic9254_reference.json");
  const Layout nominal = InitialLayout(ref);
  {
    const LayoutEvaluator ev(ref);
    const LayoutEvaluation e = ev.Evaluate(nominal, SamplePoses(ref, 1000), true);
    std::printf("## 1. Nominal layout (SCENARIO.md), dense grid 2 x 1000 poses\n");
    std::printf(
        "worst position bound %.4f ft, worst heading bound %.3f deg, score %.3f, "
        "guaranteed (|e| <= %.4f ft) %.4f ft / %.3f deg, constraints violated: %s\n\n",
        e.worst_position, RadToDeg(e.worst_heading_rad), e.worst_score, ref.transducer.accuracy,
        e.worst_guaranteed_position, RadToDeg(e.worst_guaranteed_heading_rad),
        e.constraints.Describe(1e-6).c_str());
  }

  // 2. Seeds.
  std::printf("## 2. Reference problem, 4 transducers, crs2 + cobyla, %d evaluations\n%s",
              FLAGS_max_evals, kHeader);
  LayoutSearchResult best;
  double lo = 1e300, hi = 0;
  for (int seed = 1; seed <= FLAGS_seeds; ++seed) {
    LayoutSearchResult r = Run(ref, seed, "crs2");
    PrintRun(("seed " + std::to_string(seed)).c_str(), r);
    if (!r.status.ok()) continue;
    lo = std::min(lo, r.dense.worst_score);
    hi = std::max(hi, r.dense.worst_score);
    if (best.layout.anchors.empty() || r.dense.worst_score < best.dense.worst_score) best = r;
  }
  std::printf("\nspread over seeds: (max - min) / min = %.2f pct\n", 100.0 * (hi - lo) / lo);
  for (const Anchor& a : best.layout.anchors)
    std::printf("best %s = (%.3f, %.3f, %.3f) local\n", a.id.c_str(), a.xyz_local.x(),
                a.xyz_local.y(), a.xyz_local.z());
  for (const Attachment& m : best.layout.attachments)
    std::printf("best %s = (%.3f, %.3f, %.3f) machine\n", m.id.c_str(), m.xyz_machine.x(),
                m.xyz_machine.y(), m.xyz_machine.z());
  std::printf("best guaranteed (|e| <= %.4f ft): %.4f ft / %.3f deg\n\n", ref.transducer.accuracy,
              best.dense.worst_guaranteed_position,
              RadToDeg(best.dense.worst_guaranteed_heading_rad));

  // 3. Algorithms.
  if (FLAGS_compare_algorithms) {
    std::printf("## 3. Global stage at the same budget (seed 1)\n%s", kHeader);
    for (const char* g : {"crs2", "isres", "direct", "none"}) PrintRun(g, Run(ref, 1, g));
    std::printf("\n");
  }

  // 5 (before 4, to give the figure its Monte Carlo rows). Monte Carlo.
  VerifyOptions vo;
  VerifyResult v = VerifyLayout(ref, best.layout, vo);
  std::printf(
      "## 5. Monte Carlo of the best 4-transducer layout (%d poses at 5 Hz; "
      "%d Gauss-Newton draws per pose, %d PoseEstimator runs; error box +-%.4f ft)\n",
      v.poses, vo.draws, vo.estimator_draws, ref.transducer.accuracy);
  if (!v.status.ok()) {
    std::printf("failed: %s\n", v.status.ToString().c_str());
  } else {
    std::printf("| quantity | predicted | Gauss-Newton | PoseEstimator |\n|---|---|---|---|\n");
    std::printf("| worst 2-sigma position (ft) | %.4f | %.4f | %.4f |\n",
                v.predicted_position_2sigma, v.gauss_newton.mc_position_2sigma,
                v.estimator.mc_position_2sigma);
    std::printf("| worst 2-sigma heading (deg) | %.3f | %.3f | %.3f |\n",
                RadToDeg(v.predicted_heading_2sigma_rad),
                RadToDeg(v.gauss_newton.mc_heading_2sigma_rad),
                RadToDeg(v.estimator.mc_heading_2sigma_rad));
    std::printf("| mean measured / predicted, position | 1 | %.3f | %.3f |\n",
                v.gauss_newton.mc_mean_ratio_position, v.estimator.mc_mean_ratio_position);
    std::printf("| mean measured / predicted, heading | 1 | %.3f | %.3f |\n",
                v.gauss_newton.mc_mean_ratio_heading, v.estimator.mc_mean_ratio_heading);
    std::printf("| largest single Monte Carlo error, position (ft) | | %.4f | %.4f |\n",
                v.gauss_newton.mc_max_position_error, v.estimator.mc_max_position_error);
    std::printf("| error-box vertices, position (ft) | %.4f | %.4f | %.4f |\n",
                v.predicted_guaranteed_position, v.gauss_newton.vertex_position,
                v.estimator.vertex_position);
    std::printf("| error-box vertices, heading (deg) | %.3f | %.3f | %.3f |\n",
                RadToDeg(v.predicted_guaranteed_heading_rad),
                RadToDeg(v.gauss_newton.vertex_heading_rad),
                RadToDeg(v.estimator.vertex_heading_rad));
    std::printf("| PoseEstimator samples not ok | | | %d of %d |\n\n", v.estimator.non_ok,
                v.estimator.samples);
  }
  WriteFigure(ref, best, v.status.ok() ? &v : nullptr, "layout_reference.svg");

  // 4. Variants.
  std::printf("## 4. What extra transducers buy (one-transducer-lost objective for 5 and 6)\n");
  std::printf(
      "| layout | all-in position (ft) | all-in heading (deg) | one lost position (ft) | "
      "one lost heading (deg) |\n|---|---|---|---|---|\n");
  const Bounds b4 = Score(ref, best.layout);
  std::printf("| 4 transducers, optimised all-in | %.4f | %.3f | %.4f | %.3f |\n", b4.position,
              b4.heading_deg, b4.lost_position, b4.lost_heading_deg);
  std::vector<std::pair<std::string, LayoutSearchResult>> variant_runs;
  for (const char* file : {"ic9254_reference_5t.json", "ic9254_reference_6t.json"}) {
    const LayoutProblem p = Load(file);
    LayoutSearchResult vbest;
    std::string runs;
    for (int seed = 1; seed <= FLAGS_variant_seeds; ++seed) {
      LayoutSearchResult r = Run(p, seed, "crs2");
      char buf[160];
      std::snprintf(buf, sizeof(buf), "seed %d: score %.3f (%s, %.1f s, agrees %d); ", seed,
                    r.dense.worst_score, r.status.ok() ? "ok" : "failed", r.seconds,
                    r.dense_agrees ? 1 : 0);
      runs += buf;
      if (r.status.ok() &&
          (vbest.layout.anchors.empty() || r.dense.worst_score < vbest.dense.worst_score))
        vbest = r;
    }
    if (vbest.layout.anchors.empty()) {
      std::printf("| %s | no feasible run | | | |\n", file);
      continue;
    }
    const Bounds b = Score(p, vbest.layout);
    std::printf("| %d transducers, optimised one-lost | %.4f | %.3f | %.4f | %.3f |\n",
                vbest.layout.num_transducers(), b.position, b.heading_deg, b.lost_position,
                b.lost_heading_deg);
    std::printf("|   runs: %s | | | | |\n", runs.c_str());
    variant_runs.emplace_back(file, vbest);
    if (vbest.layout.num_transducers() == 6)
      WriteFigure(p, vbest, nullptr, "layout_reference_6t.svg");
  }
  for (const auto& [file, r] : variant_runs) {
    std::printf("%s best:", file.c_str());
    for (const Anchor& a : r.layout.anchors)
      std::printf(" %s=(%.2f, %.2f, %.2f)", a.id.c_str(), a.xyz_local.x(), a.xyz_local.y(),
                  a.xyz_local.z());
    for (const Attachment& m : r.layout.attachments)
      std::printf(" %s=(%.2f, %.2f, %.2f)", m.id.c_str(), m.xyz_machine.x(), m.xyz_machine.y(),
                  m.xyz_machine.z());
    std::printf("\n");
  }
  return 0;
}
