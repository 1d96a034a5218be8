// Inclinometer calibration (issue 12 item 6): the mounting offsets of the
// machine's roll and pitch sensor from survey rows.
//
// The survey gives the machine's true attitude at known times (a truth CSV
// with columns t, roll_deg, pitch_deg: FORMATS.md's optional truth columns, a
// total station on the body), the sensor its readings (the readings CSV's
// roll_deg, pitch_deg). The readings model (layout key "inclinometer") is
//   reading = true attitude + offset + noise,
// so each axis' offset is the mean of (reading - truth interpolated at the
// reading's time) over the rows both cover; its standard error comes from the
// scatter of the means of kBlocks consecutive blocks (the noise may be
// correlated in time, e.g. by the sensor's lag), and the residual standard
// deviation about the offset is the sensor's 1-sigma against the survey
// (the survey's own error included: an upper bound of the sensor's).
// A sensor bias is indistinguishable from the mounting offset and is part of it.
#ifndef WIREPOSE_CALIBRATION_INCLINOMETER_CALIBRATION_H_
#define WIREPOSE_CALIBRATION_INCLINOMETER_CALIBRATION_H_

#include <string>

#include "common/csv_table.h"
#include "common/status.h"

namespace wirepose {

struct InclinometerCalibrationResult {
  int rows = 0;  // readings rows used (both axes finite, inside the truth's time span)
  double roll_offset_deg = 0.0, pitch_offset_deg = 0.0;
  double roll_offset_std_dev_deg = 0.0, pitch_offset_std_dev_deg = 0.0;  // standard errors
  double roll_residual_sd_deg = 0.0, pitch_residual_sd_deg = 0.0;
};

// Fewest rows accepted (10 blocks of at least 5 rows).
constexpr int kMinInclinometerRows = 50;

// `readings`: a readings table with columns t, roll_deg, pitch_deg (empty or
// nan fields are skipped); `truth`: columns t (strictly increasing),
// roll_deg, pitch_deg. kInvalidArgument naming the file and column for a
// missing column, a non-number, a time that does not increase, or fewer than
// kMinInclinometerRows usable rows.
Status CalibrateInclinometer(const CsvTable& readings, const CsvTable& truth,
                             InclinometerCalibrationResult* result);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_INCLINOMETER_CALIBRATION_H_
