// EstimatorOptionFields: every PoseEstimatorOptions field by name, in one
// table that the Python binding's keywords, the daemon's config and other
// tools share, so that an option is spelled, typed, explained and checked the
// same way everywhere.
//
// A row holds the field's name (exactly the C++ member's), its type, a
// one-line meaning with units and a setter that takes the value as a config
// file or a keyword argument gives it (a number, a bool, a text or a pair of
// numbers), checks its type (an int must be integral, NaN is never an option
// value), and then checks the whole options struct through the estimator's
// own checks (ValidateEstimatorOptions); a refused value leaves the options
// unchanged and the message names the option.
//
//   wirepose::PoseEstimatorOptions options;
//   wirepose::Status s = wirepose::SetEstimatorOption(
//       "max_gap_s", wirepose::OptionValue::Number(2.0), &options);
//   // "estimator option \"max_gp_s\": unknown (did you mean \"max_gap_s\"?)"
//
// tests/io/estimator_options_test.cc reads estimator/pose_estimator.h and
// fails when a field of PoseEstimatorOptions has no row here.
#ifndef WIREPOSE_IO_ESTIMATOR_OPTIONS_H_
#define WIREPOSE_IO_ESTIMATOR_OPTIONS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/pose_estimator.h"

namespace wirepose {

enum class OptionType {
  kDouble,   // a number (inf allowed where the estimator allows it; never NaN)
  kInt,      // an integral number
  kBool,     // true / false
  kLoss,     // a RobustLoss by name: "none", "huber", "cauchy"
  kVector2,  // two numbers (x, y)
};
// "double", "int", "bool", "loss", "vector2".
const char* OptionTypeName(OptionType type);

// A value as given by a config file or a caller.
struct OptionValue {
  enum class Kind { kNumber, kBool, kText, kVector2 };
  Kind kind = Kind::kNumber;
  double number = 0.0;
  bool flag = false;
  std::string text;
  Eigen::Vector2d vector = Eigen::Vector2d::Zero();

  static OptionValue Number(double v);
  static OptionValue Bool(bool v);
  static OptionValue Text(std::string v);
  static OptionValue Vector2(double x, double y);
};

// The text of a value: numbers shortest round trip ("0.1", "inf"), "true" /
// "false", a text as is, a vector "x,y".
std::string OptionValueToString(const OptionValue& value);

struct EstimatorOptionField {
  const char* name;  // the PoseEstimatorOptions member
  OptionType type;
  const char* meaning;  // one line, with units
  // The member, for the row's type (the others are null).
  double PoseEstimatorOptions::*double_member = nullptr;
  int PoseEstimatorOptions::*int_member = nullptr;
  bool PoseEstimatorOptions::*bool_member = nullptr;
  RobustLoss PoseEstimatorOptions::*loss_member = nullptr;
  Eigen::Vector2d PoseEstimatorOptions::*vector_member = nullptr;
};

// Every field, in the order of pose_estimator.h.
const std::vector<EstimatorOptionField>& EstimatorOptionFields();
// The row named `name`, or null.
const EstimatorOptionField* FindEstimatorOptionField(const std::string& name);

// Sets one option (see the header comment). Accepted values per type:
// double: a number, or a text ParseDouble reads ("1e-4", "inf"); int: an
// integral number or such a text; bool: a bool, or the text "true" / "false";
// loss: the text "none" / "huber" / "cauchy"; vector2: a vector, or the text
// "x,y".
Status SetEstimatorOption(const std::string& name, const OptionValue& value,
                          PoseEstimatorOptions* options);

// The field's current value (kind: number for double and int, bool, text for
// the loss, vector2).
OptionValue GetEstimatorOption(const EstimatorOptionField& field,
                               const PoseEstimatorOptions& options);

// The estimator's own checks of a whole options struct: ValidateOptions of
// pose_estimator.h, which PoseEstimator applies at construction.
Status ValidateEstimatorOptions(const PoseEstimatorOptions& options);

}  // namespace wirepose

#endif  // WIREPOSE_IO_ESTIMATOR_OPTIONS_H_
