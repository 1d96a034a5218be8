#include "layout_opt/layout_verify.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "estimator/pose_estimator.h"
#include "estimator/robust_fit.h"
#include "layout_opt/layout_objective.h"
#include "simulator/sensor_model.h"

namespace wirepose {
namespace {

// The library's least-squares pose fit of every cable, from `start` (the
// true pose: verification measures the error about it, not the search).
Pose2 LeastSquaresPose(RobustFit* solver, const std::vector<uint8_t>& all,
                       const Eigen::VectorXd& readings, const Pose2& start) {
  RobustFit::Options o;
  o.max_iterations = 20;
  const RobustFit::Result r = solver->Solve(readings, all, start, o);
  return r.ok ? r.pose : Pose2(NAN, NAN, NAN);
}

Eigen::Vector3d PoseError(const Pose2& estimate, const Pose2& truth) {
  return Eigen::Vector3d(estimate.x - truth.x, estimate.y - truth.y,
                         WrapAngle(estimate.heading_rad - truth.heading_rad));
}

// Per-pose second moments of the errors, and the figures drawn from them.
struct Moments {
  std::vector<Eigen::Matrix3d> sum_sq;
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  explicit Moments(size_t n)
      : sum_sq(n, Eigen::Matrix3d::Zero()), sum(n, Eigen::Vector3d::Zero()), count(n, 0) {}
  void Add(size_t k, const Eigen::Vector3d& e) {
    sum_sq[k] += e * e.transpose();
    sum[k] += e;
    ++count[k];
  }
};

void Summarise(const Moments& m, const std::vector<PoseCovarianceResult>& predicted,
               VerifyFigures* f) {
  double ratio_p = 0, ratio_h = 0;
  int used = 0;
  for (size_t k = 0; k < m.count.size(); ++k) {
    if (m.count[k] < 2 || !predicted[k].ok) continue;
    const double n = m.count[k];
    const Eigen::Vector3d mean = m.sum[k] / n;
    const Eigen::Matrix3d cov = (m.sum_sq[k] - n * mean * mean.transpose()) / (n - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov.topLeftCorner<2, 2>());
    const double pos = 2.0 * std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
    const double head = 2.0 * std::sqrt(std::max(0.0, cov(2, 2)));
    f->mc_position_2sigma = std::max(f->mc_position_2sigma, pos);
    f->mc_heading_2sigma_rad = std::max(f->mc_heading_2sigma_rad, head);
    ratio_p += pos / predicted[k].position_bound_2sigma;
    ratio_h += head / predicted[k].heading_bound_2sigma_rad;
    ++used;
  }
  if (used > 0) {
    f->mc_mean_ratio_position = ratio_p / used;
    f->mc_mean_ratio_heading = ratio_h / used;
  }
}

void TrackMax(const Eigen::Vector3d& e, double* pos, double* head) {
  *pos = std::max(*pos, e.head<2>().norm());
  *head = std::max(*head, std::abs(e[2]));
}

}  // namespace

VerifyResult VerifyLayout(const LayoutProblem& problem, const Layout& layout,
                          const VerifyOptions& options) {
  VerifyResult r;
  r.status = ValidateLayout(layout, "verify");
  if (!r.status.ok()) return r;
  if (!(options.rate_hz > 0) || options.draws < 2) {
    r.status = InvalidArgument("verify: rate_hz must be > 0 and draws >= 2");
    return r;
  }
  const int m = layout.num_transducers();
  const LayoutEvaluator evaluator(problem);
  std::vector<PoseSample> poses;
  std::vector<int> first_of_maneuver;
  for (size_t i = 0; i < problem.maneuvers.size(); ++i) {
    const ManeuverPath& path = problem.maneuvers[i];
    first_of_maneuver.push_back(static_cast<int>(poses.size()));
    const int n = static_cast<int>(std::floor(path.duration() * options.rate_hz + 1e-9));
    for (int k = 0; k <= n; ++k) {
      PoseSample s;
      s.maneuver = static_cast<int>(i);
      s.t = k / options.rate_hz;
      s.pose = path.PoseAt(s.t);
      poses.push_back(s);
    }
  }
  r.poses = static_cast<int>(poses.size());

  std::vector<PoseCovarianceResult> predicted;
  std::vector<Eigen::VectorXd> truth_readings(poses.size());
  for (size_t k = 0; k < poses.size(); ++k) {
    predicted.push_back(PoseCovariance(layout, poses[k].pose));
    if (!predicted.back().ok) {
      r.status =
          Status(StatusCode::kDegenerate,
                 "verify: the cables cannot fix the pose at t=" + std::to_string(poses[k].t) +
                     " s of maneuver " + problem.maneuvers[poses[k].maneuver].name());
      return r;
    }
    r.predicted_position_2sigma =
        std::max(r.predicted_position_2sigma, predicted.back().position_bound_2sigma);
    r.predicted_heading_2sigma_rad =
        std::max(r.predicted_heading_2sigma_rad, predicted.back().heading_bound_2sigma_rad);
    const PoseScore g = evaluator.ScorePose(layout, poses[k], /*with_guaranteed=*/true);
    r.predicted_guaranteed_position =
        std::max(r.predicted_guaranteed_position, g.guaranteed_position);
    r.predicted_guaranteed_heading_rad =
        std::max(r.predicted_guaranteed_heading_rad, g.guaranteed_heading_rad);
    PredictReadings(layout, poses[k].pose, &truth_readings[k]);
  }
  Eigen::VectorXd sigma(m);
  for (int i = 0; i < m; ++i) sigma[i] = layout.transducers[i].sigma;
  RobustFit solver(layout);
  const std::vector<uint8_t> all(m, 1);
  const double eps = problem.transducer.accuracy;
  const long num_vertices = 1L << m;
  auto vertex_error = [&](long v) {
    Eigen::VectorXd e(m);
    for (int i = 0; i < m; ++i) e[i] = ((v >> i) & 1) ? eps : -eps;
    return e;
  };

  // The least-squares fit alone: Monte Carlo and vertices.
  {
    SimRandom rng(options.seed);
    Moments moments(poses.size());
    VerifyFigures& f = r.gauss_newton;
    Eigen::VectorXd readings(m);
    for (size_t k = 0; k < poses.size(); ++k) {
      for (int d = 0; d < options.draws; ++d) {
        for (int i = 0; i < m; ++i) readings[i] = truth_readings[k][i] + sigma[i] * rng.Gaussian();
        const Eigen::Vector3d e =
            PoseError(LeastSquaresPose(&solver, all, readings, poses[k].pose), poses[k].pose);
        moments.Add(k, e);
        TrackMax(e, &f.mc_max_position_error, &f.mc_max_heading_error_rad);
        ++f.samples;
      }
      for (long v = 0; v < num_vertices; ++v) {
        const Eigen::Vector3d e = PoseError(
            LeastSquaresPose(&solver, all, truth_readings[k] + vertex_error(v), poses[k].pose),
            poses[k].pose);
        TrackMax(e, &f.vertex_position, &f.vertex_heading_rad);
        ++f.samples;
      }
    }
    Summarise(moments, predicted, &f);
  }

  // The real estimator, sample by sample along each maneuver.
  if (options.estimator_draws > 0 || options.estimator_vertices) {
    PoseEstimator estimator(layout);
    if (!estimator.status().ok()) {
      r.status = estimator.status();
      return r;
    }
    r.estimator_run = true;
    SimRandom rng(options.seed + 1);
    Moments moments(poses.size());
    VerifyFigures& f = r.estimator;
    double clock = 0.0;  // the estimator's time: strictly increasing over runs
    // One run along every maneuver; `error_of` gives the length errors of pose k.
    auto run = [&](auto error_of, bool monte_carlo) {
      for (size_t mi = 0; mi < first_of_maneuver.size(); ++mi) {
        estimator.Reset();
        clock += 100.0;
        const size_t begin = first_of_maneuver[mi];
        const size_t end =
            mi + 1 < first_of_maneuver.size() ? first_of_maneuver[mi + 1] : poses.size();
        for (size_t k = begin; k < end; ++k) {
          const Eigen::VectorXd readings = truth_readings[k] + error_of(k);
          const PoseReport& rep = estimator.Update(clock + poses[k].t, readings);
          ++f.samples;
          if (rep.status != PoseStatus::kOk) ++f.non_ok;
          ++f.by_status[static_cast<int>(rep.status)];
          if (rep.status == PoseStatus::kInvalid) continue;
          const Eigen::Vector3d e = PoseError(rep.pose, poses[k].pose);
          if (monte_carlo) {
            moments.Add(k, e);
            TrackMax(e, &f.mc_max_position_error, &f.mc_max_heading_error_rad);
          } else {
            TrackMax(e, &f.vertex_position, &f.vertex_heading_rad);
          }
        }
        clock += poses[end - 1].t;
      }
    };
    for (int d = 0; d < options.estimator_draws; ++d) {
      run(
          [&](size_t) {
            Eigen::VectorXd e(m);
            for (int i = 0; i < m; ++i) e[i] = sigma[i] * rng.Gaussian();
            return e;
          },
          true);
    }
    if (options.estimator_vertices) {
      for (long v = 0; v < num_vertices; ++v) run([&](size_t) { return vertex_error(v); }, false);
    }
    Summarise(moments, predicted, &f);
  }
  r.status = Status::Ok();
  return r;
}

}  // namespace wirepose
