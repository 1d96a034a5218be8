#include "io/estimator_options.h"

#include <cmath>
#include <limits>
#include <utility>

#include "common/csv_table.h"
#include "common/strict_json.h"
#include "common/text_format.h"

namespace wirepose {
namespace {

using O = PoseEstimatorOptions;

EstimatorOptionField D(const char* name, double O::*m, const char* meaning) {
  EstimatorOptionField f{name, OptionType::kDouble, meaning};
  f.double_member = m;
  return f;
}
EstimatorOptionField I(const char* name, int O::*m, const char* meaning) {
  EstimatorOptionField f{name, OptionType::kInt, meaning};
  f.int_member = m;
  return f;
}
EstimatorOptionField B(const char* name, bool O::*m, const char* meaning) {
  EstimatorOptionField f{name, OptionType::kBool, meaning};
  f.bool_member = m;
  return f;
}

std::vector<EstimatorOptionField>* MakeFields() {
  auto* v = new std::vector<EstimatorOptionField>;
  EstimatorOptionField loss{"loss", OptionType::kLoss,
                            "robust loss of each sample's first fit: none, huber or cauchy"};
  loss.loss_member = &O::loss;
  v->push_back(loss);
  v->push_back(D("loss_scale_sigmas", &O::loss_scale_sigmas,
                 "robust loss scale, in sigmas of each transducer (> 0)"));
  v->push_back(
      I("max_iterations", &O::max_iterations, "Levenberg-Marquardt iterations per fit (>= 1)"));
  v->push_back(B("use_closed_form", &O::use_closed_form,
                 "start a fit without a track from the IC 9254 closed form where the layout "
                 "has its 2 x 2 topology (else a heading scan)"));
  v->push_back(D("max_dilution", &O::max_dilution,
                 "refuse a pose whose position 1-sigma exceeds this many times the smallest "
                 "transducer sigma (degenerate geometry; > 0)"));
  EstimatorOptionField side{"machine_side_local", OptionType::kVector2,
                            "local direction (x, y) from the anchors into the machine's side: "
                            "picks between mirror solutions of collinear anchors"};
  side.vector_member = &O::machine_side_local;
  v->push_back(side);
  v->push_back(D("range_tolerance_sigmas", &O::range_tolerance_sigmas,
                 "a reading more than this many sigmas outside [0, range] is out of range"));
  v->push_back(D("max_speed_m_per_s", &O::max_speed_m_per_s,
                 "machine speed limit for the rate check (m/s)"));
  v->push_back(D("max_yaw_rate_deg_per_s", &O::max_yaw_rate_deg_per_s,
                 "machine turn-rate limit for the rate check (deg/s)"));
  v->push_back(D("rate_margin", &O::rate_margin, "slack multiplying the speed bound (> 0)"));
  v->push_back(D("rate_tolerance_sigmas", &O::rate_tolerance_sigmas,
                 "noise allowance of the rate check, in sigmas (>= 0)"));
  v->push_back(B("check_rate", &O::check_rate,
                 "reject readings whose rate of change the speed limits cannot explain"));
  v->push_back(D("false_alarm_probability", &O::false_alarm_probability,
                 "false-alarm probability per sample of the consistency tests, in (0, 0.5)"));
  v->push_back(I("min_transducers_for_snapshot_isolation",
                 &O::min_transducers_for_snapshot_isolation,
                 "with this many usable transducers isolate a fault from the snapshot alone; "
                 "below, the tracker's prediction is added as a prior"));
  v->push_back(D("min_signature_angle_deg", &O::min_signature_angle_deg,
                 "fault signatures closer than this angle (deg) cannot be told apart, in [0, 90)"));
  v->push_back(I("max_exclusions_per_sample", &O::max_exclusions_per_sample,
                 "most cables left out together at one sample (1: single faults only)"));
  v->push_back(D("false_exclusion_probability", &O::false_exclusion_probability,
                 "isolation with the tracker's prediction only when the probability of leaving "
                 "out a healthy cable is below this, in (0, 0.5)"));
  v->push_back(I("dual_fault_max_cables", &O::dual_fault_max_cables,
                 "protection levels bound every pair of faulty cables with 5 up to this many "
                 "monitored cables, in [0, 12]"));
  v->push_back(D("bias_ewma_lambda", &O::bias_ewma_lambda,
                 "persistent-bias test: EWMA weight per sample of each cable's standardised "
                 "residual, in [0, 1) (0 disables it)"));
  v->push_back(D("white_error_fraction", &O::white_error_fraction,
                 "fraction of each transducer's sigma^2 that is white noise, in [0, 1]"));
  v->push_back(D("max_undetected_error_sigmas", &O::max_undetected_error_sigmas,
                 "alarm ('weak geometry') when an undetectable single-cable bias could move the "
                 "pose more than this many sigmas (inf: off)"));
  v->push_back(D("alarm_release_max_undetected_sigmas", &O::alarm_release_max_undetected_sigmas,
                 "an unresolved alarm is held until the geometry bounds an undetected fault "
                 "within this many sigmas (inf: release on consistency alone; > 0)"));
  v->push_back(D("hold_free_undetected_sigmas", &O::hold_free_undetected_sigmas,
                 "no alarm hold where an undetected fault moves the pose at most this many "
                 "sigmas (>= 0)"));
  v->push_back(D("three_cable_max_position_2sigma_m", &O::three_cable_max_position_2sigma_m,
                 "with three cables left, trusted only where their 2-sigma position is at most "
                 "this (m; > 0)"));
  v->push_back(D("three_cable_max_heading_2sigma_deg", &O::three_cable_max_heading_2sigma_deg,
                 "with three cables left, trusted only where their 2-sigma heading is at most "
                 "this (deg; > 0)"));
  v->push_back(D("hold_continuity_max_s", &O::hold_continuity_max_s,
                 "a hold older than this (s) is not released by agreement with the coasted "
                 "pre-alarm track (>= 0)"));
  v->push_back(D("hold_track_max_heading_2sigma_deg", &O::hold_track_max_heading_2sigma_deg,
                 "the coasted pre-alarm track releases a hold only while its 2-sigma heading is "
                 "at most this (deg; > 0)"));
  v->push_back(I("recovery_samples", &O::recovery_samples,
                 "consistent samples before an isolated transducer is taken back (>= 1)"));
  v->push_back(D("branch_ambiguity_radius_m", &O::branch_ambiguity_radius_m,
                 "with three cables, another exact solution within this distance (m) makes "
                 "the branch ambiguous (alarm)"));
  v->push_back(D("branch_ambiguity_heading_deg", &O::branch_ambiguity_heading_deg,
                 "... and within this heading difference (deg)"));
  v->push_back(D("max_gap_s", &O::max_gap_s,
                 "a gap between samples longer than this (s) restarts the tracker (> 0)"));
  v->push_back(D("accel_sigma_m_per_s2", &O::accel_sigma_m_per_s2,
                 "tracker process noise: 1-sigma linear acceleration (m/s^2, > 0)"));
  v->push_back(D("angular_accel_sigma_deg_per_s2", &O::angular_accel_sigma_deg_per_s2,
                 "tracker process noise: 1-sigma angular acceleration (deg/s^2, > 0)"));
  v->push_back(I("tracker_warmup_samples", &O::tracker_warmup_samples,
                 "samples a restarted tracker needs before its prediction serves as a prior"));
  v->push_back(I("consistency_window_samples", &O::consistency_window_samples,
                 "samples summed by the windowed consistency test, in [1, 50] (1: each alone)"));
  v->push_back(D("reading_delay_s", &O::reading_delay_s,
                 "the readings of a row stamped t were taken at t - reading_delay_s (s, >= 0; "
                 "a 5 Hz hold: 0.1)"));
  v->push_back(D("reading_time_jitter_s", &O::reading_time_jitter_s,
                 "1-sigma jitter of the readings' sampling time (s, >= 0; a 5 Hz hold: 0.0577)"));
  v->push_back(B("report_fused", &O::report_fused,
                 "report the tracker's fused pose instead of the snapshot fit"));
  v->push_back(D("integrity_risk", &O::integrity_risk,
                 "integrity risk per sample of the protection levels, in (0, 0.5)"));
  v->push_back(D("floor_height_sigma_m", &O::floor_height_sigma_m,
                 "with an inclinometer: 1-sigma (m) of the floor model's height under the "
                 "machine, carried in the covariance (>= 0)"));
  v->push_back(D("surveyed_start_height_m", &O::surveyed_start_height_m,
                 "the machine frame origin's surveyed height (m) above the anchors' foot at the "
                 "first located sample, for the floor model"));
  v->push_back(D("surveyed_start_height_sigma_m", &O::surveyed_start_height_sigma_m,
                 "1-sigma (m, >= 0) of surveyed_start_height_m; inf: not surveyed"));
  EstimatorOptionField survey_at{"surveyed_start_position_m", OptionType::kVector2,
                                 "local (x, y) of the machine frame origin (m) where "
                                 "surveyed_start_height_m was measured"};
  survey_at.vector_member = &O::surveyed_start_position_m;
  v->push_back(survey_at);
  v->push_back(D("surveyed_start_radius_m", &O::surveyed_start_radius_m,
                 "the survey is used only if the first located pose is within this distance "
                 "(m, >= 0) of surveyed_start_position_m; inf: not checked"));
  v->push_back(D("missing_inclinometer_attitude_sigma_deg",
                 &O::missing_inclinometer_attitude_sigma_deg,
                 "attitude 1-sigma (deg) carried when the inclinometer gives no usable reading "
                 "(machine taken as level; [0, 45])"));
  v->push_back(D("level_seam_attitude_sigma_deg", &O::level_seam_attitude_sigma_deg,
                 "without an inclinometer: attitude 1-sigma (deg) carried for a seam taken as "
                 "level; 0 = flat, planar as IC 9254 ([0, 45])"));
  v->push_back(B("full_pose_from_cables", &O::full_pose_from_cables,
                 "fit x, y, z, roll, pitch and heading to the cables alone (six or more cables "
                 "in a geometry that determines them; no inclinometer)"));
  v->push_back(D("full_pose_max_angle_sigma_deg", &O::full_pose_max_angle_sigma_deg,
                 "with full_pose_from_cables: refuse a pose whose roll, pitch or heading 1-sigma "
                 "exceeds this (deg, > 0): the geometry does not determine it"));
  v->push_back(D("full_pose_attitude_rate_deg_per_s", &O::full_pose_attitude_rate_deg_per_s,
                 "with full_pose_from_cables: 1-sigma rate (deg/s, >= 0) of the attitude's random "
                 "walk between samples"));
  v->push_back(D("horizontal_alert_limit_m", &O::horizontal_alert_limit_m,
                 "alarm when the horizontal protection level exceeds this (m; inf: none)"));
  v->push_back(D("heading_alert_limit_deg", &O::heading_alert_limit_deg,
                 "alarm when the heading protection level exceeds this (deg; inf: none)"));
  return v;
}

std::string Quoted(const std::string& name) { return "estimator option \"" + name + "\""; }

// The value as the field's type wants it, or a message.
Status Convert(const EstimatorOptionField& f, const OptionValue& value, double* number, bool* flag,
               RobustLoss* loss, Eigen::Vector2d* vec) {
  const std::string where = Quoted(f.name);
  const std::string given = OptionValueToString(value);
  switch (f.type) {
    case OptionType::kDouble:
    case OptionType::kInt: {
      double v = 0.0;
      if (value.kind == OptionValue::Kind::kNumber) {
        v = value.number;
      } else if (value.kind == OptionValue::Kind::kText) {
        if (!ParseDouble(value.text, &v))
          return InvalidArgument(where + ": \"" + value.text + "\" is not a number");
      } else {
        return InvalidArgument(where + ": expected a number, got " + given);
      }
      if (std::isnan(v)) return InvalidArgument(where + ": NaN is not a value");
      if (f.type == OptionType::kInt &&
          (!std::isfinite(v) || v != std::floor(v) || v < std::numeric_limits<int>::min() ||
           v > std::numeric_limits<int>::max())) {
        return InvalidArgument(where + ": expected an integer, got " + given);
      }
      *number = v;
      return Status::Ok();
    }
    case OptionType::kBool:
      if (value.kind == OptionValue::Kind::kBool) {
        *flag = value.flag;
      } else if (value.kind == OptionValue::Kind::kText &&
                 (value.text == "true" || value.text == "false")) {
        *flag = value.text == "true";
      } else {
        return InvalidArgument(where + ": expected true or false, got " + given);
      }
      return Status::Ok();
    case OptionType::kLoss:
      if (value.kind != OptionValue::Kind::kText || !ParseRobustLoss(value.text, loss))
        return InvalidArgument(where + ": expected none, huber or cauchy, got " + given);
      return Status::Ok();
    case OptionType::kVector2:
      if (value.kind == OptionValue::Kind::kVector2) {
        *vec = value.vector;
      } else if (value.kind == OptionValue::Kind::kText) {
        std::vector<std::string> parts;
        SplitCsvLine(value.text, &parts);
        if (parts.size() != 2 || !ParseDouble(parts[0], &(*vec)[0]) ||
            !ParseDouble(parts[1], &(*vec)[1]))
          return InvalidArgument(where + ": expected \"x,y\", got \"" + value.text + "\"");
      } else {
        return InvalidArgument(where + ": expected two numbers (x, y), got " + given);
      }
      if (vec->hasNaN()) return InvalidArgument(where + ": NaN is not a value");
      return Status::Ok();
  }
  return Status(StatusCode::kInternal, where + ": unknown type");
}

}  // namespace

const char* OptionTypeName(OptionType type) {
  switch (type) {
    case OptionType::kDouble:
      return "double";
    case OptionType::kInt:
      return "int";
    case OptionType::kBool:
      return "bool";
    case OptionType::kLoss:
      return "loss";
    case OptionType::kVector2:
      return "vector2";
  }
  return "?";
}

OptionValue OptionValue::Number(double v) {
  OptionValue o;
  o.kind = Kind::kNumber;
  o.number = v;
  return o;
}
OptionValue OptionValue::Bool(bool v) {
  OptionValue o;
  o.kind = Kind::kBool;
  o.flag = v;
  return o;
}
OptionValue OptionValue::Text(std::string v) {
  OptionValue o;
  o.kind = Kind::kText;
  o.text = std::move(v);
  return o;
}
OptionValue OptionValue::Vector2(double x, double y) {
  OptionValue o;
  o.kind = Kind::kVector2;
  o.vector = Eigen::Vector2d(x, y);
  return o;
}

std::string OptionValueToString(const OptionValue& value) {
  switch (value.kind) {
    case OptionValue::Kind::kNumber:
      // Whole numbers as integers ("20", not ShortestRoundTrip's "2e+01").
      if (std::abs(value.number) < 1e15 && value.number == std::floor(value.number))
        return std::to_string(static_cast<long long>(value.number));
      return ShortestRoundTrip(value.number);
    case OptionValue::Kind::kBool:
      return value.flag ? "true" : "false";
    case OptionValue::Kind::kText:
      return value.text;
    case OptionValue::Kind::kVector2:
      return ShortestRoundTrip(value.vector[0]) + "," + ShortestRoundTrip(value.vector[1]);
  }
  return "";
}

const std::vector<EstimatorOptionField>& EstimatorOptionFields() {
  static const std::vector<EstimatorOptionField>* fields = MakeFields();
  return *fields;
}

const EstimatorOptionField* FindEstimatorOptionField(const std::string& name) {
  for (const EstimatorOptionField& f : EstimatorOptionFields())
    if (name == f.name) return &f;
  return nullptr;
}

Status SetEstimatorOption(const std::string& name, const OptionValue& value,
                          PoseEstimatorOptions* options) {
  const EstimatorOptionField* f = FindEstimatorOptionField(name);
  if (f == nullptr) {
    std::vector<std::string> names;
    for (const EstimatorOptionField& g : EstimatorOptionFields()) names.push_back(g.name);
    const std::string close = ClosestName(name, names);
    return InvalidArgument(Quoted(name) + ": unknown" +
                           (close.empty() ? "" : " (did you mean \"" + close + "\"?)"));
  }
  double number = 0.0;
  bool flag = false;
  RobustLoss loss = RobustLoss::kHuber;
  Eigen::Vector2d vec = Eigen::Vector2d::Zero();
  Status s = Convert(*f, value, &number, &flag, &loss, &vec);
  if (!s.ok()) return s;
  PoseEstimatorOptions candidate = *options;
  switch (f->type) {
    case OptionType::kDouble:
      candidate.*(f->double_member) = number;
      break;
    case OptionType::kInt:
      candidate.*(f->int_member) = static_cast<int>(number);
      break;
    case OptionType::kBool:
      candidate.*(f->bool_member) = flag;
      break;
    case OptionType::kLoss:
      candidate.*(f->loss_member) = loss;
      break;
    case OptionType::kVector2:
      candidate.*(f->vector_member) = vec;
      break;
  }
  s = ValidateEstimatorOptions(candidate);
  if (!s.ok()) {
    return InvalidArgument(Quoted(name) + " = " + OptionValueToString(value) + ": " + s.message());
  }
  *options = candidate;
  return Status::Ok();
}

OptionValue GetEstimatorOption(const EstimatorOptionField& f, const PoseEstimatorOptions& o) {
  switch (f.type) {
    case OptionType::kDouble:
      return OptionValue::Number(o.*(f.double_member));
    case OptionType::kInt:
      return OptionValue::Number(o.*(f.int_member));
    case OptionType::kBool:
      return OptionValue::Bool(o.*(f.bool_member));
    case OptionType::kLoss:
      return OptionValue::Text(RobustLossName(o.*(f.loss_member)));
    case OptionType::kVector2: {
      const Eigen::Vector2d& v = o.*(f.vector_member);
      return OptionValue::Vector2(v[0], v[1]);
    }
  }
  return OptionValue();
}

Status ValidateEstimatorOptions(const PoseEstimatorOptions& options) {
  return ValidateOptions(options);
}

}  // namespace wirepose
