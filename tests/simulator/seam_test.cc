#include "simulator/seam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "common/csv_table.h"
#include "estimator/cable_model.h"
#include "simulator/inclinometer.h"
#include "simulator/simulator.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

const double kTan5 = std::tan(5.0 * kPi / 180.0);

SeamFloor MakeFloor(const SeamOptions& options, LengthUnit units = LengthUnit::kFeet) {
  SeamFloor floor;
  const Status s = SeamFloor::Create(options, units, &floor);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return floor;
}

SeamOptions Gradient(double slope_deg, double direction_deg) {
  SeamOptions o;
  o.kind = SeamKind::kGradient;
  o.slope_deg = slope_deg;
  o.direction_deg = direction_deg;
  return o;
}

SeamOptions Rolls(std::vector<double> wavelengths, double slope_deg, double direction_deg = 0) {
  SeamOptions o;
  o.kind = SeamKind::kRolls;
  o.wavelengths = wavelengths;
  o.roll_slope_deg = slope_deg;
  o.roll_direction_deg = direction_deg;
  return o;
}

// A straight, slow path (0.2 ft/s, 1 deg/s) through a few poses.
Trajectory Path(const std::vector<Pose2>& poses, double dt = 10.0) {
  std::vector<double> times;
  for (size_t i = 0; i < poses.size(); ++i) times.push_back(dt * i);
  Trajectory t;
  EXPECT_TRUE(Trajectory::FromSamples(times, poses, &t).ok());
  return t;
}

SimulationResult RunSim(const Layout& layout, const Trajectory& trajectory,
                        const SimulationOptions& options) {
  SimulationResult run;
  const Status s =
      Simulate(layout, trajectory, trajectory.SampleTimes(options.rate_hz), options, &run);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return run;
}

// Hand computation: h = -tan(slope) (x cos d + y sin d).
TEST(SeamFloor, GradientHeightsAndSlopes) {
  const SeamFloor along_x = MakeFloor(Gradient(5, 0));
  EXPECT_EQ(along_x.Height(0, 0), 0.0);
  EXPECT_NEAR(along_x.Height(20, 3), -20 * kTan5, 1e-12);
  EXPECT_NEAR(along_x.Gradient(7, -2).x(), -kTan5, 1e-15);
  EXPECT_NEAR(along_x.Gradient(7, -2).y(), 0.0, 1e-15);
  const SeamFloor oblique = MakeFloor(Gradient(5, 30));
  EXPECT_NEAR(oblique.Height(10, 4), -kTan5 * (10 * std::cos(kPi / 6) + 4 * 0.5), 1e-12);
  EXPECT_NEAR(oblique.Gradient(1, 1).norm(), kTan5, 1e-15);
  EXPECT_TRUE(MakeFloor(SeamOptions()).flat());
  EXPECT_EQ(MakeFloor(SeamOptions()).Height(30, 4), 0.0);
}

// FORMATS.md signs: positive pitch lowers the +x end, positive roll the -y
// side. A floor falling 5 deg towards local +x: heading 0 drives downhill
// (front lower: pitch +5); heading 90 has its -y side towards +x (lower:
// roll +5); heading 180 climbs (pitch -5); heading -90 rolls -5. On a plane
// the footprint's least-squares plane is the floor itself, so z = h(x, y).
TEST(SeamFloor, ConstantGradientGivesPitchOrRollWithFormatsSigns) {
  const SeamFloor floor = MakeFloor(Gradient(5, 0));
  struct Case {
    double heading_deg, roll_deg, pitch_deg;
  };
  for (const Case c : {Case{0, 0, 5}, Case{90, 5, 0}, Case{180, 0, -5}, Case{-90, -5, 0}}) {
    const Pose3 p = floor.PoseOn(Pose2(20, -1, DegToRad(c.heading_deg)));
    EXPECT_NEAR(RadToDeg(p.roll_rad), c.roll_deg, 1e-9) << c.heading_deg;
    EXPECT_NEAR(RadToDeg(p.pitch_rad), c.pitch_deg, 1e-9) << c.heading_deg;
    EXPECT_NEAR(p.z, -20 * kTan5, 1e-9) << c.heading_deg;
    EXPECT_EQ(p.x, 20.0);
    EXPECT_EQ(p.y, -1.0);
    EXPECT_EQ(p.heading_rad, DegToRad(c.heading_deg));
    // The body's front end (x = 34 ft on the machine's centre line) is on
    // the floor too: a plane's points stay on it.
    const Eigen::Vector3d front = p.TransformToLocal(Eigen::Vector3d(34, 0, 0));
    EXPECT_NEAR(front.z(), floor.Height(front.x(), front.y()), 1e-9) << c.heading_deg;
  }
}

// An oblique plane (both angles non-zero): the body's z axis R e_z is the
// floor's normal (-h_x, -h_y, 1) / norm, whatever the heading.
TEST(SeamFloor, BodyAxisIsTheFloorNormal) {
  const SeamFloor floor = MakeFloor(Gradient(7, 30));
  for (double heading_deg : {0.0, 55.0, 130.0, -100.0}) {
    const Pose3 p = floor.PoseOn(Pose2(15, 3, DegToRad(heading_deg)));
    const Eigen::Vector2d g = floor.Gradient(15, 3);
    const Eigen::Vector3d normal = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
    const Eigen::Vector3d body_z = p.Rotation() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR((body_z - normal).norm(), 0.0, 1e-12) << heading_deg;
    EXPECT_NEAR(p.z, floor.Height(15, 3), 1e-9);
    EXPECT_GT(std::abs(p.roll_rad), 0.01) << heading_deg;
    // The tilt is the floor's slope: acos(normal . e_z) = 7 deg.
    EXPECT_NEAR(RadToDeg(std::acos(body_z.z())), 7.0, 1e-9) << heading_deg;
  }
}

// One roll: h = A sin(2 pi s / L), A = tan(5 deg) L / (2 pi): h(L/4) = A, and
// the largest slope is tan(5 deg). Several rolls share the slope, so their
// sum never exceeds it (checked densely); Gradient() is dh/dx, dh/dy
// (against central differences).
TEST(SeamFloor, RollsHeightsAndMaximumSlope) {
  const SeamFloor one = MakeFloor(Rolls({30}, 5));
  EXPECT_NEAR(one.Height(7.5, 2), kTan5 * 30 / (2 * kPi), 1e-12);
  EXPECT_NEAR(one.Height(15, -3), 0.0, 1e-12);
  EXPECT_EQ(one.Height(0, 0), 0.0);
  double max_slope = 0;
  for (int i = 0; i <= 3000; ++i) max_slope = std::max(max_slope, one.Gradient(i * 0.01, 0).norm());
  EXPECT_NEAR(max_slope, kTan5, 1e-9);

  SeamOptions three = Rolls({20, 35, 50}, 5, 20);
  three.phases_deg = {30, 200, 75};
  const SeamFloor floor = MakeFloor(three);
  EXPECT_NEAR(floor.Height(0, 0), 0.0, 1e-15);  // h(0, 0) = 0 whatever the phases
  max_slope = 0;
  for (int i = -2000; i <= 8000; ++i) {
    const double x = i * 0.01, y = 0.37 * i * 0.01 - 5;
    max_slope = std::max(max_slope, floor.Gradient(x, y).norm());
    if (i % 500 == 0) {
      const double e = 1e-5;
      EXPECT_NEAR(floor.Gradient(x, y).x(),
                  (floor.Height(x + e, y) - floor.Height(x - e, y)) / (2 * e), 1e-8);
      EXPECT_NEAR(floor.Gradient(x, y).y(),
                  (floor.Height(x, y + e) - floor.Height(x, y - e)) / (2 * e), 1e-8);
    }
  }
  EXPECT_LE(max_slope, kTan5 * (1 + 1e-12));
  EXPECT_GT(max_slope, 0.5 * kTan5);

  // gradient+rolls is the sum of both floors.
  SeamOptions both = three;
  both.kind = SeamKind::kGradientRolls;
  both.slope_deg = 3;
  both.direction_deg = 100;
  const SeamFloor sum = MakeFloor(both);
  const SeamFloor grad = MakeFloor(Gradient(3, 100));
  EXPECT_NEAR(sum.Height(23, -4), grad.Height(23, -4) + floor.Height(23, -4), 1e-12);
}

// The footprint plane against an independent least-squares fit: a roll along
// x under a machine at heading 0 does not vary across the body, so the plane
// is the 1-D fit over the 35 stations x_i = 0..34 ft:
//   cu = sum (x_i - mean) h_i / sum (x_i - mean)^2,  c0 = mean h - cu mean x.
// The machine's pitch on the roll stays within the roll's 5 deg; the 34 ft
// body bridges a 50 ft roll in part: the least-squares slope of a sinusoid
// over a window W is 3 (sin q - q cos q) / q^3 of its peak, q = pi W / L,
// 0.61 for W = 34, L = 50 (continuous window), so about 3.1 deg.
TEST(SeamFloor, FootprintPlaneIsTheLeastSquaresPlane) {
  const SeamFloor floor = MakeFloor(Rolls({50}, 5));
  double max_pitch_deg = 0;
  for (double x0 = 0; x0 <= 50; x0 += 0.5) {
    double mean = 0, mean_h = 0;
    for (int i = 0; i <= 34; ++i) mean += i / 35.0, mean_h += floor.Height(x0 + i, 0) / 35.0;
    double sxy = 0, sxx = 0;
    for (int i = 0; i <= 34; ++i) {
      sxy += (i - mean) * floor.Height(x0 + i, 0);
      sxx += (i - mean) * (i - mean);
    }
    const double cu = sxy / sxx, c0 = mean_h - cu * mean;
    const FootprintPlane plane = floor.PlaneUnder(Pose2(x0, 2, 0));
    EXPECT_NEAR(plane.slope_u, cu, 1e-12) << x0;
    EXPECT_NEAR(plane.slope_v, 0.0, 1e-12) << x0;
    EXPECT_NEAR(plane.z, c0, 1e-12) << x0;
    const Pose3 p = floor.PoseOn(Pose2(x0, 2, 0));
    EXPECT_NEAR(p.pitch_rad, std::atan(-cu), 1e-12);
    EXPECT_NEAR(p.roll_rad, 0.0, 1e-12);
    max_pitch_deg = std::max(max_pitch_deg, std::abs(RadToDeg(p.pitch_rad)));
  }
  EXPECT_LE(max_pitch_deg, 5.0);
  const double q = kPi * 34 / 50;
  EXPECT_NEAR(max_pitch_deg,
              RadToDeg(std::atan(kTan5 * 3 * (std::sin(q) - q * std::cos(q)) / (q * q * q))), 0.1);
}

// The footprint is SCENARIO.md's body in the layout's units: a floor in
// inches (every length x 12) gives the same attitude and 12 x the height.
TEST(SeamFloor, FootprintFollowsLayoutUnits) {
  const SeamFloor ft = MakeFloor(Rolls({30}, 5), LengthUnit::kFeet);
  const SeamFloor in = MakeFloor(Rolls({360}, 5), LengthUnit::kInches);
  EXPECT_NEAR(in.options().footprint_length, 34 * 12, 1e-9);
  EXPECT_NEAR(in.options().footprint_half_width, 5.5 * 12, 1e-9);
  const Pose3 a = ft.PoseOn(Pose2(17, 1, 0.3));
  const Pose3 b = in.PoseOn(Pose2(17 * 12, 12, 0.3));
  EXPECT_NEAR(b.z, 12 * a.z, 1e-9);
  EXPECT_NEAR(b.roll_rad, a.roll_rad, 1e-12);
  EXPECT_NEAR(b.pitch_rad, a.pitch_rad, 1e-12);
}

// Pose -> lengths by hand: R = Rz(h) Ry(p) Rx(r) written out here, q = o + R b,
// d = |q - a|, against the simulator's exact readings on an oblique gradient.
TEST(SeamSimulation, ReadingsAreTheFullPoseCableLengths) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  options.seam = Gradient(5, 30);
  const Trajectory path = Path({Pose2(20, 1, DegToRad(60)), Pose2(21, 1, DegToRad(62))});
  const SimulationResult run = RunSim(layout, path, options);
  ASSERT_GT(run.samples.size(), 10u);
  EXPECT_TRUE(run.seam);
  for (const SimulatedSample& s : {run.samples[0], run.samples[7]}) {
    const Pose3& p = s.truth3;
    EXPECT_EQ(p.x, s.truth.x);
    EXPECT_EQ(p.heading_rad, s.truth.heading_rad);
    EXPECT_GT(std::abs(p.roll_rad), DegToRad(1));
    EXPECT_GT(std::abs(p.pitch_rad), DegToRad(1));
    const double cr = std::cos(p.roll_rad), sr = std::sin(p.roll_rad);
    const double cp = std::cos(p.pitch_rad), sp = std::sin(p.pitch_rad);
    const double ch = std::cos(p.heading_rad), sh = std::sin(p.heading_rad);
    Eigen::Matrix3d rz, ry, rx;
    rz << ch, -sh, 0, sh, ch, 0, 0, 0, 1;
    ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
    rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
    for (int i = 0; i < layout.num_transducers(); ++i) {
      const Eigen::Vector3d q =
          Eigen::Vector3d(p.x, p.y, p.z) + rz * ry * rx * layout.AttachmentOf(i);
      EXPECT_NEAR(s.readings[i], (q - layout.AnchorOf(i)).norm(), 1e-12) << i;
    }
    // And not the planar length: the seam moves the readings.
    Eigen::VectorXd planar;
    PredictReadings(layout, s.truth, &planar);
    EXPECT_GT((planar - s.readings).cwiseAbs().maxCoeff(), 0.05);
  }
}

// The truth CSV gains z,roll_deg,pitch_deg on a seam, with the truth's
// values; a flat floor keeps the five FORMATS.md columns.
TEST(SeamSimulation, TruthColumnsOnASeam) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  const Trajectory path = Path({Pose2(20, 1, 0.2), Pose2(22, 0, 0.25)});
  std::string csv = SimulatedTruthCsv(RunSim(layout, path, options));
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,x,y,heading_deg,fault");
  SeamOptions seam = Rolls({30, 45}, 5);
  seam.kind = SeamKind::kGradientRolls;
  seam.slope_deg = 2;
  seam.direction_deg = 45;
  options.seam = seam;
  const SimulationResult run = RunSim(layout, path, options);
  csv = SimulatedTruthCsv(run);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,x,y,heading_deg,fault,z,roll_deg,pitch_deg");
  CsvTable table;
  ASSERT_TRUE(ParseCsvTable(csv, "truth", &table).ok());
  ASSERT_EQ(table.rows.size(), run.samples.size());
  std::vector<int> col;
  ASSERT_TRUE(table.RequireColumns({"z", "roll_deg", "pitch_deg"}, &col).ok());
  for (size_t r = 0; r < table.rows.size(); r += 17) {
    const Pose3& p = run.samples[r].truth3;
    double z, roll, pitch;
    ASSERT_TRUE(ParseDouble(table.rows[r][col[0]], &z));
    ASSERT_TRUE(ParseDouble(table.rows[r][col[1]], &roll));
    ASSERT_TRUE(ParseDouble(table.rows[r][col[2]], &pitch));
    EXPECT_NEAR(z, p.z, 1e-10);
    EXPECT_NEAR(roll, RadToDeg(p.roll_rad), 1e-9);
    EXPECT_NEAR(pitch, RadToDeg(p.pitch_rad), 1e-9);
    EXPECT_GT(std::abs(roll) + std::abs(pitch), 0.1);
  }
}

// Flat stays bit-identical: the flat floor's exact readings are the planar
// model's (==); a 0 deg gradient (the seam code path, every tilt 0) writes
// the same readings bytes as the flat floor under the paper's error model;
// and fitting an inclinometer leaves the transducer columns byte for byte.
TEST(SeamSimulation, FlatOutputIsBitIdentical) {
  const Layout layout = testing_util::NominalLayout();
  Maneuver m;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &m));
  const Trajectory path = Trajectory::FromManeuver(m);
  SimulationOptions exact;
  exact.errors = SensorErrorModel::None();
  for (const SimulatedSample& s : RunSim(layout, path, exact).samples) {
    Eigen::VectorXd planar;
    PredictReadings(layout, s.truth, &planar);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(s.readings[i], planar[i]) << s.t;
    ASSERT_TRUE(s.truth3.IsPlanar());
    ASSERT_TRUE(std::isnan(s.roll_reading_deg));
  }
  SimulationOptions paper;  // the paper's model, hold included
  paper.seed = 11;
  const SimulationResult flat = RunSim(layout, path, paper);
  EXPECT_FALSE(flat.seam);
  const std::string flat_csv = SimulatedReadingsCsv(layout, flat, false);
  const std::string flat_volts = SimulatedReadingsCsv(layout, flat, true);
  paper.seam = Gradient(0, 0);
  const SimulationResult zero = RunSim(layout, path, paper);
  EXPECT_TRUE(zero.seam);
  EXPECT_EQ(SimulatedReadingsCsv(layout, zero, false), flat_csv);
  EXPECT_EQ(SimulatedReadingsCsv(layout, zero, true), flat_volts);
  // With an inclinometer: the same transducer readings, two more columns.
  paper.seam = SeamOptions();
  paper.inclinometer.enabled = true;
  const SimulationResult tilt = RunSim(layout, path, paper);
  ASSERT_EQ(tilt.samples.size(), flat.samples.size());
  for (size_t k = 0; k < flat.samples.size(); ++k) {
    for (int i = 0; i < 4; ++i) {
      ASSERT_EQ(tilt.samples[k].readings[i], flat.samples[k].readings[i]);
      ASSERT_EQ(tilt.samples[k].volts[i], flat.samples[k].volts[i]);
    }
  }
  EXPECT_EQ(SimulatedTruthCsv(tilt), SimulatedTruthCsv(flat));
}

// Readings columns: roll_deg,pitch_deg after the ids, before the sampling
// columns; the inclinometer reads the attitude at the transducers' instant
// t - age (noise-free here: exactly that attitude plus offsets and bias).
TEST(SeamSimulation, InclinometerReadsTheAttitudeAtTheReadingInstant) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;  // paper model: 5 Hz hold
  options.seam = Rolls({22}, 5, 10);
  options.inclinometer.enabled = true;
  options.inclinometer.sigma_deg = 0;
  options.inclinometer.roll_offset_deg = 0.5;
  options.inclinometer.pitch_offset_deg = -0.3;
  options.inclinometer.roll_bias_deg = 0.2;
  options.inclinometer.pitch_bias_deg = 0.2;
  const Trajectory path = Path({Pose2(12, 0, 0), Pose2(14, 0, 0.05), Pose2(16, 0.5, 0.1)});
  const SimulationResult run = RunSim(layout, path, options);
  SeamFloor floor = MakeFloor(options.seam);
  int moved = 0;
  for (const SimulatedSample& s : run.samples) {
    const Pose3 p = floor.PoseOn(path.PoseAt(s.t - s.reading_age_s));
    EXPECT_NEAR(s.roll_reading_deg, RadToDeg(p.roll_rad) + 0.7, 1e-12) << s.t;
    EXPECT_NEAR(s.pitch_reading_deg, RadToDeg(p.pitch_rad) - 0.1, 1e-12) << s.t;
    if (std::abs(RadToDeg(s.truth3.pitch_rad - p.pitch_rad)) > 1e-4) ++moved;
  }
  EXPECT_GT(moved, 10);  // the hold is visible in the attitude too
  const std::string csv = SimulatedReadingsCsv(layout, run, false);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,T1,T2,T3,T4,roll_deg,pitch_deg,reading_delay_s,reading_time_jitter_s");
  CsvTable table;
  ASSERT_TRUE(ParseCsvTable(csv, "readings", &table).ok());
  double roll;
  ASSERT_TRUE(ParseDouble(table.rows[5][5], &roll));
  EXPECT_NEAR(roll, run.samples[5].roll_reading_deg, 1e-8);
  options.errors.sampling = SamplingError::kNone;
  const std::string plain = SimulatedReadingsCsv(layout, RunSim(layout, path, options), false);
  EXPECT_EQ(plain.substr(0, plain.find('\n')), "t,T1,T2,T3,T4,roll_deg,pitch_deg");
}

std::vector<InclinometerOutput> Constant(const InclinometerModel& model, int n, double dt,
                                         double roll_deg, uint64_t seed) {
  InclinometerChannel channel(model);
  SimRandom rng(seed);
  std::vector<InclinometerOutput> out;
  for (int k = 0; k < n; ++k) out.push_back(channel.Measure(k * dt, roll_deg, -roll_deg, &rng));
  return out;
}

// White noise (no lag): mean and sd over N = 20000 readings within 4 Monte
// Carlo standard errors (sigma / sqrt N for the mean, sigma / sqrt(2N) for
// the sd). With a lag the stationary sd is still sigma (the reading's stated
// 1-sigma) and consecutive readings correlate as a = exp(-dt / tau); the
// mean's standard error grows to sigma sqrt((1 + a) / ((1 - a) N)).
TEST(Inclinometer, NoiseStatistics) {
  const int n = 20000;
  for (double lag : {0.0, 1.0}) {
    InclinometerModel model;
    model.enabled = true;
    model.sigma_deg = 0.1;
    model.lag_s = lag;
    const std::vector<InclinometerOutput> out = Constant(model, n, 0.2, 2.0, 5);
    double mean = 0, mean_p = 0;
    for (const auto& o : out) mean += o.roll_deg / n, mean_p += o.pitch_deg / n;
    double var = 0, cov1 = 0;
    for (int k = 0; k < n; ++k) {
      var += (out[k].roll_deg - mean) * (out[k].roll_deg - mean) / (n - 1);
      if (k > 0) cov1 += (out[k].roll_deg - mean) * (out[k - 1].roll_deg - mean) / (n - 1);
    }
    const double a = lag > 0 ? std::exp(-0.2 / lag) : 0.0;
    const double se_mean = 0.1 * std::sqrt((1 + a) / ((1 - a) * n));
    EXPECT_NEAR(mean, 2.0, 4 * se_mean) << lag;
    EXPECT_NEAR(mean_p, -2.0, 4 * se_mean) << lag;
    // sd: 4 standard errors, inflated like the mean's for correlated samples.
    const double se_sd = 0.1 * std::sqrt((1 + a * a) / ((1 - a * a) * 2 * n));
    EXPECT_NEAR(std::sqrt(var), 0.1, 4 * se_sd) << lag;
    EXPECT_NEAR(cov1 / var, a, 0.03) << lag;
  }
}

// Step response of the first-order lag (sigma 0). Sampled every 1 ms, a step
// at t = 0 reads 1 - exp(-t / tau): 0.632 after one tau. At 5 Hz the input is
// linear between samples, so the step is a ramp over the first 0.2 s, whose
// exact response is y(dt) = 1 - (tau / dt)(1 - exp(-dt / tau)), then
// 1 - (1 - y(dt)) exp(-(t - dt) / tau). A ramp of slope s is followed with
// the lag's delay: y = u - tau s once settled. Offsets add on top.
TEST(Inclinometer, LagStepAndRampResponse) {
  InclinometerModel model;
  model.enabled = true;
  model.sigma_deg = 0;
  model.lag_s = 1.5;
  {
    InclinometerChannel fine(model);
    SimRandom rng(1);
    fine.Measure(-1e-3, 0, 0, &rng);
    double at_tau = 0;
    for (int k = 0; k <= 3000; ++k) {
      const InclinometerOutput o = fine.Measure(k * 1e-3, 1.0, 2.0, &rng);
      if (k == 1500) {
        at_tau = o.roll_deg;
        EXPECT_NEAR(o.pitch_deg, 2 * (1 - std::exp(-1.0)), 2e-3);
      }
    }
    EXPECT_NEAR(at_tau, 1 - std::exp(-1.0), 1e-3);
  }
  {
    InclinometerChannel coarse(model);
    SimRandom rng(1);
    coarse.Measure(0, 0, 0, &rng);
    const double dt = 0.2, tau = 1.5;
    const double y1 = 1 - (tau / dt) * (1 - std::exp(-dt / tau));
    for (int k = 1; k <= 20; ++k) {
      const double t = k * dt;
      const double expected = 1 - (1 - y1) * std::exp(-(t - dt) / tau);
      EXPECT_NEAR(coarse.Measure(t, 1.0, 0, &rng).roll_deg, expected, 1e-12) << t;
    }
  }
  {
    model.roll_offset_deg = 0.4;
    model.roll_bias_deg = -0.1;
    InclinometerChannel ramp(model);
    SimRandom rng(1);
    InclinometerOutput o;
    for (int k = 0; k <= 150; ++k) o = ramp.Measure(k * 0.2, 0.5 * k * 0.2, 0, &rng);
    // 30 s = 20 tau: settled to 1e-8; lag 1.5 s x 0.5 deg/s = 0.75 deg.
    EXPECT_NEAR(o.roll_deg, 0.5 * 30 - 0.75 + 0.3, 1e-6);
  }
  {
    model.lag_s = 0;  // no lag: the attitude itself
    InclinometerChannel none(model);
    SimRandom rng(1);
    none.Measure(0, 0, 0, &rng);
    EXPECT_NEAR(none.Measure(0.2, 3.0, -1.0, &rng).roll_deg, 3.0 + 0.3, 1e-12);
  }
}

TEST(Seam, BadParametersAreRefused) {
  const auto refused = [](const SeamOptions& o) {
    SeamFloor floor;
    const Status s = SeamFloor::Create(o, LengthUnit::kFeet, &floor);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
    EXPECT_FALSE(s.message().empty());
    return s.message();
  };
  EXPECT_NE(refused(Gradient(46, 0)).find("45"), std::string::npos);
  refused(Gradient(-1, 0));
  refused(Gradient(NAN, 0));
  refused(Gradient(5, INFINITY));
  EXPECT_NE(refused(Rolls({0}, 5)).find("wavelength"), std::string::npos);
  refused(Rolls({-30}, 5));
  refused(Rolls({NAN}, 5));
  refused(Rolls({}, 5));
  refused(Rolls({20, 30, 40, 50, 60}, 5));
  refused(Rolls({30}, 50));
  refused(Rolls({30}, NAN));
  SeamOptions phases = Rolls({20, 30}, 5);
  phases.phases_deg = {10};
  refused(phases);
  SeamOptions steep = Rolls({30}, 30);
  steep.kind = SeamKind::kGradientRolls;
  steep.slope_deg = 30;  // tan 30 + tan 30 = 1.15: beyond 45 deg
  EXPECT_NE(refused(steep).find("together"), std::string::npos);
  SeamOptions grid = Gradient(5, 0);
  grid.footprint_nx = 1;
  refused(grid);
  grid = Gradient(5, 0);
  grid.footprint_length = -3;
  refused(grid);
  SeamKind kind;
  EXPECT_FALSE(ParseSeamKind("hilly", &kind));
  EXPECT_TRUE(ParseSeamKind("gradient+rolls", &kind));
  EXPECT_EQ(kind, SeamKind::kGradientRolls);

  const auto bad_inclinometer = [](void (*set)(InclinometerModel*)) {
    InclinometerModel m;
    m.enabled = true;
    set(&m);
    EXPECT_EQ(m.Validate().code(), StatusCode::kInvalidArgument);
  };
  bad_inclinometer([](InclinometerModel* m) { m->sigma_deg = -0.1; });
  bad_inclinometer([](InclinometerModel* m) { m->sigma_deg = NAN; });
  bad_inclinometer([](InclinometerModel* m) { m->lag_s = -1; });
  bad_inclinometer([](InclinometerModel* m) { m->lag_s = INFINITY; });
  bad_inclinometer([](InclinometerModel* m) { m->roll_offset_deg = 50; });
  bad_inclinometer([](InclinometerModel* m) { m->pitch_bias_deg = NAN; });

  // Simulate refuses them with its prefix and writes no samples.
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.seam = Gradient(60, 0);
  SimulationResult run;
  const Trajectory path = Path({Pose2(20, 0, 0), Pose2(21, 0, 0)});
  Status s = Simulate(layout, path, path.SampleTimes(5), options, &run);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().rfind("simulate: seam:", 0), 0u) << s.message();
  EXPECT_TRUE(run.samples.empty());
  options.seam = SeamOptions();
  options.inclinometer.enabled = true;
  options.inclinometer.lag_s = NAN;
  s = Simulate(layout, path, path.SampleTimes(5), options, &run);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("lag_s"), std::string::npos);
}

// SCENARIO.md's maneuvers are in feet: converted, the inch layout (the
// nominal one x 12 plus a fifth cable) reads 12 x the feet layout's lengths
// on the first four cables, over the same times.
TEST(Maneuver, ReferenceManeuversConvertToLayoutUnits) {
  Maneuver m;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &m));
  const Maneuver in = m.InUnits(LengthUnit::kInches);
  EXPECT_EQ(in.duration(), m.duration());
  EXPECT_NEAR(in.PoseAt(0).x, 14 * 12, 1e-12);
  EXPECT_NEAR(in.PoseAt(in.duration()).y, -4 * 12, 1e-12);
  EXPECT_EQ(in.PoseAt(30).heading_rad, m.PoseAt(30).heading_rad);
  EXPECT_NEAR(m.InUnits(LengthUnit::kMeters).PoseAt(0).x, 14 * 0.3048, 1e-12);
  EXPECT_EQ(m.InUnits(LengthUnit::kFeet).PoseAt(17).x, m.PoseAt(17).x);

  Layout ft = testing_util::NominalLayout(), inches;
  ASSERT_TRUE(
      LoadLayout(testing_util::SourcePath("data/layouts/ic9254_five_in.json"), &inches).ok());
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  const SimulationResult a = RunSim(ft, Trajectory::FromManeuver(m), options);
  const SimulationResult b = RunSim(inches, Trajectory::FromManeuver(in), options);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (size_t k = 0; k < a.samples.size(); k += 25) {
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(b.samples[k].readings[i], 12 * a.samples[k].readings[i], 1e-9) << k;
    }
  }
  // The machine limits hold in inches as in feet (0.54 ft/s = 6.48 in/s).
  EXPECT_TRUE(CheckMachineLimits(Trajectory::FromManeuver(in), LengthUnit::kInches).ok());
}

}  // namespace
}  // namespace wirepose
