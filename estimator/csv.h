// CSV readings and tables, as in FORMATS.md.
//
// Readings: header `t,<transducer ids...>` in any column order, matched to the
// layout by id (unknown extra columns are ignored); an empty field or `nan` is a
// missing reading (NaN). ReadingsParser parses one line at a time, so an app can
// stream from standard input; every error names the source, the line and the
// column. CsvTable reads a whole small file (truth, poses, bench data) whose
// columns are matched by name.
#ifndef WIREPOSE_ESTIMATOR_CSV_H_
#define WIREPOSE_ESTIMATOR_CSV_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "estimator/layout.h"
#include "estimator/status.h"

namespace wirepose {

// Splits on commas; trims blanks and a trailing '\r' from every field.
void SplitCsvLine(const std::string& line, std::vector<std::string>* fields);
// Whole-field strict parse of a finite or non-finite double ("nan", "inf").
bool ParseDouble(const std::string& field, double* value);
// True for a line with nothing but blanks.
bool IsBlankLine(const std::string& line);

class ReadingsParser {
 public:
  // `source` names the input in messages ("readings.csv", "<stdin>").
  Status Init(const std::string& header_line, const Layout& layout,
              const std::string& source);
  // Parses one data line. Missing readings come back as NaN. Fails on a wrong
  // field count, a non-numeric field, a non-finite or backwards time.
  Status Parse(const std::string& line, int line_number, double* t,
               Eigen::VectorXd* readings);
  int num_transducers() const { return static_cast<int>(column_of_.size()); }

 private:
  std::string source_;
  int num_columns_ = 0;
  int t_column_ = -1;
  std::vector<int> column_of_;  // per transducer: its column in the file
  std::vector<std::string> header_;
  std::vector<std::string> fields_;
  bool have_previous_t_ = false;
  double previous_t_ = 0.0;
};

// Formats the readings header and one row (`precision` significant digits;
// NaN is written as an empty field).
std::string ReadingsHeader(const Layout& layout);
std::string ReadingsRow(double t, const Eigen::VectorXd& readings, int precision = 10);

// A small CSV file held whole: a header of names and rows of fields.
struct CsvTable {
  std::string source;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;  // file line of each row

  int Column(const std::string& name) const;  // -1 when absent
  // The number in rows[row][column]; the message names line and column.
  Status GetDouble(int row, int column, double* value) const;
  // Column indices for `names`, or an error naming the first one missing.
  Status RequireColumns(const std::vector<std::string>& names,
                        std::vector<int>* indices) const;
};

Status ParseCsvTable(const std::string& text, const std::string& source, CsvTable* table);
Status ReadCsvTable(const std::string& path, CsvTable* table);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_CSV_H_
