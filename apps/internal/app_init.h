// Start-up shared by every wirepose app: the usage text, --help (the app's own
// flags only, not glog's, exit 0), gflags parsing, glog to stderr, and a
// refusal of stray positional arguments (one line on stderr, exit 1).
//
//   int main(int argc, char** argv) {
//     int exit_code = 0;
//     if (!wirepose::apps::InitApp("wirepose_estimate", kUsage, &argc, &argv, &exit_code))
//       return exit_code;
//     ...
#ifndef WIREPOSE_APPS_INTERNAL_APP_INIT_H_
#define WIREPOSE_APPS_INTERNAL_APP_INIT_H_

#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdio>
#include <cstring>

namespace wirepose {
namespace apps {

// False when the app must stop now with *exit_code (help shown, or a bad
// argument reported); `name` is the binary's name, which also selects the
// flags --help lists (those defined in apps/<name>.cc).
inline bool InitApp(const char* name, const char* usage, int* argc, char*** argv, int* exit_code) {
  gflags::SetUsageMessage(usage);
  for (int i = 1; i < *argc; ++i) {
    const char* a = (*argv)[i];
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-help") == 0 ||
        std::strcmp(a, "-h") == 0) {
      gflags::ShowUsageWithFlagsRestrict((*argv)[0], name);
      *exit_code = 0;
      return false;
    }
  }
  gflags::ParseCommandLineFlags(argc, argv, true);
  FLAGS_logtostderr = true;
  google::InitGoogleLogging((*argv)[0]);
  if (*argc > 1) {
    std::fprintf(stderr, "%s: unexpected argument \"%s\" (see --help)\n", name, (*argv)[1]);
    *exit_code = 1;
    return false;
  }
  return true;
}

}  // namespace apps
}  // namespace wirepose

#endif  // WIREPOSE_APPS_INTERNAL_APP_INIT_H_
