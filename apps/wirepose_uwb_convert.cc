// wirepose_uwb_convert: the public UWB planar dataset (uwb_RUN.csv +
// mocap_RUN.csv) to FORMATS.md readings and truth CSVs, and a stamps table
// that keeps each UWB row's time stamp exactly as the dataset prints it.
//
//   wirepose_uwb_convert --uwb=uwb_fast.csv --mocap=mocap_fast.csv
//     --layout=data/layouts/uwb_planar_rbl.json --readings=R.csv --truth=T.csv
//     [--stamps=S.csv] [--time_offset_s=0]
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "estimator/layout.h"
#include "realdata/uwb_dataset.h"

DEFINE_string(uwb, "", "the dataset's uwb_RUN.csv (stamp + one range per anchor-tag pair)");
DEFINE_string(mocap, "", "the dataset's mocap_RUN.csv (motion-capture truth)");
DEFINE_string(layout, "",
              "layout JSON whose transducers are the UWB file's range columns, in order");
DEFINE_string(readings, "",
              "output readings CSV (t,<transducer ids>), t in s since the first UWB stamp");
DEFINE_string(truth, "",
              "output truth CSV (t,x,y,heading_deg,fault) interpolated at the UWB times");
DEFINE_string(stamps, "", "optional output CSV t,stamp: each row's UWB stamp as printed");
DEFINE_double(time_offset_s, 0.0, "readings stamped t were taken at t + offset on the mocap clock");
DEFINE_double(max_truth_gap_s, 0.1, "longest mocap interval interpolated across (s)");

namespace {

int Fail(const std::string& message) {
  std::fprintf(stderr, "wirepose_uwb_convert: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp(
          "wirepose_uwb_convert",
          "converts the UWB planar dataset to readings and truth CSVs\n"
          "  wirepose_uwb_convert --uwb=uwb_RUN.csv --mocap=mocap_RUN.csv --layout=L.json "
          "--readings=R.csv --truth=T.csv [--stamps=S.csv]",
          &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_uwb.empty() || FLAGS_mocap.empty() || FLAGS_layout.empty() || FLAGS_readings.empty() ||
      FLAGS_truth.empty()) {
    return Fail("--uwb, --mocap, --layout, --readings and --truth are required (see --help)");
  }
  wirepose::Layout layout;
  wirepose::Status s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());
  wirepose::UwbConversionOptions options;
  options.time_offset_s = FLAGS_time_offset_s;
  options.max_truth_gap_s = FLAGS_max_truth_gap_s;
  wirepose::UwbConversion run;
  s = wirepose::LoadUwbRun(FLAGS_uwb, FLAGS_mocap, layout, options, &run);
  if (!s.ok()) return Fail(s.message());

  // All outputs are prepared first, then committed together.
  wirepose::AtomicOutputFile readings, truth, stamps;
  if (!(s = readings.Open(FLAGS_readings)).ok() ||
      !(s = readings.Write(wirepose::UwbReadingsCsv(layout, run))).ok() ||
      !(s = truth.Open(FLAGS_truth)).ok() || !(s = truth.Write(wirepose::UwbTruthCsv(run))).ok()) {
    return Fail(s.message());
  }
  if (!FLAGS_stamps.empty() && (!(s = stamps.Open(FLAGS_stamps)).ok() ||
                                !(s = stamps.Write(wirepose::UwbStampsCsv(run))).ok())) {
    return Fail(s.message());
  }
  if (!(s = readings.Commit()).ok() || !(s = truth.Commit()).ok() ||
      (!FLAGS_stamps.empty() && !(s = stamps.Commit()).ok())) {
    return Fail(s.message());
  }
  LOG(INFO) << "converted " << run.t_s.size() << " of " << run.num_uwb_rows << " UWB rows ("
            << run.num_rows_without_truth << " without truth left out, " << run.num_dropouts
            << " dropouts kept as empty readings; " << run.num_held_mocap_rows
            << " held mocap rows, each repeating the previous pose exactly, left out); t = 0 at "
            << run.epoch_stamp;
  return 0;
}
