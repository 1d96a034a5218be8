// The A/D input: request planning, channel decoding (formats, scale and
// offset, the transducer's volts calibration, status codes), and the client
// against the A/D stand-in on loopback, faults included.
#include "field/modbus_input.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "field/ad_standin.h"
#include "field/plc_registers.h"
#include "field/plc_server.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using field_test::FreePort;
using field_test::SourcePath;

Layout Nominal() {
  Layout layout;
  EXPECT_TRUE(LoadLayout(SourcePath("data/layouts/ic9254_nominal.json"), &layout).ok());
  return layout;
}

TEST(PlanReads, GroupsByTableGapAndSize) {
  const Layout layout = Nominal();
  std::vector<ChannelConfig> channels = DefaultChannels(layout);  // 0-3, status 100-103
  std::vector<ReadBlock> b = PlanReads(channels);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].start, 0);
  EXPECT_EQ(b[0].count, 4);
  EXPECT_EQ(b[1].start, 100);
  EXPECT_EQ(b[1].count, 4);
  // A larger allowed gap joins them (one request of 104 registers).
  b = PlanReads(channels, 100);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].count, 104);
  // Never more than 125 registers in one request.
  channels[3].status_address = 200;
  b = PlanReads(channels, 1000);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].start, 0);
  EXPECT_EQ(b[0].count, 103);  // 0..102
  EXPECT_EQ(b[1].start, 200);
  // Tables apart; a float32 takes two registers.
  channels = DefaultChannels(layout);
  channels[1].table = RegisterTable::kHolding;
  channels[1].status_address = -1;
  channels[1].format = RegisterFormat::kFloat32;
  channels[1].address = 10;
  b = PlanReads(channels);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[2].table, RegisterTable::kHolding);
  EXPECT_EQ(b[2].start, 10);
  EXPECT_EQ(b[2].count, 2);
}

TEST(DecodeChannel, FormatsScaleOffsetCalibrationAndStatus) {
  const Layout layout = Nominal();
  const Transducer& t1 = layout.transducers[0];  // offset_v 0.0346, slope 0.155364 V/ft
  std::vector<uint16_t> in(65536, 0), hold(65536, 0);
  ChannelConfig c = DefaultChannels(layout)[0];
  in[0] = 16624;
  DecodedChannel d = DecodeChannel(c, t1, in.data(), hold.data());
  // FORMATS.md: value = raw * scale + offset (volts), reading = (volts -
  // offset_v) / slope_v_per_unit.
  const double volts = 16624 * (10.0 / 65535.0);
  EXPECT_EQ(d.health, ChannelHealth::kOk);
  EXPECT_EQ(d.raw, 16624);
  EXPECT_NEAR(d.reading, (volts - 0.0346) / 0.155364, 1e-12);

  // int16, holding, length with scale and offset.
  c.table = RegisterTable::kHolding;
  c.format = RegisterFormat::kInt16;
  c.quantity = ChannelQuantity::kLength;
  c.scale = 0.01;
  c.offset = 5.0;
  c.status_address = -1;
  hold[0] = 0xFFFF;  // -1
  d = DecodeChannel(c, t1, in.data(), hold.data());
  EXPECT_EQ(d.raw, -1);
  EXPECT_NEAR(d.reading, 4.99, 1e-12);

  // float32, high word first.
  c.format = RegisterFormat::kFloat32;
  c.scale = 1.0;
  c.offset = 0.0;
  SetFloat32(12.375f, &hold[0]);
  d = DecodeChannel(c, t1, in.data(), hold.data());
  EXPECT_EQ(d.reading, 12.375);
  SetFloat32(std::numeric_limits<float>::quiet_NaN(), &hold[0]);
  d = DecodeChannel(c, t1, in.data(), hold.data());
  EXPECT_EQ(d.health, ChannelHealth::kBadValue);
  EXPECT_TRUE(std::isnan(d.reading));

  // Status codes make the reading missing with the reason.
  c = DefaultChannels(layout)[0];
  const std::pair<uint16_t, ChannelHealth> codes[] = {{1, ChannelHealth::kBurnout},
                                                      {2, ChannelHealth::kOverRange},
                                                      {3, ChannelHealth::kUnderRange},
                                                      {7, ChannelHealth::kBadStatus}};
  for (const auto& code : codes) {
    in[100] = code.first;
    d = DecodeChannel(c, t1, in.data(), hold.data());
    EXPECT_EQ(d.health, code.second);
    EXPECT_EQ(d.status_code, code.first);
    EXPECT_TRUE(std::isnan(d.reading));
  }
  EXPECT_STREQ(ChannelHealthName(ChannelHealth::kBurnout), "burnout");
}

// A stand-in serving a machine standing still at (20, 1, 5 deg), exact
// readings (no error model).
struct StandStill {
  Layout layout = Nominal();
  SimulationResult run;
  StandStill() {
    Trajectory traj;
    EXPECT_TRUE(Trajectory::FromSamples(
                    {0.0, 100.0}, {Pose2(20, 1, DegToRad(5)), Pose2(20, 1, DegToRad(5))}, &traj)
                    .ok());
    SimulationOptions options;
    options.errors = SensorErrorModel::None();
    EXPECT_TRUE(Simulate(layout, traj, traj.SampleTimes(10.0), options, &run).ok());
  }
};

InputConfig ClientConfig(const Layout& layout, int port) {
  InputConfig c;
  c.host = "127.0.0.1";
  c.port = port;
  c.timeout_ms = 100;
  c.channels = DefaultChannels(layout);
  return c;
}

TEST(ModbusAdClient, ReadsTheStandInWithinOneCount) {
  StandStill s;
  const int port = FreePort();
  AdStandInOptions options;
  options.port = port;
  AdStandIn standin(s.layout, s.run, 10.0, options);
  ASSERT_TRUE(standin.Start().ok());
  ModbusAdClient client(ClientConfig(s.layout, port), s.layout);
  ASSERT_TRUE(client.Connect().ok());
  SessionClock clock;
  InputSample sample;
  ASSERT_TRUE(client.Poll(clock, &sample).ok());
  ASSERT_EQ(sample.readings.size(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(sample.health[i], ChannelHealth::kOk);
    // 1 count = 10 V / 65535 = 1.53e-4 V, / ~0.155 V/ft: rounding is at most
    // half of 9.9e-4 ft.
    EXPECT_NEAR(sample.readings[i], s.run.samples[0].readings[i], 5e-4) << i;
  }
  EXPECT_LE(sample.taken_ns, sample.received_ns);
  EXPECT_NEAR(sample.t, clock.Now(), 0.1);
}

TEST(ModbusAdClient, FloatAndIntChannelsInHoldingRegisters) {
  StandStill s;
  const int port = FreePort();
  std::vector<ChannelConfig> channels = DefaultChannels(s.layout);
  channels[0].table = channels[0].status_table = RegisterTable::kHolding;
  channels[0].format = RegisterFormat::kFloat32;
  channels[0].address = 10;
  channels[0].quantity = ChannelQuantity::kLength;
  channels[0].scale = 1.0;
  channels[1].format = RegisterFormat::kInt16;
  channels[1].quantity = ChannelQuantity::kLength;
  channels[1].scale = 0.001;
  channels[1].offset = -10.0;
  AdStandInOptions options;
  options.port = port;
  options.channels = channels;
  AdStandIn standin(s.layout, s.run, 10.0, options);
  ASSERT_TRUE(standin.Start().ok());
  InputConfig config = ClientConfig(s.layout, port);
  config.channels = channels;
  ModbusAdClient client(config, s.layout);
  ASSERT_TRUE(client.Connect().ok());
  SessionClock clock;
  InputSample sample;
  ASSERT_TRUE(client.Poll(clock, &sample).ok());
  // float32 keeps ~7 digits; int16 at 1 mm resolution.
  EXPECT_NEAR(sample.readings[0], s.run.samples[0].readings[0], 1e-5);
  EXPECT_NEAR(sample.readings[1], s.run.samples[0].readings[1], 5e-4);
}

TEST(ModbusAdClient, FaultsBurnoutSilentDisconnect) {
  StandStill s;
  const int port = FreePort();
  AdStandInOptions options;
  options.port = port;
  options.epoch_unix_s = field_test::WallNow();
  // T2 burnt out from the start, T3 over range; the module silent from 0.5
  // to 0.8 s; all connections dropped at 1.2 s and refused until 1.5 s.
  ASSERT_TRUE(ParseAdFaults("burnout:T2:0,over_range:T3:0,silent:0.5:0.8,disconnect:1.2:1.5",
                            s.layout, &options.faults)
                  .ok());
  AdStandIn standin(s.layout, s.run, 10.0, options);
  ASSERT_TRUE(standin.Start().ok());
  ModbusAdClient client(ClientConfig(s.layout, port), s.layout);
  ASSERT_TRUE(client.Connect().ok());
  SessionClock clock;
  InputSample sample;
  ASSERT_TRUE(client.Poll(clock, &sample).ok());
  EXPECT_EQ(sample.health[0], ChannelHealth::kOk);
  EXPECT_EQ(sample.health[1], ChannelHealth::kBurnout);
  EXPECT_EQ(sample.status_code[1], 1);
  EXPECT_TRUE(std::isnan(sample.readings[1]));
  EXPECT_EQ(sample.health[2], ChannelHealth::kOverRange);
  EXPECT_TRUE(std::isnan(sample.readings[2]));

  // Silent: the poll times out (timeout_ms 100) and closes the connection.
  ASSERT_TRUE(field_test::WaitFor(
      [&] { return field_test::WallNow() - options.epoch_unix_s > 0.55; }, 2000));
  const double before = field_test::MonoNow();
  const Status silent = client.Poll(clock, &sample);
  EXPECT_FALSE(silent.ok());
  EXPECT_NE(silent.message().find("Connection timed out"), std::string::npos) << silent.message();
  EXPECT_LT(field_test::MonoNow() - before, 0.3);
  EXPECT_FALSE(client.connected());

  // Back after 0.8 s.
  ASSERT_TRUE(field_test::WaitFor(
      [&] { return field_test::WallNow() - options.epoch_unix_s > 0.85; }, 2000));
  ASSERT_TRUE(client.Connect().ok());
  ASSERT_TRUE(client.Poll(clock, &sample).ok());

  // Disconnect at 1.2 s: the open connection is closed, new ones refused.
  ASSERT_TRUE(field_test::WaitFor(
      [&] { return field_test::WallNow() - options.epoch_unix_s > 1.3; }, 3000));
  EXPECT_FALSE(client.Poll(clock, &sample).ok());
  const Status refused = client.Connect().ok() ? client.Poll(clock, &sample) : IoError("refused");
  EXPECT_FALSE(refused.ok());
  ASSERT_TRUE(field_test::WaitFor(
      [&] { return field_test::WallNow() - options.epoch_unix_s > 1.6; }, 3000));
  ASSERT_TRUE(client.Connect().ok());
  EXPECT_TRUE(client.Poll(clock, &sample).ok());
}

TEST(ModbusAdClient, ExceptionsFromTheModuleAreClearErrors) {
  // A server that has 25 holding registers and no input registers (the PLC
  // server) stands in for a module whose register map the config gets wrong.
  const Layout layout = Nominal();
  const int port = FreePort();
  PlcConfig plc;
  plc.port = port;
  PlcServer server(plc, 1000);
  ASSERT_TRUE(server.Start().ok());
  SessionClock clock;
  InputSample sample;
  ModbusAdClient input_table(ClientConfig(layout, port), layout);
  ASSERT_TRUE(input_table.Connect().ok());
  Status s = input_table.Poll(clock, &sample);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("reading input registers 0-3: Illegal function"), std::string::npos)
      << s.message();
  EXPECT_FALSE(input_table.connected());
  InputConfig config = ClientConfig(layout, port);
  for (ChannelConfig& c : config.channels) {
    c.table = c.status_table = RegisterTable::kHolding;
    c.address += 40;
    c.status_address = -1;
  }
  ModbusAdClient beyond(config, layout);
  ASSERT_TRUE(beyond.Connect().ok());
  s = beyond.Poll(clock, &sample);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message().find('\n'), std::string::npos);
  EXPECT_NE(s.message().find("reading holding registers 40-43: Illegal data address"),
            std::string::npos)
      << s.message();
}

TEST(ModbusAdClient, NothingListening) {
  const Layout layout = Nominal();
  ModbusAdClient client(ClientConfig(layout, FreePort()), layout);
  const Status s = client.Connect();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot connect: Connection refused"), std::string::npos)
      << s.message();
}

TEST(AdFaults, ParseErrorsNameTheItem) {
  const Layout layout = Nominal();
  std::vector<AdFault> f;
  EXPECT_TRUE(ParseAdFaults("", layout, &f).ok());
  EXPECT_TRUE(f.empty());
  ASSERT_TRUE(ParseAdFaults("burnout:T2:3:6,silent:10", layout, &f).ok());
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].transducer, 1);
  EXPECT_EQ(f[0].end_s, 6);
  EXPECT_TRUE(std::isinf(f[1].end_s));
  EXPECT_NE(ParseAdFaults("burnout:T9:3", layout, &f).message().find("\"T9\" is not a transducer"),
            std::string::npos);
  EXPECT_NE(ParseAdFaults("melt:3", layout, &f).message().find("\"melt\" is not"),
            std::string::npos);
  EXPECT_NE(ParseAdFaults("silent:5:2", layout, &f).message().find("end \"2\" must be"),
            std::string::npos);
  EXPECT_NE(ParseAdFaults("silent:x", layout, &f).message().find("start \"x\""), std::string::npos);
}

TEST(EncodeAdChannel, ClampsWithStatusAndInvertsDecode) {
  const Layout layout = Nominal();
  std::vector<uint16_t> in(65536, 0), hold(65536, 0);
  const ChannelConfig c = DefaultChannels(layout)[0];
  EncodeAdChannel(c, 2.5, ChannelHealth::kOk, in.data(), hold.data());
  EXPECT_EQ(in[0], static_cast<uint16_t>(std::lround(2.5 / (10.0 / 65535.0))));
  EXPECT_EQ(in[100], 0);
  EncodeAdChannel(c, 12.0, ChannelHealth::kOk, in.data(), hold.data());  // above 10 V
  EXPECT_EQ(in[0], 65535);
  EXPECT_EQ(in[100], 2);
  EncodeAdChannel(c, -1.0, ChannelHealth::kOk, in.data(), hold.data());
  EXPECT_EQ(in[0], 0);
  EXPECT_EQ(in[100], 3);
  EncodeAdChannel(c, std::nan(""), ChannelHealth::kOk, in.data(), hold.data());
  EXPECT_EQ(in[100], 1);
}

// --- Inclinometer channels (docs/FIELD.md "Input") ---

ChannelConfig AttitudeChannel(int axis, int address, int status_address) {
  ChannelConfig c;
  c.attitude = axis;
  c.address = address;
  c.format = RegisterFormat::kInt16;
  c.scale = 0.01;
  c.quantity = ChannelQuantity::kDegrees;
  c.status_address = status_address;
  return c;
}

TEST(DecodeAttitudeChannel, ScaleStatusNonFiniteAndTheLimit) {
  std::vector<uint16_t> in(65536, 0), hold(65536, 0);
  ChannelConfig c = AttitudeChannel(0, 8, 108);
  in[8] = static_cast<uint16_t>(static_cast<int16_t>(-512));
  AttitudeChannelSample a = DecodeAttitudeChannel(c, in.data(), hold.data());
  EXPECT_EQ(a.health, ChannelHealth::kOk);
  EXPECT_EQ(a.raw, -512.0);
  EXPECT_EQ(a.value, -512.0 * 0.01);
  // Offset applies as for a cable.
  c.offset = 1.5;
  EXPECT_EQ(DecodeAttitudeChannel(c, in.data(), hold.data()).value, -512.0 * 0.01 + 1.5);
  c.offset = 0;
  // A status register not 0: missing, with the reason.
  for (const auto& code : {std::make_pair<uint16_t, ChannelHealth>(1, ChannelHealth::kBurnout),
                           std::make_pair<uint16_t, ChannelHealth>(2, ChannelHealth::kOverRange),
                           std::make_pair<uint16_t, ChannelHealth>(9, ChannelHealth::kBadStatus)}) {
    in[108] = code.first;
    a = DecodeAttitudeChannel(c, in.data(), hold.data());
    EXPECT_EQ(a.health, code.second);
    EXPECT_EQ(a.status_code, code.first);
    EXPECT_TRUE(std::isnan(a.value));
  }
  in[108] = 0;
  // Beyond +/-45 deg: kept (the estimator names it), flagged.
  in[8] = static_cast<uint16_t>(static_cast<int16_t>(4501));
  a = DecodeAttitudeChannel(c, in.data(), hold.data());
  EXPECT_EQ(a.health, ChannelHealth::kBeyondLimit);
  EXPECT_EQ(a.value, 4501 * 0.01);
  in[8] = static_cast<uint16_t>(static_cast<int16_t>(-4500));  // the limit itself is usable
  EXPECT_EQ(DecodeAttitudeChannel(c, in.data(), hold.data()).health, ChannelHealth::kOk);
  // A float32 NaN: bad_value, missing.
  c.format = RegisterFormat::kFloat32;
  c.scale = 1.0;
  SetFloat32(std::numeric_limits<float>::quiet_NaN(), hold.data() + 20);
  c.table = RegisterTable::kHolding;
  c.address = 20;
  c.status_address = -1;
  a = DecodeAttitudeChannel(c, in.data(), hold.data());
  EXPECT_EQ(a.health, ChannelHealth::kBadValue);
  EXPECT_TRUE(std::isnan(a.value));
  // The sample's view: what the estimator gets, and why not.
  InputSample sample;
  EXPECT_TRUE(std::isnan(sample.EstimatorAttitude().roll_deg));  // no inclinometer
  EXPECT_EQ(sample.AttitudeProblem(), "");
  sample.has_attitude = true;
  sample.attitude[0] = {2.0, 200.0, ChannelHealth::kOk, 0};
  sample.attitude[1] = {std::nan(""), 0.0, ChannelHealth::kBurnout, 1};
  EXPECT_EQ(sample.EstimatorAttitude().roll_deg, 2.0);
  EXPECT_TRUE(std::isnan(sample.EstimatorAttitude().pitch_deg));
  EXPECT_EQ(sample.AttitudeProblem(), "pitch_deg burnout (status register 1)");
}

// A machine standing still on a 5 deg gradient, heading 30 deg (rolled and
// pitched), exact readings, an inclinometer without noise.
struct TiltedStandStill {
  Layout layout = Nominal();
  SimulationResult run;
  TiltedStandStill() {
    layout.inclinometer = Inclinometer();
    Trajectory traj;
    EXPECT_TRUE(Trajectory::FromSamples(
                    {0.0, 100.0}, {Pose2(20, 1, DegToRad(30)), Pose2(20, 1, DegToRad(30))}, &traj)
                    .ok());
    SimulationOptions options;
    options.errors = SensorErrorModel::None();
    options.seam.kind = SeamKind::kGradient;
    options.seam.slope_deg = 5.0;
    options.inclinometer.enabled = true;
    options.inclinometer.sigma_deg = 0.0;
    EXPECT_TRUE(Simulate(layout, traj, traj.SampleTimes(10.0), options, &run).ok());
  }
};

TEST(ModbusAdClient, InclinometerThroughTheStandIn) {
  TiltedStandStill s;
  const SimulatedSample& served = s.run.samples[0];
  // Both angles are clearly not level (5 deg gradient at 30 deg heading).
  ASSERT_GT(std::fabs(served.roll_reading_deg), 1.0);
  ASSERT_GT(std::fabs(served.pitch_reading_deg), 1.0);
  EXPECT_NEAR(served.roll_reading_deg, RadToDeg(served.truth3.roll_rad), 1e-9);
  const int port = FreePort();
  AdStandInOptions options;
  options.port = port;
  options.epoch_unix_s = field_test::WallNow();
  options.attitude_channels = {AttitudeChannel(0, 8, 108), AttitudeChannel(1, 9, 109)};
  // The pitch axis reads open circuit from 0.6 s on.
  ASSERT_TRUE(ParseAdFaults("burnout:pitch_deg:0.6", s.layout, &options.faults).ok());
  EXPECT_EQ(options.faults[0].attitude, 1);
  AdStandIn standin(s.layout, s.run, 10.0, options);
  ASSERT_TRUE(standin.Start().ok());
  InputConfig config = ClientConfig(s.layout, port);
  config.attitude_channels = options.attitude_channels;
  ModbusAdClient client(config, s.layout);
  ASSERT_TRUE(client.Connect().ok());
  SessionClock clock;
  InputSample sample;
  ASSERT_TRUE(client.Poll(clock, &sample).ok());
  ASSERT_TRUE(sample.has_attitude);
  for (int axis = 0; axis < 2; ++axis) {
    const double want = axis == 0 ? served.roll_reading_deg : served.pitch_reading_deg;
    EXPECT_EQ(sample.attitude[axis].health, ChannelHealth::kOk);
    // int16 hundredths: rounding is at most half of 0.01 deg.
    EXPECT_NEAR(sample.attitude[axis].value, want, 0.005 + 1e-12) << axis;
    EXPECT_EQ(sample.attitude[axis].value, std::round(want / 0.01) * 0.01) << axis;
  }
  ASSERT_TRUE(field_test::WaitFor(
      [&] { return field_test::WallNow() > options.epoch_unix_s + 0.7; }, 2000));
  ASSERT_TRUE(client.Poll(clock, &sample).ok());
  EXPECT_EQ(sample.attitude[0].health, ChannelHealth::kOk);
  EXPECT_EQ(sample.attitude[1].health, ChannelHealth::kBurnout);
  EXPECT_EQ(sample.attitude[1].status_code, 1);
  EXPECT_TRUE(std::isnan(sample.attitude[1].value));
  EXPECT_TRUE(std::isnan(sample.EstimatorAttitude().pitch_deg));
  // Bad fault items name the axis list.
  std::vector<AdFault> faults;
  EXPECT_NE(ParseAdFaults("burnout:yaw_deg:1", s.layout, &faults).message().find("roll_deg"),
            std::string::npos);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
