// CSV tables: the comma-separated text every wirepose file but the JSON ones
// uses (FORMATS.md).
//
// A line splits on commas, each field trimmed of blanks and a trailing '\r';
// numbers parse strictly (the whole field). CsvTable reads a whole small file
// (truth, poses, bench data) whose columns are matched by name; every error
// names the source, the line and the column. Streams of readings are parsed
// line by line by io/readings_csv.h on top of these.
#ifndef WIREPOSE_COMMON_CSV_TABLE_H_
#define WIREPOSE_COMMON_CSV_TABLE_H_

#include <string>
#include <vector>

#include "common/status.h"

namespace wirepose {

// Splits on commas; trims blanks and a trailing '\r' from every field.
void SplitCsvLine(const std::string& line, std::vector<std::string>* fields);
// Whole-field strict parse of a finite or non-finite double ("nan", "inf").
bool ParseDouble(const std::string& field, double* value);
// True for a line with nothing but blanks.
bool IsBlankLine(const std::string& line);
// "source:line" or "source:line: column C": the prefix of every CSV message.
std::string CsvWhere(const std::string& source, int line, const std::string& column);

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
  Status RequireColumns(const std::vector<std::string>& names, std::vector<int>* indices) const;
};

Status ParseCsvTable(const std::string& text, const std::string& source, CsvTable* table);
Status ReadCsvTable(const std::string& path, CsvTable* table);

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_CSV_TABLE_H_
