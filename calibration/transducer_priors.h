// Transducer priors from a layout calibrated elsewhere: a bench, or an
// earlier survey of the same installation (docs/CALIBRATION.md, "Transducer
// priors"). A cable's zero length and scale belong to the transducer more than
// to where the machine happened to be; a survey that covers part of the
// workspace cannot determine a scale, while one that covered it (or a bench)
// did, and says how well.
//
// Every transducer of `layout` takes the zero_length and scale (or the terms
// asked for: TransducerPriorTerms) of the transducer with the same id in
// `calibrated` (which must join the same anchor and attachment ids), and
// their standard deviations, the square roots of calibrated's
// calibration_covariance diagonal, as zero_length_sigma and scale_sigma, each
// times one factor for their correlation (independent priors must not claim
// more than the joint covariance holds: TransducerPriorsSummary::inflation).
// A calibration then starts there and moves them only as far as its own data
// prove. A term the other calibration did not solve (no covariance entry)
// takes calibrated's value and its prior when it has one, else its value
// alone, without a prior. Nothing else is copied: geometry, sigmas and the
// calibration region stay `layout`'s.
//
//   wirepose::Layout bench, layout;  // loaded
//   wirepose::TransducerPriorsSummary summary;
//   wirepose::Status s = wirepose::ApplyTransducerPriors(bench, "bench.json", &layout, &summary);
#ifndef WIREPOSE_CALIBRATION_TRANSDUCER_PRIORS_H_
#define WIREPOSE_CALIBRATION_TRANSDUCER_PRIORS_H_

#include <string>

#include "common/status.h"
#include "estimator/layout.h"

namespace wirepose {

// Which terms to take (both by default). A zero length measured with the
// machine standing still is conditional on where that survey put the
// attachments; when the data to calibrate see them elsewhere (a moving
// machine whose readings lag the truth: docs/REAL_DATA.md), the scales alone
// travel.
struct TransducerPriorTerms {
  bool zero_length = true;
  bool scale = true;
};
// Parses "zero_length,scale" (either order), "scale" or "zero_length"; and
// back ("zero_length,scale", "zero_length", "scale"; "" for neither).
Status ParseTransducerPriorTerms(const std::string& list, TransducerPriorTerms* terms);
std::string TransducerPriorTermsToString(const TransducerPriorTerms& terms);

struct TransducerPriorsSummary {
  int zero_length_priors = 0;  // zero lengths that got a prior
  int scale_priors = 0;        // scales that got a prior
  int values_only = 0;         // terms copied without a prior (never solved there)
  // The factor on every std dev taken from the covariance: sqrt of the
  // largest eigenvalue of the terms' correlation matrix (1 when uncorrelated).
  double inflation = 1.0;
  // One line, e.g. (the UWB survey's scales, docs/REAL_DATA.md) "0 zero
  // lengths and 24 scales with priors (std devs x 1.208 for their
  // correlation), 0 values without".
  std::string ToString() const;
};

// On failure (`calibrated` breaking the layout rules, a unit or transducer
// mismatch, a non-positive or non-finite variance of a term taken) `layout`
// is unchanged and the message starts with `source`.
Status ApplyTransducerPriors(const Layout& calibrated, const std::string& source, Layout* layout,
                             TransducerPriorsSummary* summary,
                             const TransducerPriorTerms& terms = TransducerPriorTerms());

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_TRANSDUCER_PRIORS_H_
