#include "study/orders.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace hairref {

double studentT95(int dof) {
  // Two-sided 95% quantiles of Student's t for 1..20 degrees of freedom; past 20 the value
  // at 20 (at most 6% wider than the normal 1.96: a study has a handful of levels).
  static const double t[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                             2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086};
  if (dof < 1) return std::numeric_limits<double>::quiet_NaN();
  return t[dof <= 20 ? dof - 1 : 19];
}

namespace {
// Least-squares slope of y over x with its standard error (NaN for n = 2).
struct Line {
  double slope = 0, se = 0;
  int n = 0;
};
Line fitLine(const std::vector<double>& x, const std::vector<double>& y) {
  Line l;
  l.n = int(x.size());
  if (l.n < 2) return l;
  double mx = 0, my = 0;
  for (int i = 0; i < l.n; ++i) { mx += x[i]; my += y[i]; }
  mx /= l.n;
  my /= l.n;
  double sxx = 0, sxy = 0;
  for (int i = 0; i < l.n; ++i) { sxx += (x[i] - mx) * (x[i] - mx); sxy += (x[i] - mx) * (y[i] - my); }
  if (!(sxx > 0)) { l.n = 0; return l; }
  l.slope = sxy / sxx;
  if (l.n == 2) { l.se = std::numeric_limits<double>::quiet_NaN(); return l; }
  double rss = 0;
  for (int i = 0; i < l.n; ++i) {
    const double r = y[i] - (my + l.slope * (x[i] - mx));
    rss += r * r;
  }
  l.se = std::sqrt(rss / (l.n - 2) / sxx);
  return l;
}
}  // namespace

OrderFit fitOrder(const std::vector<double>& h, const std::vector<double>& e) {
  if (h.size() != e.size()) throw Error("fitOrder: step sizes and errors differ in count");
  std::vector<double> x, y;
  for (size_t i = 0; i < h.size(); ++i)
    if (h[i] > 0 && e[i] > 0 && std::isfinite(h[i]) && std::isfinite(e[i])) {
      x.push_back(std::log2(h[i]));
      y.push_back(std::log2(e[i]));
    }
  const Line l = fitLine(x, y);
  OrderFit f;
  f.levels = l.n;
  if (l.n < 2) { f.levels = 0; return f; }
  f.order = l.slope;
  const double w = l.n > 2 ? studentT95(l.n - 2) * l.se : std::numeric_limits<double>::quiet_NaN();
  f.lo = f.order - w;
  f.hi = f.order + w;
  return f;
}

OrderCheck checkOrder(const OrderFit& f, double declared) {
  OrderCheck c;
  char b[160];
  if (f.levels < 3) {
    std::snprintf(b, sizeof b, "%d usable levels: an order needs at least three", f.levels);
  } else if (std::abs(f.order - declared) < 0.5) {
    c.pass = true;
    c.resolved = f.lo > declared - 1 && f.hi < declared + 1;
    std::snprintf(b, sizeof b, "order %.2f [%.2f, %.2f] is within 0.5 of the declared %g%s", f.order, f.lo, f.hi, declared,
                  c.resolved ? ", and its interval excludes the neighbouring orders" : "; its interval does not yet exclude a neighbouring order");
  } else {
    std::snprintf(b, sizeof b, "order %.2f [%.2f, %.2f] is %.2f from the declared %g (the window is 0.5)", f.order, f.lo, f.hi,
                  std::abs(f.order - declared), declared);
  }
  c.why = b;
  return c;
}

double richardsonError(double difference, double ratio, double p) {
  const double d = std::pow(ratio, p) - 1;
  return d > 0 ? difference / d : std::numeric_limits<double>::quiet_NaN();
}

double roundingFloor(double scale, double epsilon) { return 16 * epsilon * scale; }

double halvingCost(const std::vector<double>& seconds, const std::vector<double>& e) {
  std::vector<double> x, y;
  for (size_t i = 0; i < seconds.size() && i < e.size(); ++i)
    if (seconds[i] > 0 && e[i] > 0 && std::isfinite(seconds[i]) && std::isfinite(e[i])) {
      x.push_back(std::log2(seconds[i]));
      y.push_back(std::log2(e[i]));
    }
  const Line l = fitLine(x, y);
  if (l.n < 2 || !(l.slope < 0)) return std::numeric_limits<double>::quiet_NaN();
  return std::exp2(-1.0 / l.slope);
}

}  // namespace hairref
