#include "common/csv_table.h"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <system_error>

#include "common/file_util.h"

namespace wirepose {

std::string CsvWhere(const std::string& source, int line, const std::string& column) {
  std::string w = source + ":" + std::to_string(line);
  if (!column.empty()) w += ": column " + column;
  return w;
}

void SplitCsvLine(const std::string& line, std::vector<std::string>* fields) {
  // Reuses the strings already in *fields: no allocation per row once they
  // have grown (the online app parses every sample).
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  size_t n = 0, start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    size_t b = start, e = comma == std::string::npos ? line.size() : comma;
    while (b < e && blank(line[b])) ++b;
    while (e > b && blank(line[e - 1])) --e;
    if (n == fields->size()) fields->emplace_back();
    (*fields)[n++].assign(line, b, e - b);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  fields->resize(n);
}

bool IsBlankLine(const std::string& line) {
  for (char c : line)
    if (c != ' ' && c != '\t' && c != '\r' && c != '\n') return false;
  return true;
}

bool ParseDouble(const std::string& field, double* value) {
  if (field.empty()) return false;
  // Fast path for plain decimals (digits, '-', '.', an exponent): std::from_chars
  // rounds correctly, as strtod does in the "C" locale, at a third of its
  // cost (the online app parses some 25 numbers per sample). Anything it does
  // not consume whole (hex floats, a leading '+' or blank, "inf", "nan",
  // out-of-range values) goes through strtod as before.
  const char first = field.front(), last = field.back();
  if ((std::isdigit(static_cast<unsigned char>(first)) || first == '-' || first == '.') &&
      (std::isdigit(static_cast<unsigned char>(last)) || last == '.')) {
    double v;
    const char* end = field.data() + field.size();
    const std::from_chars_result r = std::from_chars(field.data(), end, v);
    if (r.ec == std::errc() && r.ptr == end) {
      *value = v;
      return true;
    }
  }
  const char* begin = field.c_str();
  char* end = nullptr;
  errno = 0;
  double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0') return false;
  // strtod accepts hex floats and "infinity": fine; overflow gives inf.
  *value = v;
  return true;
}

int CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

Status CsvTable::GetDouble(int row, int column, double* value) const {
  const std::string& f = rows[row][column];
  if (!ParseDouble(f, value)) {
    return InvalidArgument(CsvWhere(source, line_numbers[row], columns[column]) + ": \"" + f +
                           "\" is not a number");
  }
  return Status::Ok();
}

Status CsvTable::RequireColumns(const std::vector<std::string>& names,
                                std::vector<int>* indices) const {
  indices->clear();
  for (const std::string& n : names) {
    int c = Column(n);
    if (c < 0) return InvalidArgument(source + ":1: missing column \"" + n + "\"");
    indices->push_back(c);
  }
  return Status::Ok();
}

Status ParseCsvTable(const std::string& text, const std::string& source, CsvTable* table) {
  *table = CsvTable();
  table->source = source;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  bool have_header = false;
  std::vector<std::string> fields;
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlankLine(line)) continue;
    SplitCsvLine(line, &fields);
    if (!have_header) {
      table->columns = fields;
      have_header = true;
      continue;
    }
    if (fields.size() != table->columns.size()) {
      return InvalidArgument(CsvWhere(source, line_number, "") + ": " +
                             std::to_string(fields.size()) + " fields, header has " +
                             std::to_string(table->columns.size()));
    }
    table->rows.push_back(fields);
    table->line_numbers.push_back(line_number);
  }
  if (!have_header) return InvalidArgument(source + ": empty file (no header)");
  return Status::Ok();
}

Status ReadCsvTable(const std::string& path, CsvTable* table) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseCsvTable(text, path, table);
}

}  // namespace wirepose
