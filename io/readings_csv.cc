#include "io/readings_csv.h"

#include <cmath>
#include <cstdio>
#include <map>

namespace wirepose {

Status ReadingsParser::Init(const std::string& header_line, const Layout& layout,
                            const std::string& source) {
  source_ = source;
  SplitCsvLine(header_line, &header_);
  num_columns_ = static_cast<int>(header_.size());
  have_previous_t_ = false;
  std::map<std::string, int> col;
  for (int i = 0; i < num_columns_; ++i) {
    if (header_[i].empty()) {
      return InvalidArgument(CsvWhere(source, 1, std::to_string(i + 1)) +
                             ": empty column name in the header (is this a readings CSV?)");
    }
    if (!col.emplace(header_[i], i).second) {
      return InvalidArgument(CsvWhere(source, 1, header_[i]) + ": duplicate column");
    }
  }
  auto it = col.find("t");
  if (it == col.end()) {
    return InvalidArgument(CsvWhere(source, 1, "") +
                           ": header has no column \"t\" (expected t,<transducer ids>)");
  }
  t_column_ = it->second;
  column_of_.assign(layout.num_transducers(), -1);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    auto c = col.find(layout.transducers[i].id);
    if (c == col.end()) {
      return InvalidArgument(CsvWhere(source, 1, "") + ": no column for transducer \"" +
                             layout.transducers[i].id + "\"");
    }
    column_of_[i] = c->second;
  }
  roll_column_ = pitch_column_ = -1;
  for (const char* name : {"roll_deg", "pitch_deg"}) {
    auto c = col.find(name);
    if (c == col.end()) continue;
    if (!layout.inclinometer) {
      return InvalidArgument(CsvWhere(source, 1, name) +
                             ": an inclinometer column, but the layout declares no inclinometer "
                             "(FORMATS.md: \"inclinometer\")");
    }
    (name[0] == 'r' ? roll_column_ : pitch_column_) = c->second;
  }
  if ((roll_column_ < 0) != (pitch_column_ < 0)) {
    return InvalidArgument(CsvWhere(source, 1, roll_column_ < 0 ? "roll_deg" : "pitch_deg") +
                           ": an inclinometer needs both columns roll_deg and pitch_deg");
  }
  return Status::Ok();
}

Status ReadingsParser::Parse(const std::string& line, int line_number, double* t,
                             Eigen::VectorXd* readings) {
  return Parse(line, line_number, t, readings, nullptr);
}

Status ReadingsParser::Parse(const std::string& line, int line_number, double* t,
                             Eigen::VectorXd* readings, AttitudeReading* attitude) {
  SplitCsvLine(line, &fields_);
  if (static_cast<int>(fields_.size()) != num_columns_) {
    return InvalidArgument(CsvWhere(source_, line_number, "") + ": " +
                           std::to_string(fields_.size()) + " fields, header has " +
                           std::to_string(num_columns_));
  }
  double time = 0;
  if (!ParseDouble(fields_[t_column_], &time) || !std::isfinite(time)) {
    return InvalidArgument(CsvWhere(source_, line_number, "t") + ": time \"" + fields_[t_column_] +
                           "\" is not a finite number");
  }
  if (have_previous_t_ && time < previous_t_) {
    return InvalidArgument(CsvWhere(source_, line_number, "t") + ": time goes backwards (" +
                           fields_[t_column_] + " after " + std::to_string(previous_t_) + ")");
  }
  readings->resize(static_cast<int>(column_of_.size()));
  for (size_t i = 0; i < column_of_.size(); ++i) {
    const std::string& f = fields_[column_of_[i]];
    double v;
    if (f.empty()) {
      v = std::nan("");
    } else if (!ParseDouble(f, &v)) {
      return InvalidArgument(CsvWhere(source_, line_number, header_[column_of_[i]]) +
                             ": reading \"" + f + "\" is not a number");
    }
    (*readings)[i] = v;
  }
  if (attitude != nullptr) {
    *attitude = AttitudeReading();
    if (roll_column_ >= 0) {
      for (int k = 0; k < 2; ++k) {
        const int column = k == 0 ? roll_column_ : pitch_column_;
        const std::string& f = fields_[column];
        double v = std::nan("");
        if (!f.empty() && !ParseDouble(f, &v)) {
          return InvalidArgument(CsvWhere(source_, line_number, header_[column]) +
                                 ": inclinometer reading \"" + f + "\" is not a number");
        }
        (k == 0 ? attitude->roll_deg : attitude->pitch_deg) = v;
      }
    }
  }
  have_previous_t_ = true;
  previous_t_ = time;
  *t = time;
  return Status::Ok();
}

std::string ReadingsHeader(const Layout& layout) {
  std::string h = "t";
  for (const Transducer& t : layout.transducers) h += "," + t.id;
  return h + "\n";
}

std::string ReadingsRow(double t, const Eigen::VectorXd& readings, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", t);
  std::string row = buf;
  for (int i = 0; i < readings.size(); ++i) {
    row += ',';
    if (std::isfinite(readings[i])) {
      std::snprintf(buf, sizeof(buf), "%.*g", precision, readings[i]);
      row += buf;
    }
  }
  return row + "\n";
}

}  // namespace wirepose
