// EstimateRun: the wirepose_estimate pipeline as a library call.
//
// Reads a readings CSV (FORMATS.md) line by line from a stream, converts volts
// to readings when asked (each transducer's calibration,
//   reading = (volts - offset_v) / slope_v_per_unit),
// runs the stateful PoseEstimator on every row and writes one poses row per
// input row (PosesCsvWriter), flushed per row so that a pipe sees each pose as
// soon as its reading arrives. The app and the tests call RunEstimation; the
// app only parses flags, opens files and reports.
//
// A stream survives a bad line: a malformed data row (a wrong field count, a
// field that is not a number such as "12.3.4", a time that is not finite or
// goes backwards, a control byte) becomes one `invalid` poses row whose
// message gives the reason, the estimator is not called (its state is kept)
// and the run goes on: FORMATS.md's one row out per row in holds. With
// options.strict the first malformed row stops the run instead (batch use).
// Errors that stop every run: a file that is not text at its header, no
// header, a missing transducer column, a failed read. Rows already written
// stay in the sink; the caller decides what to do with them (the app abandons
// its temporary output file).
//
// The readings may say how they were sampled (docs/formats.md): optional
// columns `reading_delay_s` and `reading_time_jitter_s` with the same values
// on every row (wirepose_simulate writes them for its sample-and-hold). With
// options.sampling_from_readings they set the estimator's options of the same
// names; a row whose values differ from the first row's is malformed.
//
// Nothing is allocated per row once the first rows have sized the buffers.
#ifndef WIREPOSE_IO_ESTIMATE_RUN_H_
#define WIREPOSE_IO_ESTIMATE_RUN_H_

#include <functional>
#include <istream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "io/run_summary.h"

namespace wirepose {

// Where poses rows go.
class TextSink {
 public:
  virtual ~TextSink() = default;
  virtual Status Write(const std::string& text) = 0;
  virtual Status Flush() = 0;
};

// Rows into an open AtomicOutputFile (not owned); the caller commits.
class AtomicFileSink : public TextSink {
 public:
  explicit AtomicFileSink(AtomicOutputFile* file) : file_(file) {}
  Status Write(const std::string& text) override { return file_->Write(text); }
  Status Flush() override { return file_->Flush(); }

 private:
  AtomicOutputFile* file_;
};

// Rows into a string (tests, fuzzers).
class StringSink : public TextSink {
 public:
  Status Write(const std::string& text) override {
    text_ += text;
    return Status::Ok();
  }
  Status Flush() override { return Status::Ok(); }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

struct EstimateRunOptions {
  // Readings are volts, converted through each transducer's calibration. A
  // layout with a transducer that has no calibration is refused.
  bool volts = false;
  // Stop at the first malformed data row (today's batch behaviour) instead of
  // writing it as an `invalid` row and going on.
  bool strict = false;
  // Apply the readings' own sampling columns (reading_delay_s,
  // reading_time_jitter_s) to the estimator options when present; false:
  // ignore them (the caller set the sampling, e.g. from explicit flags).
  bool sampling_from_readings = true;
  // Called with a one-line note for every malformed row (with its reason),
  // for a header column no reader uses whose name is close to one that is
  // read (a typo), and when the readings' sampling columns are applied or
  // ignored. May be empty.
  std::function<void(const std::string&)> note;
  // Flush the sink after every row (streaming); off only for throughput runs.
  bool flush_every_row = true;
  // Stop after this many data rows (0: no limit). Fuzzers bound their work.
  int max_rows = 0;
  PoseEstimatorOptions estimator;
};

struct EstimateRunSummary {
  int rows = 0;  // data rows read and written
  // Rows by PoseStatus: ok, excluded, alarm, invalid.
  int ok = 0;
  int excluded = 0;
  int alarm = 0;
  int invalid = 0;
  int malformed = 0;  // of the invalid rows, those the parser refused
  // The readings' sampling columns: present, and the values applied (when
  // options.sampling_from_readings).
  bool sampling_columns = false;
  bool sampling_applied = false;
  double reading_delay_s = 0.0;
  double reading_time_jitter_s = 0.0;
  // Per status and per transducer: when and why (io/run_summary.h).
  RunSummary details;
  // "13000 rows: 12990 ok, 6 excluded, 2 alarm, 2 invalid".
  std::string ToString() const;
  // details.Lines(): the counts, alarm and invalid times, transducers out.
  std::vector<std::string> Lines() const { return details.Lines(); }
};

// Converts volts to readings in place with each transducer's calibration;
// NaN stays NaN. Fails if a transducer has no calibration.
Status VoltsToReadings(const Layout& layout, Eigen::VectorXd* values);

// Runs the estimator over `readings` (named `source` in messages: a file name
// or "<stdin>") and writes the poses CSV, header first, into `sink`.
// *summary (optional) counts what was written, also on failure.
Status RunEstimation(const Layout& layout, std::istream& readings, const std::string& source,
                     TextSink* sink, const EstimateRunOptions& options,
                     EstimateRunSummary* summary = nullptr);

}  // namespace wirepose

#endif  // WIREPOSE_IO_ESTIMATE_RUN_H_
