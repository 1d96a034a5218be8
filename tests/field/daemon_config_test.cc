// The daemon config: the shipped example parses, and every malformed key is
// refused with its path (FORMATS.md "Field interfaces", docs/FIELD.md).
#include "field/daemon_config.h"

#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using json = nlohmann::json;
using field_test::SourcePath;

json BaseConfig() {
  json c = json::parse(field_test::ReadText(SourcePath("data/field/wireposed.json")));
  c["layout"] = SourcePath("data/layouts/ic9254_nominal.json");
  c["log_dir"] = "/tmp";
  return c;
}

bool Parse(const json& c, DaemonConfig* config, ConfigErrors* errors) {
  return ParseDaemonConfig(c.dump(), "c.json", "/tmp", config, errors);
}

std::string AllErrors(const ConfigErrors& e) {
  std::string all;
  for (const std::string& m : e.messages) all += m + "\n";
  return all;
}

TEST(DaemonConfig, ShippedExampleParses) {
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(LoadDaemonConfig(SourcePath("data/field/wireposed.json"), &config, &errors))
      << AllErrors(errors);
  EXPECT_EQ(config.input.type, InputType::kModbusTcp);
  EXPECT_EQ(config.input.port, 1502);
  EXPECT_EQ(config.input.poll_hz, 5.0);
  ASSERT_EQ(config.input.channels.size(), 4u);
  // Channels come back in layout order with their transducer index.
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(config.input.channels[i].transducer, i);
    EXPECT_EQ(config.input.channels[i].address, i);
    EXPECT_EQ(config.input.channels[i].status_address, 100 + i);
    EXPECT_EQ(config.input.channels[i].quantity, ChannelQuantity::kVolts);
  }
  EXPECT_TRUE(config.plc.enabled);
  EXPECT_EQ(config.plc.host, "127.0.0.1");
  EXPECT_EQ(config.plc.port, 1503);
  EXPECT_TRUE(config.mqtt.enabled);
  EXPECT_EQ(config.mqtt.topic, "wirepose/machine1");
  EXPECT_EQ(config.status_page.machine_outline.size(), 8u);
  EXPECT_EQ(config.estimator.reading_delay_s, 0.1);
  EXPECT_EQ(config.estimator.reading_time_jitter_s, 0.0577);
  // The layout path resolves against the config's directory.
  EXPECT_EQ(config.layout_path, SourcePath("data/field/../layouts/ic9254_nominal.json"));
  // Default channel map of the stand-in equals the example's.
  const std::vector<ChannelConfig> d = DefaultChannels(config.layout);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(d[i].scale, config.input.channels[i].scale);
    EXPECT_EQ(d[i].address, config.input.channels[i].address);
    EXPECT_EQ(d[i].status_address, config.input.channels[i].status_address);
  }
}

TEST(DaemonConfig, EstimatorFlagsListEveryKeyWithItsValue) {
  DaemonConfig config;
  ConfigErrors errors;
  json c = BaseConfig();
  c["estimator"] = {{"reading_delay_s", 0.1},
                    {"loss", "cauchy"},
                    {"check_rate", false},
                    {"recovery_samples", 7},
                    {"loss_scale_sigmas", 2.5}};
  ASSERT_TRUE(Parse(c, &config, &errors)) << AllErrors(errors);
  // The 22 options wirepose_estimate has flags for.
  ASSERT_EQ(config.estimator_flags.size(), 22u);
  EXPECT_TRUE(config.estimator_not_in_flags.empty());
  EXPECT_EQ(config.estimator_options.size(), EstimatorKeys().size());
  auto has = [&](const std::string& f) {
    return std::find(config.estimator_flags.begin(), config.estimator_flags.end(), f) !=
           config.estimator_flags.end();
  };
  EXPECT_TRUE(has("--reading_delay_s=0.1"));
  EXPECT_TRUE(has("--loss=cauchy"));
  EXPECT_TRUE(has("--check_rate=false"));
  EXPECT_TRUE(has("--recovery_samples=7"));
  EXPECT_TRUE(has("--loss_scale=2.5"));  // the flag's name for loss_scale_sigmas
  // Defaults are listed too: a replay does not rely on them.
  EXPECT_TRUE(has("--max_gap_s=1"));
  EXPECT_TRUE(has("--horizontal_alert_limit_m=inf"));
  EXPECT_EQ(config.estimator.loss, RobustLoss::kCauchy);
  EXPECT_FALSE(config.estimator.check_rate);
  EXPECT_EQ(config.estimator.recovery_samples, 7);
  EXPECT_EQ(config.estimator.loss_scale_sigmas, 2.5);

  // Every field of the options table is a key; one wirepose_estimate cannot
  // set is named (the replay would differ).
  c["estimator"] = {{"max_iterations", 30}, {"machine_side_local", {0.0, 1.0}}};
  ConfigErrors e2;
  ASSERT_TRUE(Parse(c, &config, &e2)) << AllErrors(e2);
  EXPECT_EQ(config.estimator.max_iterations, 30);
  EXPECT_EQ(config.estimator.machine_side_local, Eigen::Vector2d(0.0, 1.0));
  EXPECT_EQ(config.estimator_not_in_flags,
            (std::vector<std::string>{"max_iterations", "machine_side_local"}));
}

TEST(DaemonConfig, FileInput) {
  DaemonConfig config;
  ConfigErrors errors;
  json c = BaseConfig();
  c["input"] = {{"type", "file"}, {"path", "r.csv"}, {"pace", "fast"}, {"exit_at_end", true}};
  ASSERT_TRUE(Parse(c, &config, &errors)) << AllErrors(errors);
  EXPECT_EQ(config.input.type, InputType::kFile);
  EXPECT_EQ(config.input.path, "/tmp/r.csv");
  EXPECT_EQ(config.input.pace, FilePace::kFast);
  EXPECT_TRUE(config.input.exit_at_end);
}

struct BadCase {
  const char* name;
  std::function<void(json*)> mutate;
  const char* expected;  // a substring of the message, with the key's path
};

TEST(DaemonConfig, EveryMalformedKeyIsNamedWithItsPath) {
  const std::vector<BadCase> cases = {
      {"unknown top key", [](json* c) { (*c)["stale_after"] = 5; },
       "c.json: stale_after: unknown key (did you mean \"stale_after_ms\"?)"},
      {"unknown input key", [](json* c) { (*c)["input"]["pol_hz"] = 5; },
       "input.pol_hz: unknown key (did you mean \"poll_hz\"?)"},
      {"unknown channel key", [](json* c) { (*c)["input"]["channels"][2]["regster"] = 5; },
       "input.channels[2].regster: unknown key (did you mean \"register\"?)"},
      {"unknown plc key", [](json* c) { (*c)["plc"]["prt"] = 1; }, "plc.prt: unknown key"},
      {"unknown mqtt key", [](json* c) { (*c)["mqtt"]["topik"] = "a"; }, "mqtt.topik: unknown key"},
      {"unknown estimator key", [](json* c) { (*c)["estimator"]["reading_delay"] = 0.1; },
       "estimator.reading_delay: unknown key (did you mean \"reading_delay_s\"?)"},
      {"unknown status page key", [](json* c) { (*c)["status_page"]["hots"] = "127.0.0.1"; },
       "status_page.hots: unknown key"},
      {"missing layout", [](json* c) { c->erase("layout"); }, "layout: missing"},
      {"layout not found", [](json* c) { (*c)["layout"] = "/nonexistent/l.json"; },
       "layout: /nonexistent/l.json"},
      {"missing input", [](json* c) { c->erase("input"); }, "input: missing"},
      {"bad input type", [](json* c) { (*c)["input"]["type"] = "modbus"; },
       "input.type: \"modbus\" is not one of modbus_tcp, file"},
      {"poll_hz too high", [](json* c) { (*c)["input"]["poll_hz"] = 500; },
       "input.poll_hz: must be in [1, 100], not 500"},
      {"poll_hz a string", [](json* c) { (*c)["input"]["poll_hz"] = "5"; },
       "input.poll_hz: must be a number, not string"},
      {"timeout too long", [](json* c) { (*c)["input"]["timeout_ms"] = 5000; },
       "input.timeout_ms: must be an integer in [10, 800]"},
      {"port zero", [](json* c) { (*c)["input"]["port"] = 0; }, "input.port: must be an integer"},
      {"port fraction", [](json* c) { (*c)["input"]["port"] = 1502.5; },
       "input.port: must be an integer, not number"},
      {"bad host", [](json* c) { (*c)["input"]["host"] = "a b"; },
       "input.host: \"a b\" is not a host name"},
      {"channels not array", [](json* c) { (*c)["input"]["channels"] = 3; },
       "input.channels: must be an array"},
      {"unknown transducer", [](json* c) { (*c)["input"]["channels"][0]["transducer"] = "T9"; },
       "input.channels[0].transducer: \"T9\" is not a transducer of the layout"},
      {"duplicate transducer", [](json* c) { (*c)["input"]["channels"][1]["transducer"] = "T1"; },
       "input.channels[1].transducer: \"T1\" has a channel already"},
      {"missing channel", [](json* c) { (*c)["input"]["channels"].erase(3); },
       "input.channels: no channel for layout transducer \"T4\""},
      {"bad table", [](json* c) { (*c)["input"]["channels"][0]["table"] = "inputs"; },
       "input.channels[0].table: \"inputs\" is not one of input, holding (did you mean "
       "\"input\"?)"},
      {"bad format", [](json* c) { (*c)["input"]["channels"][0]["format"] = "float"; },
       "input.channels[0].format: \"float\" is not one of uint16, int16, float32"},
      {"bad quantity", [](json* c) { (*c)["input"]["channels"][0]["quantity"] = "mm"; },
       "input.channels[0].quantity: \"mm\" is not one of volts, length"},
      {"register out of range", [](json* c) { (*c)["input"]["channels"][0]["register"] = 70000; },
       "input.channels[0].register: must be an integer in [0, 65535]"},
      {"float32 at the last register",
       [](json* c) {
         (*c)["input"]["channels"][0]["format"] = "float32";
         (*c)["input"]["channels"][0]["register"] = 65535;
       },
       "input.channels[0].register: must be an integer in [0, 65534]"},
      {"zero scale", [](json* c) { (*c)["input"]["channels"][0]["scale"] = 0; },
       "input.channels[0].scale: must not be 0"},
      {"register used twice", [](json* c) { (*c)["input"]["channels"][1]["register"] = 0; },
       "input.channels: input register 0 is used twice: the value of \"T1\" and the value of "
       "\"T2\""},
      {"status register on a value",
       [](json* c) { (*c)["input"]["channels"][0]["status_register"] = 2; },
       "input register 2 is used twice: the status register of \"T1\" and the value of \"T3\""},
      {"plc host a name", [](json* c) { (*c)["plc"]["host"] = "localhost"; },
       "plc.host: \"localhost\" is not an IPv4 address to listen on"},
      {"plc unit", [](json* c) { (*c)["plc"]["unit"] = 300; },
       "plc.unit: must be an integer in [0, 255]"},
      {"qos 3", [](json* c) { (*c)["mqtt"]["qos"] = 3; }, "mqtt.qos: must be an integer in [0, 2]"},
      {"topic wildcard", [](json* c) { (*c)["mqtt"]["topic"] = "a/#"; },
       "mqtt.topic: \"a/#\" must be a non-empty topic without wildcards"},
      {"password without user", [](json* c) { (*c)["mqtt"]["password"] = "x"; },
       "mqtt.username: missing (a password needs a username)"},
      {"password file missing",
       [](json* c) {
         (*c)["mqtt"]["username"] = "u";
         (*c)["mqtt"]["password_file"] = "/nonexistent/pw";
       },
       "mqtt.password_file: "},
      {"tls file missing",
       [](json* c) {
         (*c)["mqtt"]["tls"] = {{"cafile", "/nonexistent/ca.pem"}};
       },
       "mqtt.tls.cafile: "},
      {"tls without ca", [](json* c) { (*c)["mqtt"]["tls"] = json::object(); },
       "mqtt.tls: needs cafile or capath"},
      {"tls version",
       [](json* c) {
         (*c)["mqtt"]["tls"] = {{"capath", "/tmp"}, {"version", "ssl3"}};
       },
       "mqtt.tls.version: \"ssl3\" is not one of tlsv1.2, tlsv1.3"},
      {"same port twice", [](json* c) { (*c)["status_page"]["port"] = 1503; },
       "status_page.port: same port as plc.port"},
      {"outline point", [](json* c) { (*c)["status_page"]["machine_outline"][1] = {1}; },
       "status_page.machine_outline[1]: must be [x, y]"},
      {"stale shorter than a poll", [](json* c) { (*c)["stale_after_ms"] = 100; },
       "stale_after_ms: must be longer than one poll period (200 ms)"},
      {"estimator value type", [](json* c) { (*c)["estimator"]["check_rate"] = "no"; },
       "estimator.check_rate: estimator option \"check_rate\": expected true or false"},
      {"estimator loss", [](json* c) { (*c)["estimator"]["loss"] = "huberr"; },
       "estimator.loss: estimator option \"loss\": expected none, huber or cauchy"},
      {"estimator integer", [](json* c) { (*c)["estimator"]["recovery_samples"] = 2.5; },
       "estimator.recovery_samples: estimator option \"recovery_samples\": expected an integer"},
      {"estimator object", [](json* c) { (*c)["estimator"]["max_gap_s"] = json::object(); },
       "estimator.max_gap_s: must be a number, true / false, a text or [x, y]"},
      {"estimator option the estimator refuses",
       [](json* c) { (*c)["estimator"]["false_alarm_probability"] = 2.0; },
       "estimator.false_alarm_probability: estimator option \"false_alarm_probability\" = 2: "
       "estimator options: false_alarm_probability must be in (0, 0.5)"},
      {"no output",
       [](json* c) {
         c->erase("plc");
         c->erase("mqtt");
         c->erase("status_page");
         c->erase("log_dir");
       },
       "no output"},
      {"top level not an object", [](json* c) { *c = json::array(); }, "must be a JSON object"},
  };
  for (const BadCase& bad : cases) {
    json c = BaseConfig();
    bad.mutate(&c);
    DaemonConfig config;
    ConfigErrors errors;
    EXPECT_FALSE(Parse(c, &config, &errors)) << bad.name;
    EXPECT_NE(AllErrors(errors).find(bad.expected), std::string::npos)
        << bad.name << ": expected \"" << bad.expected << "\" in:\n"
        << AllErrors(errors);
  }
}

TEST(DaemonConfig, CollectsEveryProblemAndSyntaxErrorsHaveLineAndColumn) {
  json c = BaseConfig();
  c["input"]["pol_hz"] = 5;
  c["plc"]["prt"] = 1;
  c["mqtt"]["qos"] = 7;
  DaemonConfig config;
  ConfigErrors errors;
  EXPECT_FALSE(Parse(c, &config, &errors));
  EXPECT_EQ(errors.messages.size(), 3u) << AllErrors(errors);

  ConfigErrors syntax;
  EXPECT_FALSE(
      ParseDaemonConfig("{\n  \"layout\": 1,\n  oops\n}", "c.json", "/tmp", &config, &syntax));
  ASSERT_EQ(syntax.messages.size(), 1u);
  EXPECT_EQ(syntax.messages[0].rfind("c.json:3:", 0), 0u) << syntax.messages[0];

  ConfigErrors dup;
  EXPECT_FALSE(ParseDaemonConfig("{\"log_dir\": \"a\", \"log_dir\": \"b\"}", "c.json", "/tmp",
                                 &config, &dup));
  EXPECT_NE(AllErrors(dup).find("appears twice"), std::string::npos);
}

TEST(DaemonConfig, CommentKeysAreIgnoredAtEveryLevel) {
  json c = BaseConfig();
  c["x-note"] = "top";
  c["input"]["x-note"] = "input";
  c["input"]["channels"][0]["x-wiring"] = "terminal 3";
  DaemonConfig config;
  ConfigErrors errors;
  EXPECT_TRUE(Parse(c, &config, &errors)) << AllErrors(errors);
}

TEST(DaemonConfig, VoltsNeedACalibration) {
  field_test::TempDir dir;
  json layout = json::parse(field_test::ReadText(SourcePath("data/layouts/ic9254_nominal.json")));
  layout["transducers"][2].erase("calibration");
  field_test::WriteText(dir / "l.json", layout.dump());
  json c = BaseConfig();
  c["layout"] = dir / "l.json";
  DaemonConfig config;
  ConfigErrors errors;
  EXPECT_FALSE(Parse(c, &config, &errors));
  EXPECT_NE(AllErrors(errors).find("input.channels[2].quantity: volts, but transducer \"T3\" has "
                                   "no calibration"),
            std::string::npos)
      << AllErrors(errors);
  c["input"]["channels"][2]["quantity"] = "length";
  ConfigErrors ok;
  EXPECT_TRUE(Parse(c, &config, &ok)) << AllErrors(ok);
}

// The nominal layout with an inclinometer (FORMATS.md "inclinometer"), and the
// shipped config reading its two axes (int16 hundredths of a degree, status
// registers 108 and 109).
json InclinometerConfig(const field_test::TempDir& dir) {
  json layout = json::parse(field_test::ReadText(SourcePath("data/layouts/ic9254_nominal.json")));
  layout["inclinometer"] = {{"sigma_deg", 0.1}};
  field_test::WriteText(dir / "tilt.json", layout.dump());
  json c = BaseConfig();
  c["layout"] = dir / "tilt.json";
  c["input"]["channels"].push_back({{"attitude", "roll_deg"},
                                    {"register", 8},
                                    {"table", "input"},
                                    {"format", "int16"},
                                    {"scale", 0.01},
                                    {"offset", 0},
                                    {"quantity", "degrees"},
                                    {"status_register", 108}});
  c["input"]["channels"].push_back(
      {{"attitude", "pitch_deg"}, {"register", 9}, {"format", "int16"}, {"scale", 0.01}});
  return c;
}

TEST(DaemonConfig, InclinometerChannels) {
  field_test::TempDir dir;
  const json c = InclinometerConfig(dir);
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(Parse(c, &config, &errors)) << AllErrors(errors);
  ASSERT_EQ(config.input.channels.size(), 4u);  // the transducers', as before
  ASSERT_EQ(config.input.attitude_channels.size(), 2u);
  const ChannelConfig& roll = config.input.attitude_channels[0];
  const ChannelConfig& pitch = config.input.attitude_channels[1];
  EXPECT_EQ(roll.attitude, 0);
  EXPECT_EQ(roll.transducer, -1);
  EXPECT_EQ(roll.address, 8);
  EXPECT_EQ(roll.format, RegisterFormat::kInt16);
  EXPECT_EQ(roll.scale, 0.01);
  EXPECT_EQ(roll.quantity, ChannelQuantity::kDegrees);
  EXPECT_EQ(roll.status_address, 108);
  EXPECT_EQ(pitch.attitude, 1);
  EXPECT_EQ(pitch.address, 9);
  EXPECT_EQ(pitch.quantity, ChannelQuantity::kDegrees);  // the default for an axis
  EXPECT_EQ(pitch.status_address, -1);
  EXPECT_EQ(AllChannels(config.input).size(), 6u);
  // A layout with an inclinometer and no attitude channel is allowed (the
  // daemon warns: every pose level_assumed).
  json none = c;
  none["input"]["channels"].erase(5);
  none["input"]["channels"].erase(4);
  ConfigErrors e2;
  ASSERT_TRUE(Parse(none, &config, &e2)) << AllErrors(e2);
  EXPECT_TRUE(config.input.attitude_channels.empty());
}

TEST(DaemonConfig, InclinometerChannelRefusals) {
  field_test::TempDir dir;
  const json base = InclinometerConfig(dir);
  const std::vector<BadCase> cases = {
      {"no inclinometer in the layout",
       [](json* c) { (*c)["layout"] = SourcePath("data/layouts/ic9254_nominal.json"); },
       "c.json: input.channels[4].attitude: an inclinometer channel, but the layout declares no "
       "inclinometer"},
      {"axis twice", [](json* c) { (*c)["input"]["channels"][5]["attitude"] = "roll_deg"; },
       "input.channels[5].attitude: \"roll_deg\" has a channel already"},
      {"one axis only", [](json* c) { (*c)["input"]["channels"].erase(5); },
       "input.channels: an inclinometer channel for roll_deg but none for pitch_deg (both axes "
       "or none)"},
      {"only pitch", [](json* c) { (*c)["input"]["channels"].erase(4); },
       "input.channels: an inclinometer channel for pitch_deg but none for roll_deg"},
      {"quantity volts", [](json* c) { (*c)["input"]["channels"][4]["quantity"] = "volts"; },
       "input.channels[4].quantity: \"volts\", but an inclinometer axis is read in \"degrees\""},
      {"quantity typo", [](json* c) { (*c)["input"]["channels"][4]["quantity"] = "degree"; },
       "input.channels[4].quantity: \"degree\" is not one of volts, length, degrees (did you mean "
       "\"degrees\"?)"},
      {"degrees on a cable", [](json* c) { (*c)["input"]["channels"][0]["quantity"] = "degrees"; },
       "input.channels[0].quantity: \"degrees\" is for an inclinometer axis"},
      {"axis name typo", [](json* c) { (*c)["input"]["channels"][4]["attitude"] = "rol_deg"; },
       "input.channels[4].attitude: \"rol_deg\" is not one of roll_deg, pitch_deg (did you mean "
       "\"roll_deg\"?)"},
      {"key typo", [](json* c) { (*c)["input"]["channels"][4]["atitude"] = "x"; },
       "input.channels[4].atitude: unknown key (did you mean \"attitude\"?)"},
      {"transducer and attitude",
       [](json* c) { (*c)["input"]["channels"][4]["transducer"] = "T1"; },
       "input.channels[4]: give \"transducer\" (a cable) or \"attitude\" (an inclinometer axis), "
       "not both"},
      {"register of a cable", [](json* c) { (*c)["input"]["channels"][5]["register"] = 2; },
       "input.channels: input register 2 is used twice: the value of \"T3\" and the value of "
       "\"pitch_deg\""},
      {"status register of a cable",
       [](json* c) { (*c)["input"]["channels"][4]["status_register"] = 101; },
       "input register 101 is used twice: the status register of \"T2\" and the status register "
       "of \"roll_deg\""},
      {"no register", [](json* c) { (*c)["input"]["channels"][4].erase("register"); },
       "input.channels[4].register: missing (an integer)"},
      {"zero scale", [](json* c) { (*c)["input"]["channels"][5]["scale"] = 0; },
       "input.channels[5].scale: must not be 0"},
  };
  for (const BadCase& bad : cases) {
    json c = base;
    bad.mutate(&c);
    DaemonConfig config;
    ConfigErrors errors;
    EXPECT_FALSE(Parse(c, &config, &errors)) << bad.name;
    EXPECT_NE(AllErrors(errors).find(bad.expected), std::string::npos)
        << bad.name << ": expected \"" << bad.expected << "\" in\n"
        << AllErrors(errors);
    // Every message names the config and a path.
    for (const std::string& m : errors.messages) EXPECT_EQ(m.rfind("c.json: ", 0), 0u) << m;
  }
  // Without a layout inclinometer, two axes give one message per channel, and
  // no "both axes" message on top.
  json c = base;
  c["layout"] = SourcePath("data/layouts/ic9254_nominal.json");
  c["input"]["channels"].erase(5);
  DaemonConfig config;
  ConfigErrors errors;
  EXPECT_FALSE(Parse(c, &config, &errors));
  EXPECT_EQ(errors.messages.size(), 1u) << AllErrors(errors);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
