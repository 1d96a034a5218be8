// Statistics: the distribution tails every test and protection level is
// thresholded with.
//
// The estimator's consistency tests compare chi-square statistics (weighted
// residuals, innovations) with ChiSquareUpperQuantile(p_fa, dof); the
// per-cable tests and protection levels use NormalUpperQuantile. Both are
// computed once per estimator (tables by dof), never per sample.
#ifndef WIREPOSE_ESTIMATOR_STATISTICS_H_
#define WIREPOSE_ESTIMATOR_STATISTICS_H_

namespace wirepose {

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes 6.2: series for
// x < a + 1, continued fraction otherwise).
double RegularizedGammaQ(double a, double x);
// P(chi2_dof > x).
double ChiSquareSurvival(double x, int dof);
// The x with P(chi2_dof > x) = p (bisection on ChiSquareSurvival, rel. 1e-12);
// dof >= 1, 0 < p < 1. E.g. dof 1, p 1e-3 -> 10.828.
double ChiSquareUpperQuantile(double p, int dof);
// The k with P(N(0,1) > k) = p.
double NormalUpperQuantile(double p);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_STATISTICS_H_
