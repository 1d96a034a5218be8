// wireposed: the field daemon. Reads the transducers (a Modbus TCP A/D module,
// or a readings CSV), runs the estimator on every sample, and serves the pose
// to the machine's controller (Modbus TCP registers), an MQTT broker and a
// status page, logging every sample and pose (docs/FIELD.md).
//
//   wireposed --config=wireposed.json           run until SIGTERM / SIGINT
//   wireposed --config=wireposed.json --check   validate everything, exit
//
// SIGHUP reopens the logs (logrotate). Errors at start (a bad key, the A/D
// module not answering, a port in use): one line on stderr, exit 1.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <iostream>
#include <string>

#include "apps/internal/app_init.h"
#include "field/daemon.h"
#include "field/daemon_config.h"

DEFINE_string(config, "", "daemon config JSON (FORMATS.md \"Field interfaces\", docs/FIELD.md)");
DEFINE_bool(check, false,
            "validate the config (every key, the layout, the channel map, host names, log_dir) "
            "and exit: 0 when good, 1 with one line per problem");

namespace {

const char kUsage[] =
    "field daemon: A/D module (Modbus TCP) or readings CSV in; pose out to a PLC (Modbus TCP "
    "server), MQTT and a status page; every sample and pose logged for replay.\n"
    "  wireposed --config=wireposed.json [--check]\n"
    "  SIGTERM/SIGINT stop, SIGHUP reopens the logs. docs/FIELD.md has the config keys.";

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wireposed", kUsage, &argc, &argv, &exit_code)) return exit_code;
  if (FLAGS_config.empty()) {
    std::cerr << "wireposed: --config is required (see --help)\n";
    return 1;
  }
  wirepose::field::DaemonConfig config;
  wirepose::field::ConfigErrors errors;
  bool ok = wirepose::field::LoadDaemonConfig(FLAGS_config, &config, &errors);
  if (ok || FLAGS_check) ok = wirepose::field::CheckDaemonEnvironment(config, &errors) && ok;
  if (!ok) {
    if (FLAGS_check) {
      for (const std::string& e : errors.messages) std::cerr << "wireposed: " << e << "\n";
    } else {
      std::cerr << "wireposed: " << errors.messages.front();
      if (errors.messages.size() > 1)
        std::cerr << " (and " << errors.messages.size() - 1 << " more: run with --check)";
      std::cerr << "\n";
    }
    return 1;
  }
  if (FLAGS_check) {
    std::cout << "wireposed: " << FLAGS_config
              << ": config ok: " << wirepose::field::DescribeConfig(config) << "\n";
    return 0;
  }
  const wirepose::field::DaemonLog log = [](int severity, const std::string& message) {
    if (severity >= 2) {
      LOG(ERROR) << message;
    } else if (severity == 1) {
      LOG(WARNING) << message;
    } else {
      LOG(INFO) << message;
    }
  };
  return wirepose::field::RunDaemon(config, log, std::cerr);
}
