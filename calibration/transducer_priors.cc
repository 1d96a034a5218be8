#include "calibration/transducer_priors.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>
#include <vector>

namespace wirepose {

std::string TransducerPriorsSummary::ToString() const {
  char factor[32];
  std::snprintf(factor, sizeof factor, "%.3f", inflation);
  return std::to_string(zero_length_priors) + " zero lengths and " + std::to_string(scale_priors) +
         " scales with priors (std devs x " + factor + " for their correlation), " +
         std::to_string(values_only) + " values without";
}

Status ParseTransducerPriorTerms(const std::string& list, TransducerPriorTerms* terms) {
  TransducerPriorTerms t{false, false};
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string item = list.substr(start, comma - start);
    if (item == "zero_length") {
      t.zero_length = true;
    } else if (item == "scale") {
      t.scale = true;
    } else {
      return InvalidArgument("transducer prior terms: '" + item +
                             "' (want zero_length, scale or both, comma-separated)");
    }
    start = comma + 1;
  }
  *terms = t;
  return Status::Ok();
}

std::string TransducerPriorTermsToString(const TransducerPriorTerms& terms) {
  if (terms.zero_length && terms.scale) return "zero_length,scale";
  if (terms.zero_length) return "zero_length";
  if (terms.scale) return "scale";
  return "";
}

Status ApplyTransducerPriors(const Layout& calibrated, const std::string& source, Layout* layout,
                             TransducerPriorsSummary* summary, const TransducerPriorTerms& terms) {
  const Status valid = ValidateLayout(calibrated, source);
  if (!valid.ok()) return valid;
  if (calibrated.units != layout->units)
    return InvalidArgument(source + ": units " + LengthUnitName(calibrated.units) +
                           ", the layout's are " + LengthUnitName(layout->units));
  // The standard deviation of each transducer's zero length and scale there.
  const int m = calibrated.num_transducers();
  std::vector<std::optional<double>> zero_sd(m), scale_sd(m);
  double inflation = 1.0;
  if (calibrated.calibration_covariance) {
    const CalibrationCovariance& c = *calibrated.calibration_covariance;
    std::vector<int> taken;  // covariance rows of the terms taken
    for (size_t k = 0; k < c.parameters.size(); ++k) {
      LayoutParameter p;
      if (!ParseLayoutParameterName(calibrated, c.parameters[k], &p)) continue;
      const bool zero = p.kind == LayoutParameter::Kind::kZeroLength;
      if (!(zero && terms.zero_length) && !(p.kind == LayoutParameter::Kind::kScale && terms.scale))
        continue;
      // Only the layout's transducers: the others' terms are not taken.
      if (layout->TransducerIndex(calibrated.transducers[p.index].id) < 0) continue;
      const double var = c.matrix(k, k);
      if (!std::isfinite(var) || !(var > 0.0))
        return InvalidArgument(source + ": calibration_covariance: " + c.parameters[k] +
                               " has variance " + std::to_string(var) +
                               " (a prior needs a positive, finite one)");
      (zero ? zero_sd : scale_sd)[p.index] = std::sqrt(var);
      taken.push_back(static_cast<int>(k));
    }
    // The priors are independent, one per number, and the terms taken are
    // correlated: their marginal std devs alone would claim more information
    // than the covariance holds in some direction. With R the terms'
    // correlation matrix and D their variances, Cov <= lambda_max(R) D, so
    // priors of variance lambda_max(R) D claim no more than Cov in any
    // direction (lambda_max >= 1: R's trace is its size).
    if (taken.size() > 1) {
      const int n = static_cast<int>(taken.size());
      Eigen::MatrixXd r(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          r(i, j) = c.matrix(taken[i], taken[j]) /
                    std::sqrt(c.matrix(taken[i], taken[i]) * c.matrix(taken[j], taken[j]));
      const double lambda_max =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(r, Eigen::EigenvaluesOnly)
              .eigenvalues()
              .maxCoeff();
      inflation = std::sqrt(std::max(1.0, lambda_max));
      for (auto* sd : {&zero_sd, &scale_sd})
        for (std::optional<double>& v : *sd)
          if (v) *v *= inflation;
    }
  }
  Layout out = *layout;
  TransducerPriorsSummary s;
  s.inflation = inflation;
  for (Transducer& t : out.transducers) {
    const int i = calibrated.TransducerIndex(t.id);
    if (i < 0) return InvalidArgument(source + ": no transducer '" + t.id + "'");
    const Transducer& c = calibrated.transducers[i];
    const std::string& anchor = calibrated.anchors[c.anchor].id;
    const std::string& attachment = calibrated.attachments[c.attachment].id;
    if (anchor != out.anchors[t.anchor].id || attachment != out.attachments[t.attachment].id)
      return InvalidArgument(source + ": transducer '" + t.id + "' joins " + anchor + " and " +
                             attachment + ", the layout's joins " + out.anchors[t.anchor].id +
                             " and " + out.attachments[t.attachment].id);
    if (terms.zero_length) {
      t.zero_length = c.zero_length;
      t.zero_length_sigma = zero_sd[i] ? zero_sd[i] : c.zero_length_sigma;
      s.zero_length_priors += t.zero_length_sigma.has_value();
      s.values_only += !t.zero_length_sigma.has_value();
    }
    if (terms.scale) {
      t.scale = c.scale;
      t.scale_sigma = scale_sd[i] ? scale_sd[i] : c.scale_sigma;
      s.scale_priors += t.scale_sigma.has_value();
      s.values_only += !t.scale_sigma.has_value();
    }
  }
  const Status v = ValidateLayout(out, source + " (its priors on the layout)");
  if (!v.ok()) return v;
  *layout = std::move(out);
  if (summary != nullptr) *summary = s;
  return Status::Ok();
}

}  // namespace wirepose
