// RunSummary: what a run of the estimator did, in words a field engineer
// reads: rows by status (ok / excluded / alarm / invalid, and how many
// invalid rows were malformed input), when the alarms and invalid rows
// happened, and every transducer that was out of the fit, when and why:
//
//   366 rows: 150 ok, 208 excluded, 0 alarm, 8 invalid
//   T2 out of the fit from 30.0 s to the end (73.0 s), 216 rows: isolated 185,
//     recovering 31; at 30.0 s: "<the estimator's message>"
//
// It is fed one row at a time, from the estimator's PoseReports
// (wirepose_estimate) or from a poses CSV read back (wirepose_compare), and
// allocates nothing per row once built, except when a transducer's outage
// starts (its first message is kept).
//
//   RunSummary summary(layout transducer ids);
//   for each row: summary.AddReport(estimator.Update(t, readings));
//   for (const std::string& line : summary.Lines()) std::cerr << line << "\n";
#ifndef WIREPOSE_IO_RUN_SUMMARY_H_
#define WIREPOSE_IO_RUN_SUMMARY_H_

#include <array>
#include <limits>
#include <string>
#include <vector>

#include "estimator/pose_estimator.h"

namespace wirepose {

class RunSummary {
 public:
  // The reasons a transducer is out of the fit (TransducerReport::reason);
  // "excluded" stands for a poses file that only has the `excluded` column,
  // "other" for any text not listed.
  static const std::vector<std::string>& ReasonNames();

  RunSummary() = default;
  explicit RunSummary(std::vector<std::string> transducer_ids);

  // One estimator row.
  void AddReport(const PoseReport& report);
  // One row from its parts: `reasons` (one per transducer, "" when used) may
  // be null, then `excluded_ids` (';'-joined) says who was out (and the
  // number of cables in the fit is unknown).
  void AddRow(double t, PoseStatus status, const std::vector<std::string>* reasons,
              const std::string& excluded_ids, const std::string& message);
  // A row the readings parser refused (an `invalid` row with no estimate).
  void AddMalformed(double t, const std::string& message);

  int rows() const { return rows_; }
  int count(PoseStatus status) const { return by_status_[static_cast<int>(status)]; }
  int malformed() const { return malformed_; }

  // One time a transducer was out of the fit: consecutive rows (rows without
  // a per-transducer verdict, such as malformed ones, neither break nor
  // extend it).
  struct Outage {
    int transducer = -1;
    double t_first = 0.0, t_last = 0.0;
    int rows = 0;
    std::array<int, 9> reason_rows{};  // per ReasonNames()
    std::string first_message;         // the first non-empty row message during it
    double first_message_t = 0.0;      // and its row time
    // Fewest transducers in the fit on a row of the outage (rows with a
    // per-transducer verdict); 3 means no redundancy left.
    int min_in_fit = std::numeric_limits<int>::max();
  };
  const std::vector<Outage>& outages() const { return outages_; }
  // Still out at the last row.
  bool OutLastRow(const Outage& outage) const;
  const std::vector<std::string>& transducer_ids() const { return ids_; }

  // "366 rows: 150 ok, 208 excluded, 0 alarm, 8 invalid (3 malformed input rows)".
  std::string CountsLine() const;
  // CountsLine, then a line per status with rows (alarm, invalid: first and
  // last time, first message), then the transducers out of the fit, most rows
  // first: for each of the first `max_transducers`, a line per outage (the
  // longest `max_outages_per_transducer`, in time order; shorter ones
  // counted), the others together in one line; last, for a run whose
  // attitude was modelled, the rows from the inclinometer and taken as level.
  std::vector<std::string> Lines(int max_outages_per_transducer = 3, int max_transducers = 6) const;

 private:
  struct StatusSpan {
    double t_first = std::numeric_limits<double>::quiet_NaN();
    double t_last = std::numeric_limits<double>::quiet_NaN();
    std::string first_message;
  };
  void Count(double t, PoseStatus status, const std::string& message);
  void Transducer(int i, double t, int reason, const std::string& message, int in_fit);
  static int ReasonIndex(const char* begin, size_t length);

  std::vector<std::string> ids_;
  int rows_ = 0;
  std::array<int, 4> by_status_{};
  std::array<int, 4> by_attitude_{};  // rows with a pose, by AttitudeSource
  std::array<StatusSpan, 4> spans_;
  int malformed_ = 0;
  std::string first_malformed_;
  double t_end_ = std::numeric_limits<double>::quiet_NaN();
  std::vector<int> open_;  // per transducer: index of its open outage, or -1
  std::vector<Outage> outages_;
};

}  // namespace wirepose

#endif  // WIREPOSE_IO_RUN_SUMMARY_H_
