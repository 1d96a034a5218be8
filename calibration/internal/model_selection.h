// Private to wirepose::calibration: the model choice behind
// GeometricCalibrationOptions::solve_auto (geometric_calibration.h).
#ifndef WIREPOSE_CALIBRATION_INTERNAL_MODEL_SELECTION_H_
#define WIREPOSE_CALIBRATION_INTERNAL_MODEL_SELECTION_H_

#include <vector>

#include "calibration/geometric_calibration.h"
#include "calibration/survey_log.h"
#include "estimator/layout.h"

namespace wirepose {
namespace internal {

// Blocked cross-validation over time blocks of the rows: every candidate is
// fitted without one block and scored on it (HeldOutScore), for every block;
// the candidate with the smallest held-out RMS that the full rows accept is
// solved on all of them. The result lists every candidate's figure.
GeometricCalibrationResult SelectCalibrationModel(const Layout& initial,
                                                  const ReadingsLog& readings,
                                                  const TruthLog* truth,
                                                  const GeometricCalibrationOptions& options);

// Held-out residuals of `layout` on `rows` of `readings`: each reading's
// whitened residual (sigmas of `sigma_layout`) at the truth pose, or, without
// truth, at the pose fitted to the row (robust_fit.h; rows with fewer than 4
// readings skipped), appended to *residuals; *redundancy grows by the
// readings (with truth) or the readings less 3 per row (without).
void HeldOutResiduals(const Layout& layout, const Layout& sigma_layout, const ReadingsLog& readings,
                      const TruthLog* truth, const std::vector<int>& rows,
                      std::vector<double>* residuals, double* redundancy);

// sqrt(sum min(e^2, clip^2) / redundancy).
double HeldOutRms(const std::vector<double>& residuals, double redundancy, double clip);

// The factor f that makes the residuals inside `clip` * f have RMS f
// (iterated from 1): the sigma the held-out rows support, in units of the
// sigma they were whitened with.
double HeldOutSigmaFactor(const std::vector<double>& residuals, double redundancy, double clip);

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_INTERNAL_MODEL_SELECTION_H_
