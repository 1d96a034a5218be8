// SurveyLog: what geometric calibration reads: a log of transducer readings
// (FORMATS.md readings CSV, matched to a layout by id) and, optionally, the
// surveyed poses of the machine at those times (a truth CSV with columns
// t,x,y,heading_deg; other columns ignored).
//
// Truth poses are interpolated linearly at the readings' times (heading
// unwrapped first, so interpolation never jumps across +-180 deg). An optional
// truth column `z` (FORMATS.md: the machine frame's height) is kept. A reading
// stamped t was taken at t + time_offset_s on the truth clock (layout key
// `time_offset_s`).
#ifndef WIREPOSE_CALIBRATION_SURVEY_LOG_H_
#define WIREPOSE_CALIBRATION_SURVEY_LOG_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

struct ReadingsLog {
  std::string source;
  std::vector<double> t;                  // seconds, non-decreasing
  std::vector<Eigen::VectorXd> readings;  // per layout transducer; NaN = missing
  int num_rows() const { return static_cast<int>(t.size()); }
};

struct TruthLog {
  std::string source;
  std::vector<double> t;     // seconds, strictly increasing
  std::vector<Pose2> poses;  // heading unwrapped (continuous)
  std::vector<double> z;     // the optional z column (empty when absent)
  int num_rows() const { return static_cast<int>(t.size()); }
};

// Reads a whole readings CSV (layout units).
Status LoadReadingsLog(const std::string& path, const Layout& layout, ReadingsLog* log);
Status ParseReadingsLog(const std::string& text, const std::string& source, const Layout& layout,
                        ReadingsLog* log);
// Reads a truth CSV; times must increase strictly.
Status LoadTruthLog(const std::string& path, TruthLog* log);
Status ParseTruthLog(const std::string& text, const std::string& source, TruthLog* log);

// Linear interpolation at time t; false when t is outside [t.front(),
// t.back()]. `z` (optional) gets the interpolated z column (NaN without one).
bool InterpolateTruth(const TruthLog& truth, double t, Pose2* pose, double* z = nullptr);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_SURVEY_LOG_H_
