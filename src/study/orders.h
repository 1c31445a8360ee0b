#pragma once
// The numerics of a convergence study, free of any scene: observed orders fitted over
// several levels with a confidence interval, the check of a declared order, Richardson's
// estimate of a reference's own error, the rounding floor below which an error counts
// ulps, not method error, and the price of halving the error in time.
#include <string>
#include <vector>

namespace hairref {

// e = C h^p fitted by least squares on log2 e against log2 h: the order p with its 95%
// interval (Student t with n - 2 degrees of freedom; NaN ends when n = 2, where two levels
// give an order but no spread). Levels with e <= 0 or h <= 0 are left out.
struct OrderFit {
  double order = 0, lo = 0, hi = 0;
  int levels = 0;  // the levels the fit used; 0: no fit (fewer than two usable)
};
OrderFit fitOrder(const std::vector<double>& h, const std::vector<double>& e);

// Whether an observed order supports the declared one: at least three levels and the fitted
// order within half an order of the declared, so that the neighbouring orders (declared +- 1)
// are rejected. `resolved`: the 95% interval excludes both neighbours too (with three or
// four levels it often cannot: the report says so). `why` says which rule decided.
struct OrderCheck {
  bool pass = false, resolved = false;
  std::string why;
};
OrderCheck checkOrder(const OrderFit& f, double declared);

// The finer level's error from two levels whose step sizes differ by `ratio` (> 1) for a
// method of order p: |u_coarse - u_fine| / (ratio^p - 1).
double richardsonError(double difference, double ratio, double p);

// The rounding floor of an error measured in a format with unit roundoff `epsilon` on values
// of magnitude `scale`: 16 ulps. Errors below it measure rounding, not the method, and are
// left out of order fits (16: the RMS of independent one-ulp differences summed over a few
// operations stays well below it).
double roundingFloor(double scale, double epsilon);

// To halve the error you pay this factor in time: from the log-log least-squares slope q of
// error against time (e ~ t^q, q < 0), 2^(-1/q). NaN when fewer than two usable points or
// when time does not buy accuracy (q >= 0).
double halvingCost(const std::vector<double>& seconds, const std::vector<double>& e);

// The two-sided 95% quantile of Student's t with `dof` degrees of freedom (dof >= 1).
double studentT95(int dof);

}  // namespace hairref
