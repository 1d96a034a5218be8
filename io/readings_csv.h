// Readings CSV (FORMATS.md): header `t,<transducer ids...>` in any column
// order, matched to the layout by id (unknown extra columns are ignored); an
// empty field or `nan` is a missing reading (NaN). ReadingsParser parses one
// line at a time, so an app can stream from standard input; every error names
// the source, the line and the column.
#ifndef WIREPOSE_IO_READINGS_CSV_H_
#define WIREPOSE_IO_READINGS_CSV_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/csv_table.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {

class ReadingsParser {
 public:
  // `source` names the input in messages ("readings.csv", "<stdin>").
  Status Init(const std::string& header_line, const Layout& layout, const std::string& source);
  // Parses one data line. Missing readings come back as NaN. Fails on a wrong
  // field count, a non-numeric field, a non-finite or backwards time.
  Status Parse(const std::string& line, int line_number, double* t, Eigen::VectorXd* readings);
  // The same, with the inclinometer columns roll_deg, pitch_deg (FORMATS.md)
  // into *attitude (NaN when absent or empty). Init refuses those columns
  // when the layout declares no inclinometer, and one without the other.
  // Values are not range-checked here: the estimator gives a reading beyond
  // +/- 45 deg a defined status (AttitudeSource::kLevelAssumed, pose_estimator.h).
  Status Parse(const std::string& line, int line_number, double* t, Eigen::VectorXd* readings,
               AttitudeReading* attitude);
  bool has_attitude() const { return roll_column_ >= 0; }
  int num_transducers() const { return static_cast<int>(column_of_.size()); }

 private:
  std::string source_;
  int num_columns_ = 0;
  int t_column_ = -1;
  std::vector<int> column_of_;  // per transducer: its column in the file
  int roll_column_ = -1, pitch_column_ = -1;
  std::vector<std::string> header_;
  std::vector<std::string> fields_;
  bool have_previous_t_ = false;
  double previous_t_ = 0.0;
};

// Formats the readings header and one row (`precision` significant digits;
// NaN is written as an empty field).
std::string ReadingsHeader(const Layout& layout);
std::string ReadingsRow(double t, const Eigen::VectorXd& readings, int precision = 10);

}  // namespace wirepose

#endif  // WIREPOSE_IO_READINGS_CSV_H_
