// Time and heap allocations per sample of the stateful PoseEstimator::Update
// (fit + covariance + checks + isolation + protection level) for 4, 8 and 24
// cables (the 24 of the UWB dataset's layout, data/layouts/uwb_planar_rbl.json,
// clean and with one 10-sigma outlier per sample), beside the IC 9254 closed
// form alone; and the nominal 4 cables on a tilted seam (the 3-D model: a
// layout with an inclinometer, readings of the full pose and the
// inclinometer's roll and pitch each sample). Allocations are counted by
// replacing the global operator new in this binary.
//
//   build/bin/estimator_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/closed_form.h"
#include "estimator/covariance_model.h"
#include "estimator/layout.h"
#include "estimator/pose3.h"
#include "estimator/pose_estimator.h"
#include "simulator/seam.h"

namespace {
std::atomic<long long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace wirepose {
namespace {

// A slow back-and-forth motion inside the SCENARIO.md limits (peak 0.31 ft/s,
// 0.9 deg/s), so the run can last as long as the benchmark wants.
Pose2 TruePose(double t) {
  return Pose2(25.0 + 10.0 * std::sin(0.031 * t), 1.0 * std::sin(0.017 * t),
               DegToRad(15.0) * std::sin(0.011 * t));
}

// The UWB layout's room is 7 m x 6 m: a slow motion around its centre (peak
// 0.025 m/s, 0.17 deg/s: inside the estimator's default limits).
Pose2 TruePoseUwb(double t) {
  return Pose2(0.8 * std::sin(0.031 * t), 0.6 * std::sin(0.017 * t),
               DegToRad(15.0) * std::sin(0.011 * t));
}

Layout NominalLayout() {
  Layout layout;
  LoadLayout(std::string(WIREPOSE_SOURCE_DIR) + "/data/layouts/ic9254_nominal.json", &layout);
  return layout;
}

// Eight cables: the nominal four plus four from two more anchors to two more
// attachments (a fixed, well-conditioned choice).
Layout EightCableLayout() {
  Layout layout = NominalLayout();
  layout.anchors.push_back({"A3", {-2.0, -8.0, 1.0}});
  layout.anchors.push_back({"A4", {-2.0, 8.0, 5.5}});
  layout.attachments.push_back({"M11", {20.0, 5.5, 3.0}});
  layout.attachments.push_back({"M12", {20.0, -5.5, 1.0}});
  int k = 5;
  for (int a : {2, 3})
    for (int b : {2, 3}) {
      Transducer t = layout.transducers[0];
      t.id = "T" + std::to_string(k++);
      t.anchor = a;
      t.attachment = b;
      t.calibration.reset();
      layout.transducers.push_back(t);
    }
  return layout;
}

Layout UwbLayout() {
  Layout layout;
  LoadLayout(std::string(WIREPOSE_SOURCE_DIR) + "/data/layouts/uwb_planar_rbl.json", &layout);
  return layout;
}

std::vector<Eigen::VectorXd> MakeReadings(const Layout& layout, int samples,
                                          Pose2 (*true_pose)(double) = TruePose) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 1);
  std::vector<Eigen::VectorXd> out(samples);
  for (int k = 0; k < samples; ++k) {
    PredictReadings(layout, true_pose(0.2 * k), &out[k]);
    for (int i = 0; i < layout.num_transducers(); ++i)
      out[k][i] += layout.transducers[i].sigma * noise(rng);
  }
  return out;
}

// The 3-D seam: a constant gradient through the anchors' floor (so the
// estimator's floor model for z is exact) steep enough, and falling the
// right way, for the machine at heading 0 to rest at 2 deg roll and -3 deg
// pitch (3.6 deg falling towards 213.7 deg). TruePose's heading swings
// +-15 deg, which turns the slope under the machine, so its roll and pitch
// change a little at every sample (roll 1.2 to 2.7 deg, pitch -3.4 to -2.4
// deg over the run) and the estimator tilts its attachments anew each time.
SeamFloor TiltedSeam(const Layout& layout) {
  // At heading 0 the footprint plane's slopes are the floor's gradient:
  // pitch = atan(-dh/dx), roll = atan(dh/dy cos(pitch)) (simulator/seam.h).
  const double pitch = DegToRad(-3.0), roll = DegToRad(2.0);
  const double dh_dx = -std::tan(pitch), dh_dy = std::tan(roll) / std::cos(pitch);
  // h = -tan(slope) (x cos(dir) + y sin(dir)).
  SeamOptions o;
  o.kind = SeamKind::kGradient;
  o.slope_deg = RadToDeg(std::atan(std::hypot(dh_dx, dh_dy)));
  o.direction_deg = RadToDeg(std::atan2(-dh_dy, -dh_dx));
  SeamFloor floor;
  const Status s = SeamFloor::Create(o, layout.units, &floor);
  if (!s.ok()) std::abort();
  return floor;
}

// Readings of the full pose on `floor` (PredictReadings3) with the layout's
// sigmas, and the inclinometer's roll and pitch with its sigma.
void MakeReadings3(const Layout& layout, const SeamFloor& floor, int samples,
                   std::vector<Eigen::VectorXd>* readings,
                   std::vector<AttitudeReading>* attitudes) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 1);
  readings->assign(samples, Eigen::VectorXd());
  attitudes->assign(samples, AttitudeReading());
  const double sigma_deg = layout.inclinometer->sigma_deg;
  for (int k = 0; k < samples; ++k) {
    const Pose3 truth = floor.PoseOn(TruePose(0.2 * k));
    PredictReadings3(layout, truth, &(*readings)[k]);
    for (int i = 0; i < layout.num_transducers(); ++i)
      (*readings)[k][i] += layout.transducers[i].sigma * noise(rng);
    (*attitudes)[k].roll_deg =
        RadToDeg(truth.roll_rad) + layout.inclinometer->roll_offset_deg + sigma_deg * noise(rng);
    (*attitudes)[k].pitch_deg =
        RadToDeg(truth.pitch_rad) + layout.inclinometer->pitch_offset_deg + sigma_deg * noise(rng);
  }
}

// `dropped` >= 0: that cable's readings are missing. `outlier_sigmas` > 0:
// at every sample one cable (cycling through them) reads that many sigmas
// long, so every sample runs the leave-one-out identification.
// `seam3`: the layout has an inclinometer; readings and attitudes of the
// full pose on TiltedSeam (true_pose is then TruePose).
void RunUpdate(benchmark::State& state, const Layout& layout, int dropped,
               Pose2 (*true_pose)(double) = TruePose, double outlier_sigmas = 0.0,
               bool seam3 = false) {
  constexpr int kSamples = 20000;
  std::vector<Eigen::VectorXd> readings;
  // All missing (the plain Update) unless seam3.
  std::vector<AttitudeReading> attitudes(kSamples);
  if (seam3)
    MakeReadings3(layout, TiltedSeam(layout), kSamples, &readings, &attitudes);
  else
    readings = MakeReadings(layout, kSamples, true_pose);
  if (dropped >= 0)
    for (auto& r : readings) r[dropped] = std::nan("");
  const int n = layout.num_transducers();
  if (outlier_sigmas > 0) {
    for (int k = 0; k < kSamples; ++k) {
      const int i = (7 * k) % n;
      readings[k][i] += outlier_sigmas * layout.transducers[i].sigma;
    }
  }
  const PoseStatus expected =
      dropped >= 0 || outlier_sigmas > 0 ? PoseStatus::kExcluded : PoseStatus::kOk;
  PoseEstimator estimator(layout);
  int k = 0;
  // Warm up (the first samples size buffers and settle the track).
  for (; k < 50; ++k) estimator.Update(0.2 * k, readings[k], attitudes[k]);
  // Samples whose status is not `expected` or whose attitude source is not
  // the inclinometer (seam3) / planar.
  long long not_ok = 0, samples = 0;
  // Allocations inside Update only (not the benchmark's own, e.g. while
  // timing is paused for a reset).
  long long allocations = 0;
  for (auto _ : state) {
    if (k == kSamples) {
      state.PauseTiming();
      estimator.Reset();
      k = 0;
      state.ResumeTiming();
    }
    const long long allocations_before = g_allocations.load(std::memory_order_relaxed);
    const PoseReport& r = seam3 ? estimator.Update(0.2 * k, readings[k], attitudes[k])
                                : estimator.Update(0.2 * k, readings[k]);
    allocations += g_allocations.load(std::memory_order_relaxed) - allocations_before;
    benchmark::DoNotOptimize(r.pose.x);
    not_ok += r.status != expected || r.attitude_source != (seam3 ? AttitudeSource::kInclinometer
                                                                  : AttitudeSource::kPlanar);
    ++samples;
    ++k;
  }
  state.counters["allocs_per_update"] =
      static_cast<double>(allocations) / std::max<long long>(1, samples);
  state.counters["unexpected_status_pct"] = 100.0 * not_ok / std::max<long long>(1, samples);
}

void BM_UpdateNominal4(benchmark::State& state) { RunUpdate(state, NominalLayout(), -1); }
void BM_UpdateNominal4OneDropped(benchmark::State& state) { RunUpdate(state, NominalLayout(), 2); }
Layout NominalLayoutWithInclinometer() {
  Layout layout = NominalLayout();
  layout.inclinometer = Inclinometer{0.1, 0.0, 0.0};
  return layout;
}
void BM_UpdateNominal4Seam3(benchmark::State& state) {
  RunUpdate(state, NominalLayoutWithInclinometer(), -1, TruePose, 0.0, true);
}
void BM_UpdateNominal4Seam3OneDropped(benchmark::State& state) {
  RunUpdate(state, NominalLayoutWithInclinometer(), 2, TruePose, 0.0, true);
}
void BM_Update8(benchmark::State& state) { RunUpdate(state, EightCableLayout(), -1); }
void BM_Update24Uwb(benchmark::State& state) { RunUpdate(state, UwbLayout(), -1, TruePoseUwb); }
void BM_Update24UwbOutlier(benchmark::State& state) {
  RunUpdate(state, UwbLayout(), -1, TruePoseUwb, 10.0);
}
// The UWB layout as a calibration leaves it: a calibration covariance over
// every anchor's and tag's x, y, every zero length and scale (0.02 m and
// 0.002 1-sigma, uncorrelated; 86 numbers), so each update adds the
// calibration's covariance and protection terms and the tests' allowance for
// the residuals its error leaves (estimator/calibration_uncertainty.h).
Layout UwbCalibratedLayout() {
  Layout layout = UwbLayout();
  std::vector<LayoutParameter> params;
  for (int a = 0; a < static_cast<int>(layout.anchors.size()); ++a)
    for (int k = 0; k < 2; ++k) params.push_back({LayoutParameter::Kind::kAnchor, a, k});
  for (int b = 0; b < static_cast<int>(layout.attachments.size()); ++b)
    for (int k = 0; k < 2; ++k) params.push_back({LayoutParameter::Kind::kAttachment, b, k});
  for (int i = 0; i < layout.num_transducers(); ++i) {
    params.push_back({LayoutParameter::Kind::kZeroLength, i, 0});
    params.push_back({LayoutParameter::Kind::kScale, i, 0});
  }
  CalibrationCovariance c;
  c.matrix = Eigen::MatrixXd::Zero(params.size(), params.size());
  for (size_t j = 0; j < params.size(); ++j) {
    c.parameters.push_back(LayoutParameterName(layout, params[j]));
    c.matrix(j, j) = params[j].kind == LayoutParameter::Kind::kScale ? 0.002 * 0.002 : 0.02 * 0.02;
  }
  layout.calibration_covariance = c;
  return layout;
}
void BM_Update24UwbCalibrated(benchmark::State& state) {
  RunUpdate(state, UwbCalibratedLayout(), -1, TruePoseUwb);
}
// The UWB layout with a bearing bias on every tag (layout.h), of the size the
// fast run's calibration finds (docs/REAL_DATA.md): the fit's distance,
// Jacobian and Hessian gain the bias term of every cable.
Layout UwbBearingBiasLayout() {
  Layout layout = UwbLayout();
  const double c2[3] = {0.012, -0.013, 0.027}, s2[3] = {-0.032, 0.037, -0.018};
  for (int b = 0; b < 3 && b < static_cast<int>(layout.attachments.size()); ++b)
    layout.attachments[b].bearing_bias = Eigen::Vector2d(c2[b], s2[b]);
  return layout;
}
void BM_Update24UwbBearingBias(benchmark::State& state) {
  RunUpdate(state, UwbBearingBiasLayout(), -1, TruePoseUwb);
}

// The full pose from the cables (issue 12 item 3): the ten-cable 3-D layout
// (data/layouts/ic9254_ten_3d.json, no inclinometer) on the tilted seam,
// readings PredictReadings3 at the full pose plus the layout sigmas, with
// options.full_pose_from_cables; `outlier_sigmas` as RunUpdate's (every
// sample then runs the leave-one-out exclusion; recovery_samples = 1). Its
// planar reference is
// RunUpdate on the same layout on a flat floor (BM_Update10Planar).
Layout TenCable3dLayout() {
  Layout layout;
  LoadLayout(std::string(WIREPOSE_SOURCE_DIR) + "/data/layouts/ic9254_ten_3d.json", &layout);
  return layout;
}

void RunFullPose(benchmark::State& state, double outlier_sigmas) {
  constexpr int kSamples = 20000;
  const Layout layout = TenCable3dLayout();
  const SeamFloor floor = TiltedSeam(layout);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 1);
  std::vector<Eigen::VectorXd> readings(kSamples);
  const int n = layout.num_transducers();
  for (int k = 0; k < kSamples; ++k) {
    PredictReadings3(layout, floor.PoseOn(TruePose(0.2 * k)), &readings[k]);
    for (int i = 0; i < n; ++i) readings[k][i] += layout.transducers[i].sigma * noise(rng);
    if (outlier_sigmas > 0) {
      const int i = (7 * k) % n;
      readings[k][i] += outlier_sigmas * layout.transducers[i].sigma;
    }
  }
  const PoseStatus expected = outlier_sigmas > 0 ? PoseStatus::kExcluded : PoseStatus::kOk;
  PoseEstimatorOptions options;
  options.full_pose_from_cables = true;
  // With a 10-sigma error on another cable at every sample, an isolated
  // cable must come back after one consistent sample, else the ten cables
  // run out (the planar 24-cable case has room for the default 10).
  if (outlier_sigmas > 0) options.recovery_samples = 1;
  PoseEstimator estimator(layout, options);
  int k = 0;
  for (; k < 50; ++k) estimator.Update(0.2 * k, readings[k]);
  long long not_ok = 0, samples = 0, allocations = 0;
  for (auto _ : state) {
    if (k == kSamples) {
      state.PauseTiming();
      estimator.Reset();
      k = 0;
      state.ResumeTiming();
    }
    const long long allocations_before = g_allocations.load(std::memory_order_relaxed);
    const PoseReport& r = estimator.Update(0.2 * k, readings[k]);
    allocations += g_allocations.load(std::memory_order_relaxed) - allocations_before;
    benchmark::DoNotOptimize(r.pose.x);
    not_ok += r.status != expected || r.attitude_source != AttitudeSource::kCables;
    ++samples;
    ++k;
  }
  state.counters["allocs_per_update"] =
      static_cast<double>(allocations) / std::max<long long>(1, samples);
  state.counters["unexpected_status_pct"] = 100.0 * not_ok / std::max<long long>(1, samples);
}

void BM_Update10Planar(benchmark::State& state) { RunUpdate(state, TenCable3dLayout(), -1); }
void BM_Update10FullPose(benchmark::State& state) { RunFullPose(state, 0.0); }
void BM_Update10FullPoseOutlier(benchmark::State& state) { RunFullPose(state, 10.0); }

void BM_ClosedFormFourTransducer(benchmark::State& state) {
  const Layout layout = NominalLayout();
  ClosedFormTopology topology;
  FindClosedFormTopology(layout, &topology);
  const std::vector<Eigen::VectorXd> readings = MakeReadings(layout, 1000);
  int k = 0;
  const long long allocations_before = g_allocations.load();
  long long samples = 0;
  for (auto _ : state) {
    const ClosedFormSolution s = SolveFourTransducer(layout, topology, readings[k]);
    benchmark::DoNotOptimize(s.pose.x);
    k = (k + 1) % 1000;
    ++samples;
  }
  state.counters["allocs_per_update"] =
      static_cast<double>(g_allocations.load() - allocations_before) /
      std::max<long long>(1, samples);
}

BENCHMARK(BM_UpdateNominal4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_UpdateNominal4OneDropped)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_UpdateNominal4Seam3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_UpdateNominal4Seam3OneDropped)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update8)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update24Uwb)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update24UwbOutlier)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update24UwbCalibrated)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update24UwbBearingBias)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update10Planar)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update10FullPose)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update10FullPoseOutlier)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ClosedFormFourTransducer)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace wirepose

BENCHMARK_MAIN();
