#include "layout_opt/layout_search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <nlopt.hpp>
#include <stdexcept>

#include "layout_opt/layout_design.h"

namespace wirepose {
namespace {

double SumOfViolations(const ConstraintValues& c) {
  double s = 0.0;
  for (double v : c.ToArray()) s += std::max(0.0, v);
  return s;
}

const char* ResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval_reached";
    case nlopt::FTOL_REACHED:
      return "ftol_reached";
    case nlopt::XTOL_REACHED:
      return "xtol_reached";
    case nlopt::MAXEVAL_REACHED:
      return "maxeval_reached";
    case nlopt::MAXTIME_REACHED:
      return "maxtime_reached";
    case nlopt::FAILURE:
      return "failure";
    case nlopt::INVALID_ARGS:
      return "invalid_args";
    case nlopt::OUT_OF_MEMORY:
      return "out_of_memory";
    case nlopt::ROUNDOFF_LIMITED:
      return "roundoff_limited";
    case nlopt::FORCED_STOP:
      return "forced_stop";
    default:
      return "unknown";
  }
}

// Evaluation bookkeeping shared by every NLopt callback: caches the last
// layout evaluated (NLopt asks for the objective and each constraint block
// separately at the same point), counts evaluations, keeps the best point and
// reports progress.
class SearchState {
 public:
  SearchState(const LayoutProblem& problem, const LayoutDesign& design,
              const LayoutEvaluator& evaluator, const LayoutSearchOptions& options)
      : problem_(problem), design_(design), evaluator_(evaluator), options_(options) {}

  void SetPoses(const std::vector<PoseSample>* poses) {
    poses_ = poses;
    cache_x_.clear();
    // The best point must be re-judged on the new pose set.
    if (!best_x_.empty()) {
      const std::vector<double> x = best_x_;
      best_x_.clear();
      Evaluate(x.data());
    }
  }
  void set_stage(const std::string& stage) { stage_ = stage; }

  const LayoutEvaluation& Evaluate(const double* x) {
    const int n = design_.num_variables();
    if (!cache_x_.empty() && std::equal(x, x + n, cache_x_.begin())) return cache_;
    cache_x_.assign(x, x + n);
    const Layout layout = design_.ToLayout(x, problem_.name);
    cache_ = evaluator_.Evaluate(layout, *poses_);
    ++evaluations_;
    const double violation = cache_.constraints.MaxViolation();
    if (IsBetter(cache_.worst_score, violation)) {
      best_x_ = cache_x_;
      best_worst_ = cache_.worst_score;
      best_violation_ = violation;
    }
    if (archive_enabled_)
      Archive(cache_x_,
              cache_.worst_score + options_.penalty_weight * SumOfViolations(cache_.constraints));
    if (options_.progress && options_.progress_every > 0 &&
        evaluations_ % options_.progress_every == 0)
      Report();
    return cache_;
  }
  double Penalised(const double* x) {
    const LayoutEvaluation& e = Evaluate(x);
    return e.worst_score + options_.penalty_weight * SumOfViolations(e.constraints);
  }
  void Report() const {
    if (!options_.progress) return;
    LayoutSearchProgress p;
    p.stage = stage_;
    p.evaluations = evaluations_;
    p.best_worst = best_worst_;
    p.violation = best_violation_;
    options_.progress(p);
  }

  // The archive of good, mutually distant points (local-stage starts): a
  // point enters when it is better than the worst kept and farther than
  // `archive_distance` (normalised by the bounds) from every better one.
  void EnableArchive(bool on) { archive_enabled_ = on; }
  std::vector<std::vector<double>> ArchivedPoints() const {
    std::vector<std::vector<double>> out;
    for (const auto& e : archive_) out.push_back(e.second);
    return out;
  }

  int evaluations() const { return evaluations_; }
  const std::vector<double>& best_x() const { return best_x_; }
  double best_worst() const { return best_worst_; }
  double best_violation() const { return best_violation_; }
  int num_variables() const { return design_.num_variables(); }
  size_t num_poses() const { return poses_->size(); }

 private:
  // Feasible beats infeasible; then the lower worst score (or violation).
  bool IsBetter(double worst, double violation) const {
    if (best_x_.empty()) return true;
    const double tol = options_.constraint_tolerance;
    const bool feasible = violation <= tol, best_feasible = best_violation_ <= tol;
    if (feasible != best_feasible) return feasible;
    if (feasible) return worst < best_worst_;
    return violation < best_violation_ || (violation == best_violation_ && worst < best_worst_);
  }

  void Archive(const std::vector<double>& x, double merit) {
    const size_t capacity = static_cast<size_t>(std::max(1, options_.local_starts));
    if (archive_.size() >= capacity && merit >= archive_.back().first) return;
    auto distance = [&](const std::vector<double>& a, const std::vector<double>& b) {
      double d2 = 0.0;
      for (size_t i = 0; i < a.size(); ++i) {
        const double w = design_.upper()[i] - design_.lower()[i];
        d2 += std::pow((a[i] - b[i]) / w, 2);
      }
      return std::sqrt(d2 / a.size());
    };
    for (size_t k = 0; k < archive_.size(); ++k) {
      if (distance(archive_[k].second, x) < kArchiveDistance) {
        if (merit >= archive_[k].first) return;  // a better neighbour is kept
        archive_.erase(archive_.begin() + k);    // replace the worse neighbour
        break;
      }
    }
    archive_.emplace_back(merit, x);
    std::sort(archive_.begin(), archive_.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    if (archive_.size() > capacity) archive_.pop_back();
  }
  static constexpr double kArchiveDistance = 0.1;

  bool archive_enabled_ = false;
  std::vector<std::pair<double, std::vector<double>>> archive_;
  const LayoutProblem& problem_;
  const LayoutDesign& design_;
  const LayoutEvaluator& evaluator_;
  const LayoutSearchOptions& options_;
  const std::vector<PoseSample>* poses_ = nullptr;
  std::string stage_;
  std::vector<double> cache_x_;
  LayoutEvaluation cache_;
  int evaluations_ = 0;
  std::vector<double> best_x_;
  double best_worst_ = std::numeric_limits<double>::infinity();
  double best_violation_ = std::numeric_limits<double>::infinity();
};

// ---- NLopt callbacks (C-style, data = SearchState*) ----
double PenalisedObjective(unsigned, const double* x, double* grad, void* data) {
  if (grad != nullptr) throw std::invalid_argument("layout search: gradients not provided");
  return static_cast<SearchState*>(data)->Penalised(x);
}
double WorstObjective(unsigned, const double* x, double* grad, void* data) {
  if (grad != nullptr) throw std::invalid_argument("layout search: gradients not provided");
  return static_cast<SearchState*>(data)->Evaluate(x).worst_score;
}
void FeasibilityConstraints(unsigned m, double* result, unsigned, const double* x, double* grad,
                            void* data) {
  if (grad != nullptr) throw std::invalid_argument("layout search: gradients not provided");
  const auto values = static_cast<SearchState*>(data)->Evaluate(x).constraints.ToArray();
  for (unsigned j = 0; j < m; ++j) result[j] = values[j];
}
// Epigraph form: x = (design, t).
double EpigraphObjective(unsigned n, const double* x, double* grad, void*) {
  if (grad != nullptr) {
    std::fill(grad, grad + n, 0.0);
    grad[n - 1] = 1.0;
  }
  return x[n - 1];
}
void EpigraphScores(unsigned m, double* result, unsigned n, const double* x, double* grad,
                    void* data) {
  if (grad != nullptr) throw std::invalid_argument("layout search: gradients not provided");
  const LayoutEvaluation& e = static_cast<SearchState*>(data)->Evaluate(x);
  for (unsigned k = 0; k < m; ++k) result[k] = e.scores[k].score - x[n - 1];
}

// Runs `body` and maps NLopt's exceptions to a status. roundoff_limited and
// forced_stop are not failures: the best point seen is kept.
template <typename F>
Status RunNlopt(const std::string& what, F body, std::string* result_name) {
  try {
    *result_name = ResultName(body());
    return Status::Ok();
  } catch (const nlopt::roundoff_limited&) {
    *result_name = "roundoff_limited";
    return Status::Ok();
  } catch (const nlopt::forced_stop&) {
    *result_name = "forced_stop";
    return Status::Ok();
  } catch (const std::invalid_argument& e) {
    *result_name = "invalid_argument";
    return InvalidArgument("layout search: NLopt " + what + ": invalid argument: " + e.what());
  } catch (const std::bad_alloc&) {
    *result_name = "out_of_memory";
    return Status(StatusCode::kInternal, "layout search: NLopt " + what + ": out of memory");
  } catch (const std::exception& e) {
    *result_name = "failure";
    return Status(StatusCode::kInternal, "layout search: NLopt " + what + ": failure: " + e.what());
  } catch (...) {
    *result_name = "failure";
    return Status(StatusCode::kInternal, "layout search: NLopt " + what + ": unknown error");
  }
}

Status GlobalStage(const LayoutDesign& design, const LayoutSearchOptions& options,
                   SearchState* state, std::string* result_name) {
  const std::string& name = options.global_algorithm;
  nlopt::algorithm algorithm;
  bool constrained = false;
  if (name == "crs2") {
    algorithm = nlopt::GN_CRS2_LM;
  } else if (name == "direct") {
    algorithm = nlopt::GN_DIRECT_L;
  } else if (name == "isres") {
    algorithm = nlopt::GN_ISRES;
    constrained = true;
  } else if (name == "ags") {
    algorithm = nlopt::GN_AGS;
  } else {
    return InvalidArgument("layout search: unknown global algorithm \"" + name +
                           "\" (crs2, direct, isres, ags, none)");
  }
  // NLopt refuses nonlinear constraints on CRS2 and DIRECT (it throws).
  constrained = constrained || options.global_native_constraints;
  const int budget = std::max(1, static_cast<int>(options.max_evals * options.global_fraction));
  return RunNlopt(
      "global stage (" + name + ")",
      [&]() {
        nlopt::srand(options.seed);
        nlopt::opt opt(algorithm, design.num_variables());
        opt.set_lower_bounds(design.lower());
        opt.set_upper_bounds(design.upper());
        if (constrained) {
          opt.set_min_objective(WorstObjective, state);
          opt.add_inequality_mconstraint(
              FeasibilityConstraints, state,
              std::vector<double>(ConstraintValues::kCount, options.constraint_tolerance));
        } else {
          opt.set_min_objective(PenalisedObjective, state);
        }
        opt.set_maxeval(budget);
        std::vector<double> x = design.Initial();
        double f = 0.0;
        return opt.optimize(x, f);
      },
      result_name);
}

Status LocalStage(const LayoutDesign& design, const LayoutSearchOptions& options,
                  const std::vector<double>& start, int budget, SearchState* state,
                  std::string* result_name) {
  if (options.local_algorithm == "none") {
    *result_name = "skipped";
    return Status::Ok();
  }
  if (options.local_algorithm != "cobyla")
    return InvalidArgument("layout search: unknown local algorithm \"" + options.local_algorithm +
                           "\" (cobyla, none)");
  const int n = design.num_variables();
  std::vector<double> x = start;
  const double t0 = state->Evaluate(start.data()).worst_score * 1.05 + 1e-6;
  x.push_back(t0);
  std::vector<double> lower = design.lower(), upper = design.upper(), step;
  lower.push_back(0.0);
  upper.push_back(std::max(10.0 * t0, 1.0) * 10.0);
  for (int i = 0; i < n; ++i) step.push_back(0.05 * (upper[i] - lower[i]));
  step.push_back(0.1 * t0);
  for (int i = 0; i <= n; ++i) x[i] = std::clamp(x[i], lower[i], upper[i]);
  const unsigned m = static_cast<unsigned>(state->num_poses());
  return RunNlopt(
      "local stage (cobyla)",
      [&]() {
        nlopt::opt opt(nlopt::LN_COBYLA, n + 1);
        opt.set_lower_bounds(lower);
        opt.set_upper_bounds(upper);
        opt.set_min_objective(EpigraphObjective, nullptr);
        opt.add_inequality_mconstraint(EpigraphScores, state, std::vector<double>(m, 1e-9));
        opt.add_inequality_mconstraint(
            FeasibilityConstraints, state,
            std::vector<double>(ConstraintValues::kCount, options.constraint_tolerance * 0.1));
        opt.set_initial_step(step);
        opt.set_maxeval(std::max(1, budget));
        opt.set_ftol_rel(1e-9);
        opt.set_xtol_rel(1e-9);
        double f = 0.0;
        return opt.optimize(x, f);
      },
      result_name);
}

// Index of the dense pose with the largest constraint violation (-1 if none).
int WorstConstraintPose(const LayoutEvaluator& evaluator, const Layout& layout,
                        const std::vector<PoseSample>& poses, double tolerance) {
  int worst = -1;
  double worst_v = tolerance;
  for (size_t k = 0; k < poses.size(); ++k) {
    const double v = evaluator.PoseConstraints(layout, poses[k].pose).MaxViolation();
    if (v > worst_v) {
      worst_v = v;
      worst = static_cast<int>(k);
    }
  }
  return worst;
}

}  // namespace

LayoutSearchResult SearchLayout(const LayoutProblem& problem, const LayoutSearchOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  LayoutSearchResult r;
  const LayoutDesign design(problem);
  const LayoutEvaluator evaluator(problem);
  r.initial_layout = InitialLayout(problem);
  r.searched_poses = SamplePoses(problem, std::max(2, options.search_poses_per_maneuver));
  r.dense_poses = SamplePoses(problem, std::max(2, options.dense_poses_per_maneuver));
  r.initial_dense = evaluator.Evaluate(r.initial_layout, r.dense_poses, true);
  if (design.num_variables() == 0) {
    r.status = InvalidArgument(problem.source +
                               ": every anchor and attachment is pinned: "
                               "nothing to search");
    return r;
  }

  SearchState state(problem, design, evaluator, options);
  state.SetPoses(&r.searched_poses);
  const std::vector<double> x0 = design.Initial();
  state.set_stage("initial");
  state.Evaluate(x0.data());

  state.EnableArchive(true);
  if (options.global_algorithm != "none") {
    state.set_stage("global");
    r.status = GlobalStage(design, options, &state, &r.global_result);
    state.Report();
    if (!r.status.ok()) return r;
  } else {
    r.global_result = "skipped";
  }
  r.global_evaluations = state.evaluations();

  const int remaining = std::max(0, options.max_evals - state.evaluations());
  const int first_budget = options.max_refinement_rounds > 0 ? remaining / 2 : remaining;
  const int round_budget =
      options.max_refinement_rounds > 0
          ? std::max(100, (remaining - first_budget) / options.max_refinement_rounds)
          : 0;
  // Local stage from the best few distinct points of the global stage.
  state.EnableArchive(false);
  std::vector<std::vector<double>> starts = state.ArchivedPoints();
  if (starts.empty()) starts.push_back(state.best_x());
  const int per_start = std::max(1, first_budget / static_cast<int>(starts.size()));
  for (size_t i = 0; i < starts.size(); ++i) {
    state.set_stage("local-" + std::to_string(i + 1));
    r.status = LocalStage(design, options, starts[i], per_start, &state, &r.local_result);
    state.Report();
    if (!r.status.ok()) return r;
  }

  // Dense-grid verification: add the worst dense pose back and search again.
  const double tol = options.constraint_tolerance;
  for (int round = 0;; ++round) {
    r.x = state.best_x();
    r.layout = design.ToLayout(r.x, problem.name + "-optimised");
    r.searched = evaluator.Evaluate(r.layout, r.searched_poses);
    r.dense = evaluator.Evaluate(r.layout, r.dense_poses, true);
    const bool score_agrees =
        r.dense.worst_score <= r.searched.worst_score * (1.0 + options.agreement_tolerance);
    const int bad_pose = WorstConstraintPose(evaluator, r.layout, r.dense_poses, tol);
    r.dense_agrees = score_agrees && bad_pose < 0;
    if (r.dense_agrees || round >= options.max_refinement_rounds) break;
    if (!score_agrees) {
      // The highest local maxima of the dense score above the searched worst.
      const double threshold = r.searched.worst_score * (1.0 + options.agreement_tolerance);
      std::vector<std::pair<double, int>> peaks;
      const auto& sc = r.dense.scores;
      for (size_t k = 0; k < sc.size(); ++k) {
        const bool left_ok = k == 0 || r.dense_poses[k - 1].maneuver != r.dense_poses[k].maneuver ||
                             sc[k - 1].score <= sc[k].score;
        const bool right_ok = k + 1 == sc.size() ||
                              r.dense_poses[k + 1].maneuver != r.dense_poses[k].maneuver ||
                              sc[k + 1].score <= sc[k].score;
        if (sc[k].score > threshold && left_ok && right_ok)
          peaks.emplace_back(sc[k].score, static_cast<int>(k));
      }
      std::sort(peaks.rbegin(), peaks.rend());
      for (int i = 0; i < static_cast<int>(peaks.size()) && i < options.poses_added_per_round; ++i)
        r.searched_poses.push_back(r.dense_poses[peaks[i].second]);
    }
    if (bad_pose >= 0) r.searched_poses.push_back(r.dense_poses[bad_pose]);
    state.SetPoses(&r.searched_poses);
    state.set_stage("refine-" + std::to_string(round + 1));
    r.status = LocalStage(design, options, state.best_x(), round_budget, &state, &r.local_result);
    state.Report();
    ++r.refinement_rounds;
    if (!r.status.ok()) return r;
  }
  r.feasible = r.dense.constraints.MaxViolation() <= tol &&
               WorstConstraintPose(evaluator, r.layout, r.dense_poses, tol) < 0;
  r.evaluations = state.evaluations();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Status valid = ValidateLayout(r.layout, problem.source);
  if (!valid.ok()) {
    r.status = Status(StatusCode::kInternal, "layout search: result invalid: " + valid.message());
    return r;
  }
  if (!r.feasible) {
    r.status =
        Status(StatusCode::kNotConverged, problem.source +
                                              ": no layout found that satisfies every constraint "
                                              "(violated on the dense grid: " +
                                              r.dense.constraints.Describe(tol) + ")");
  }
  return r;
}

}  // namespace wirepose
