// SearchLayout: the placement of anchors and attachments with the smallest
// worst-case error along the maneuvers, inside the mine's constraints.
//
// The minimax problem  min_x max_k score_k(x)  s.t. c_j(x) <= 0
// (layout_objective.h) is solved in two NLopt stages (Debian's NLopt 2.7.1):
//  1. Global: a bounds-only algorithm on the penalised objective
//     max_k score_k(x) + penalty * sum_j max(0, c_j(x))  (GN_CRS2_LM by default;
//     GN_DIRECT_L also works; CRS2 and DIRECT refuse nonlinear constraints),
//     or GN_ISRES with the constraints passed as such.
//  2. Local: LN_COBYLA on the epigraph form  min t  s.t. score_k(x) - t <= 0
//     for every searched pose k and c_j(x) <= 0,
//     with t 5 pct above its worst score (NLopt's minimax recipe), from each of
//     the best few mutually distant points the global stage visited. COBYLA needs
//     no gradients: the geometric constraints are lengths of cable inside a
//     pillar or a box, continuous but not smooth, so gradient methods (SLSQP,
//     MMA) would need care at their kinks.
//  3. Verification: the result is evaluated on a pose grid far denser than the
//     searched one; while the dense worst case exceeds the searched one (or a
//     constraint fails between searched poses), the worst dense pose is added
//     to the searched set and stage 2 runs again.
// The search is seeded (nlopt::srand) and deterministic. NLopt's exceptions
// are caught here and come back as a Status; the best point seen is kept
// whatever NLopt reports.
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_SEARCH_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_SEARCH_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "layout_opt/layout_objective.h"
#include "layout_opt/layout_problem.h"

namespace wirepose {

struct LayoutSearchProgress {
  std::string stage;        // "global", "local", "refine-N"
  int evaluations = 0;      // layout evaluations so far, all stages
  double best_worst = 0.0;  // worst score of the best layout so far
  double violation = 0.0;   // its largest constraint violation
};

struct LayoutSearchOptions {
  uint32_t seed = 1;             // NLopt's random seed (global stage)
  int max_evals = 20000;         // layout evaluations, all stages together
  double global_fraction = 0.6;  // share of max_evals for the global stage
  // "crs2" (GN_CRS2_LM, penalised), "direct" (GN_DIRECT_L, penalised),
  // "isres" (GN_ISRES, constrained), "ags" (GN_AGS, penalised; meant for few
  // variables), or "none" (start the local stage at the initial layout).
  std::string global_algorithm = "crs2";
  // Pass the constraints to the global algorithm as NLopt constraints (with
  // the worst score as objective) instead of the penalty. ISRES always does;
  // NLopt 2.7.1 throws std::invalid_argument for CRS2 and DIRECT.
  bool global_native_constraints = false;
  // "cobyla" (LN_COBYLA on the epigraph form) or "none".
  std::string local_algorithm = "cobyla";
  // Local runs, each from one of the best mutually distant points of the
  // global stage (the budget is shared among them).
  int local_starts = 4;
  int search_poses_per_maneuver = 40;   // poses searched (evenly in time)
  int dense_poses_per_maneuver = 1000;  // verification grid
  int max_refinement_rounds = 6;        // dense-grid rounds after the first local stage
  int poses_added_per_round = 4;        // highest dense-grid peaks added per round
  double agreement_tolerance = 0.005;   // dense worst may exceed searched by this (relative)
  double penalty_weight = 10.0;         // per unit of violation (global stage)
  double constraint_tolerance = 1e-6;   // a constraint <= this counts as satisfied
  // Called about every `progress_every` evaluations and at each stage's end.
  std::function<void(const LayoutSearchProgress&)> progress;
  int progress_every = 2000;
};

struct LayoutSearchResult {
  Status status;
  Layout initial_layout;                   // the problem's starting (nominal) layout
  Layout layout;                           // the best layout found
  std::vector<double> x;                   // its design vector (LayoutDesign order)
  std::vector<PoseSample> searched_poses;  // final searched set (with added poses)
  std::vector<PoseSample> dense_poses;
  LayoutEvaluation searched;       // best layout on the searched poses
  LayoutEvaluation dense;          // best layout on the dense grid (with guaranteed)
  LayoutEvaluation initial_dense;  // initial layout on the dense grid
  bool feasible = false;           // every constraint holds on the dense grid
  bool dense_agrees = false;       // dense worst within tolerance of the searched
  int evaluations = 0;
  int global_evaluations = 0;
  int refinement_rounds = 0;  // local re-runs after adding dense poses
  double seconds = 0.0;
  std::string global_result;  // NLopt's result code (or the exception caught)
  std::string local_result;
};

LayoutSearchResult SearchLayout(const LayoutProblem& problem,
                                const LayoutSearchOptions& options = {});

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_SEARCH_H_
