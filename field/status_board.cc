#include "field/status_board.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/pose2.h"

namespace wirepose {
namespace field {
namespace {

using json = nlohmann::json;

// A number for JSON: null when not finite.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::vector<Eigen::Vector2d> DefaultOutline(const Layout& layout) {
  if (layout.attachments.empty()) return {};
  Eigen::Vector2d lo = layout.attachments[0].xyz_machine.head<2>(), hi = lo;
  for (const Attachment& a : layout.attachments) {
    lo = lo.cwiseMin(a.xyz_machine.head<2>());
    hi = hi.cwiseMax(a.xyz_machine.head<2>());
  }
  // Pad by a tenth of the larger extent (at least one unit).
  const double pad = std::max(1.0, 0.1 * (hi - lo).maxCoeff());
  lo -= Eigen::Vector2d::Constant(pad);
  hi += Eigen::Vector2d::Constant(pad);
  return {lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};
}

}  // namespace

void LatencyHistogram::Add(int64_t ns) {
  if (ns < 0) ns = 0;
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
  const int64_t us = ns / 1000;
  if (us >= kBuckets) {
    ++overflow_;
  } else {
    ++buckets_[us];
  }
}

double LatencyHistogram::QuantileUs(double q) const {
  if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
  const double need = q * static_cast<double>(count_);
  uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += buckets_[b];
    if (static_cast<double>(seen) >= need) return b + 1;  // upper bound of the bucket
  }
  return std::numeric_limits<double>::infinity();
}

StatusBoard::StatusBoard(const DaemonConfig& config, const SessionClock* clock)
    : config_(config), clock_(clock) {
  const Layout& layout = config.layout;
  json anchors = json::array(), attachments = json::array(), transducers = json::array(),
       outline = json::array();
  for (const Anchor& a : layout.anchors)
    anchors.push_back({{"id", a.id}, {"x", a.xyz_local.x()}, {"y", a.xyz_local.y()}});
  for (const Attachment& a : layout.attachments)
    attachments.push_back({{"id", a.id}, {"x", a.xyz_machine.x()}, {"y", a.xyz_machine.y()}});
  for (const Transducer& t : layout.transducers) {
    transducers.push_back({{"id", t.id},
                           {"anchor", layout.anchors[t.anchor].id},
                           {"attachment", layout.attachments[t.attachment].id}});
  }
  const std::vector<Eigen::Vector2d> points = config.status_page.machine_outline.empty()
                                                  ? DefaultOutline(layout)
                                                  : config.status_page.machine_outline;
  for (const Eigen::Vector2d& p : points) outline.push_back({p.x(), p.y()});
  layout_json_ = {{"name", layout.name},        {"units", LengthUnitName(layout.units)},
                  {"anchors", anchors},         {"attachments", attachments},
                  {"transducers", transducers}, {"outline", outline}};
  reasons_.assign(layout.num_transducers(), "");
}

void StatusBoard::AddEventLocked(double t, const std::string& text) {
  events_.emplace_front(t, text);
  while (static_cast<int>(events_.size()) > config_.status_page.alarms_kept) events_.pop_back();
}

void StatusBoard::AddEvent(const std::string& text) {
  std::lock_guard<std::mutex> lock(mutex_);
  AddEventLocked(clock_->Now(), text);
}

void StatusBoard::OnSample(const InputSample& sample, const PoseReport& report,
                           int64_t latency_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  have_sample_ = true;
  sample_ = sample;
  report_ = report;
  latency_.Add(latency_ns);
  ++by_status_[static_cast<int>(report.status)];
  const Layout& layout = config_.layout;
  // Events: a status change, a transducer left out or taken back.
  if (!have_status_ || report.status != last_status_) {
    if (have_status_ || report.status != PoseStatus::kOk) {
      std::string text = std::string("pose ") + PoseStatusName(report.status);
      if (!report.message.empty()) text += ": " + report.message;
      AddEventLocked(sample.t, text);
    }
    last_status_ = report.status;
    have_status_ = true;
  }
  for (int i = 0; i < layout.num_transducers() && i < static_cast<int>(report.transducers.size());
       ++i) {
    std::string reason = report.transducers[i].used ? "" : report.transducers[i].reason;
    if (i < static_cast<int>(sample.health.size()) && sample.health[i] != ChannelHealth::kOk) {
      reason = ChannelHealthName(sample.health[i]);
      if (sample.health[i] == ChannelHealth::kBadStatus)
        reason += " (status register " + std::to_string(sample.status_code[i]) + ")";
    }
    if (reason != reasons_[i]) {
      AddEventLocked(sample.t,
                     layout.transducers[i].id +
                         (reason.empty() ? std::string(" used again") : " left out: " + reason));
      reasons_[i] = reason;
    }
  }
  // The attitude: taken as level (with the A/D reason) or measured again.
  if (FullPoseOutputs(config_) && report.status != PoseStatus::kInvalid) {
    std::string attitude = AttitudeSourceName(report.attitude_source);
    if (report.attitude_source == AttitudeSource::kLevelAssumed) {
      const std::string problem = sample.AttitudeProblem();
      if (!problem.empty()) attitude += ": " + problem;
    }
    if (attitude != attitude_state_) {
      if (!attitude_state_.empty() || report.attitude_source == AttitudeSource::kLevelAssumed) {
        AddEventLocked(sample.t,
                       report.attitude_source == AttitudeSource::kLevelAssumed
                           ? "attitude " + attitude + " (machine taken as level)"
                           : "attitude from the " +
                                 std::string(report.attitude_source == AttitudeSource::kCables
                                                 ? "cables"
                                                 : "inclinometer") +
                                 (attitude_state_.empty() ? "" : " again"));
      }
      attitude_state_ = attitude;
    }
  }
}

void StatusBoard::OnInputEvent(const InputEvent& event) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (event.kind == InputEventKind::kLost || event.kind == InputEventKind::kStillLost ||
      event.kind == InputEventKind::kError) {
    input_error_ = event.message;
    input_failures_ = static_cast<uint64_t>(event.failures);
  } else if (event.kind == InputEventKind::kConnected) {
    input_failures_ = 0;
  }
  std::string text = std::string("input ") + InputEventKindName(event.kind) + ": " + event.message;
  AddEventLocked(clock_->Now(), text);
}

std::string StatusBoard::InputState(int64_t now_ns) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!have_sample_) return "starting";
  return now_ns - sample_.taken_ns > int64_t{config_.stale_after_ms} * 1000000 ? "stale" : "ok";
}

json StatusBoard::Json(int64_t now_ns) const {
  json outputs = outputs_ ? outputs_() : json::object();
  std::lock_guard<std::mutex> lock(mutex_);
  const Layout& layout = config_.layout;
  json j;
  j["daemon"] = {{"name", "wireposed"},
                 {"now", clock_->SessionTime(now_ns)},
                 {"config", config_.source},
                 {"stale_after_ms", config_.stale_after_ms}};
  j["layout"] = layout_json_;
  const bool stale =
      have_sample_ && now_ns - sample_.taken_ns > int64_t{config_.stale_after_ms} * 1000000;
  json input = {{"type", config_.input.type == InputType::kFile ? "file" : "modbus_tcp"},
                {"source", config_.input.type == InputType::kFile
                               ? config_.input.path
                               : config_.input.host + ":" + std::to_string(config_.input.port)},
                {"state", !have_sample_ ? "starting" : (stale ? "stale" : "ok")},
                {"samples", have_sample_ ? sample_.sequence : 0},
                {"failures", input_failures_},
                {"last_error", input_error_}};
  input["age_ms"] = have_sample_ ? json((now_ns - sample_.taken_ns) / 1000000) : json(nullptr);
  j["input"] = input;
  if (have_sample_) {
    const PoseReport& r = report_;
    const bool valid = r.status != PoseStatus::kInvalid;
    json excluded = json::array();
    for (size_t i = 0; i < r.transducers.size() && i < layout.transducers.size(); ++i)
      if (!r.transducers[i].used) excluded.push_back(layout.transducers[i].id);
    j["pose"] = {
        {"t", r.t},
        {"current", !stale},
        {"valid", valid},
        {"status", PoseStatusName(r.status)},
        {"x", valid ? Num(r.pose.x) : json(nullptr)},
        {"y", valid ? Num(r.pose.y) : json(nullptr)},
        {"heading_deg", valid ? Num(RadToDeg(r.pose.heading_rad)) : json(nullptr)},
        {"sigma_x", valid ? Num(std::sqrt(r.covariance(0, 0))) : json(nullptr)},
        {"sigma_y", valid ? Num(std::sqrt(r.covariance(1, 1))) : json(nullptr)},
        {"sigma_heading_deg", valid ? Num(RadToDeg(std::sqrt(r.covariance(2, 2)))) : json(nullptr)},
        {"cov_xy", valid ? json{{Num(r.covariance(0, 0)), Num(r.covariance(0, 1))},
                                {Num(r.covariance(1, 0)), Num(r.covariance(1, 1))}}
                         : json(nullptr)},
        {"hpl", Num(r.hpl)},
        {"heading_pl_deg", Num(RadToDeg(r.heading_pl_rad))},
        {"excluded", excluded},
        {"message", r.message},
        {"seq", sample_.sequence}};
    if (FullPoseOutputs(config_)) {
      const bool modelled = valid && r.attitude_source != AttitudeSource::kPlanar;
      const auto& F = r.full_covariance;
      json& p = j["pose"];
      p["z"] = modelled ? Num(r.full_pose.z) : json(nullptr);
      p["roll_deg"] = modelled ? Num(RadToDeg(r.full_pose.roll_rad)) : json(nullptr);
      p["pitch_deg"] = modelled ? Num(RadToDeg(r.full_pose.pitch_rad)) : json(nullptr);
      p["sigma_z"] = modelled ? Num(std::sqrt(F(2, 2))) : json(nullptr);
      p["sigma_roll_deg"] = modelled ? Num(RadToDeg(std::sqrt(F(3, 3)))) : json(nullptr);
      p["sigma_pitch_deg"] = modelled ? Num(RadToDeg(std::sqrt(F(4, 4)))) : json(nullptr);
      p["attitude"] = modelled ? json(AttitudeSourceName(r.attitude_source)) : json(nullptr);
      p["attitude_reason"] =
          r.attitude_source == AttitudeSource::kLevelAssumed ? sample_.AttitudeProblem() : "";
      if (layout.inclinometer) {
        json axes = json::array();
        for (int axis = 0; axis < kNumAttitudeAxes; ++axis) {
          const AttitudeChannelSample& a = sample_.attitude[axis];
          axes.push_back({{"axis", AttitudeAxisName(axis)},
                          {"health", ChannelHealthName(a.health)},
                          {"status_code", a.status_code},
                          {"raw", Num(a.raw)},
                          {"reading", Num(a.value)}});
        }
        j["inclinometer"] = axes;
      }
    }
    json channels = json::array();
    for (int i = 0; i < layout.num_transducers(); ++i) {
      const bool have = i < static_cast<int>(r.transducers.size());
      const ChannelHealth h =
          i < static_cast<int>(sample_.health.size()) ? sample_.health[i] : ChannelHealth::kOk;
      channels.push_back(
          {{"id", layout.transducers[i].id},
           {"health", ChannelHealthName(h)},
           {"status_code",
            i < static_cast<int>(sample_.status_code.size()) ? sample_.status_code[i] : 0},
           {"raw", i < sample_.raw.size() ? Num(sample_.raw[i]) : json(nullptr)},
           {"reading", i < sample_.readings.size() ? Num(sample_.readings[i]) : json(nullptr)},
           {"used", have && r.transducers[i].used},
           {"reason", reasons_[i]},
           {"residual", have ? Num(r.transducers[i].residual) : json(nullptr)},
           {"nres", have ? Num(r.transducers[i].normalized_residual) : json(nullptr)}});
    }
    j["channels"] = channels;
  } else {
    j["pose"] = nullptr;
    json channels = json::array();
    for (const Transducer& t : layout.transducers)
      channels.push_back({{"id", t.id}, {"health", "no_data"}, {"used", false}, {"reason", ""}});
    j["channels"] = channels;
  }
  json alarms = json::array();
  for (const auto& e : events_) alarms.push_back({{"t", e.first}, {"text", e.second}});
  j["alarms"] = alarms;
  j["latency_us"] = {{"count", latency_.count()},
                     {"p50", Num(latency_.QuantileUs(0.5))},
                     {"p99", Num(latency_.QuantileUs(0.99))},
                     {"p999", Num(latency_.QuantileUs(0.999))},
                     {"max", latency_.MaxUs()}};
  j["outputs"] = outputs;
  return j;
}

StatusBoard::Summary StatusBoard::summary() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Summary s;
  s.samples = have_sample_ ? sample_.sequence : 0;
  for (int k = 0; k < 4; ++k) s.by_status[k] = by_status_[k];
  s.latency_count = latency_.count();
  s.latency_p50_us = latency_.QuantileUs(0.5);
  s.latency_p99_us = latency_.QuantileUs(0.99);
  s.latency_max_us = latency_.MaxUs();
  return s;
}

}  // namespace field
}  // namespace wirepose
