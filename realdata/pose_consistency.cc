#include "realdata/pose_consistency.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/text_format.h"
#include "estimator/calibration_uncertainty.h"

namespace wirepose {
namespace {

struct Accumulator {
  double sx = 0, sy = 0, sh = 0;
  int n = 0;
  ConsistencyFigures f;
  void Add(double ex, double ey, double eh_rad, double sigma_x, double sigma_y, double sigma_h_rad,
           double err, double hpl, double eh_abs, double hdg_pl, double limit) {
    const double zx = ex / sigma_x, zy = ey / sigma_y, zh = eh_rad / sigma_h_rad;
    sx += zx * zx;
    sy += zy * zy;
    sh += zh * zh;
    ++n;
    if (std::fabs(zx) > limit || std::fabs(zy) > limit || std::fabs(zh) > limit) ++f.beyond_sigmas;
    if (err > hpl) ++f.beyond_hpl;
    if (eh_abs > hdg_pl) ++f.beyond_heading_pl;
    if (hpl > 0) f.max_error_over_hpl = std::max(f.max_error_over_hpl, err / hpl);
    if (hdg_pl > 0)
      f.max_heading_error_over_pl = std::max(f.max_heading_error_over_pl, eh_abs / hdg_pl);
  }
  ConsistencyFigures Figures() const {
    ConsistencyFigures out = f;
    if (n > 0) {
      out.rms_x = std::sqrt(sx / n);
      out.rms_y = std::sqrt(sy / n);
      out.rms_heading = std::sqrt(sh / n);
      out.beyond_sigmas_pct = 100.0 * f.beyond_sigmas / n;
    }
    return out;
  }
};

std::string Line(const char* what, const ConsistencyFigures& f, int trusted) {
  return std::string("consistency (") + what + "): " + std::to_string(trusted) +
         " trusted epochs, e/sigma RMS x " + FixedOrNa(f.rms_x, 2) + " y " + FixedOrNa(f.rms_y, 2) +
         " heading " + FixedOrNa(f.rms_heading, 2) + "; beyond 5 sigma " +
         std::to_string(f.beyond_sigmas) + " (" + FixedOrNa(f.beyond_sigmas_pct, 2) +
         " pct); beyond the protection level " + std::to_string(f.beyond_hpl) + " position, " +
         std::to_string(f.beyond_heading_pl) + " heading (largest error / PL " +
         FixedOrNa(f.max_error_over_hpl, 2) + ", " + FixedOrNa(f.max_heading_error_over_pl, 2) +
         ")\n";
}

}  // namespace

Status ComputePoseConsistency(const PoseComparison& comparison, const CsvTable& poses,
                              const Layout& layout, const PoseConsistencyOptions& options,
                              PoseConsistency* out) {
  *out = PoseConsistency();
  if (static_cast<size_t>(comparison.num_epochs()) != poses.rows.size())
    return InvalidArgument(poses.source + ": not the table the comparison was made from");
  std::vector<int> c;
  Status s = poses.RequireColumns(
      {"sigma_x", "sigma_y", "sigma_heading_deg", "hpl", "heading_pl_deg"}, &c);
  if (!s.ok()) return s;
  const int n = layout.num_transducers();
  std::vector<int> why(n, -1);
  bool have_why = true;
  for (int i = 0; i < n; ++i) {
    why[i] = poses.Column("why_" + layout.transducers[i].id);
    have_why = have_why && why[i] >= 0;
  }
  CalibrationUncertainty cal(layout);
  out->has_calibration_covariance = cal.has_covariance();
  if (cal.has_region()) out->outside_region = 0;
  Accumulator reported, without_cal;
  std::vector<uint8_t> used(n, 1);
  for (int row = 0; row < comparison.num_epochs(); ++row) {
    const EpochError& e = comparison.epochs[row];
    if (!e.scored) continue;
    double v[5];
    for (int k = 0; k < 5; ++k)
      if (!(s = poses.GetDouble(row, c[k], &v[k])).ok()) return s;
    if (!(v[0] > 0 && v[1] > 0 && v[2] > 0) || !std::isfinite(v[0] + v[1] + v[2])) continue;
    ++out->trusted;
    const Pose2 pose(e.x, e.y, DegToRad(e.heading_deg));
    const double ex = e.x - e.truth_x, ey = e.y - e.truth_y;
    const double eh = DegToRad(e.heading_error_deg);
    const double err = std::hypot(ex, ey);
    const double hpl = v[3], hdg_pl = DegToRad(v[4]);
    const double sh = DegToRad(v[2]);
    reported.Add(ex, ey, eh, v[0], v[1], sh, err, hpl, std::fabs(eh), hdg_pl, options.sigmas);
    int num_used = n;
    if (have_why) {
      num_used = 0;
      for (int i = 0; i < n; ++i) {
        used[i] = poses.rows[row][why[i]].empty();
        num_used += used[i];
      }
    }
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    if (!cal.PoseCovariance(pose, used, nullptr, &P)) P.setZero();
    const CalibrationProtectionTerms t = CalibrationProtection(P, num_used, options.integrity_risk);
    auto without = [](double sigma, double variance) {
      return std::sqrt(std::max(sigma * sigma - variance, 1e-300));
    };
    without_cal.Add(ex, ey, eh, without(v[0], P(0, 0)), without(v[1], P(1, 1)),
                    without(sh, P(2, 2)), err, hpl - t.position, std::fabs(eh),
                    hdg_pl - t.heading_rad, options.sigmas);
    if (cal.has_region() && cal.Outside(pose)) ++out->outside_region;
  }
  out->reported = reported.Figures();
  out->without_calibration = without_cal.Figures();
  return Status::Ok();
}

std::string PoseConsistencyReport(const PoseConsistency& c) {
  std::string r = Line("reported", c.reported, c.trusted);
  if (c.has_calibration_covariance)
    r += Line("without the calibration's share", c.without_calibration, c.trusted);
  if (c.outside_region >= 0)
    r += "consistency: " + std::to_string(c.outside_region) + " of " + std::to_string(c.trusted) +
         " trusted epochs outside the calibration region\n";
  return r;
}

}  // namespace wirepose
