// The study numerics on sequences whose answers are known by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "study/orders.h"

using namespace hairref;

namespace {
std::vector<double> steps(int n, double h0 = 0.125) {
  std::vector<double> h;
  for (int i = 0; i < n; ++i) h.push_back(h0 / double(1 << i));
  return h;
}
std::vector<double> powerLaw(const std::vector<double>& h, double c, double p) {
  std::vector<double> e;
  for (double x : h) e.push_back(c * std::pow(x, p));
  return e;
}
}  // namespace

TEST(Orders, ExactPowerLawsGiveTheirOrderWithAClosedInterval) {
  const auto h = steps(4);
  const OrderFit f = fitOrder(h, powerLaw(h, 3.0, 2.0));
  EXPECT_EQ(f.levels, 4);
  EXPECT_NEAR(f.order, 2.0, 1e-12);
  EXPECT_NEAR(f.lo, 2.0, 1e-9);  // no residual: the interval has no width
  EXPECT_NEAR(f.hi, 2.0, 1e-9);
}

TEST(Orders, IntervalIsStudentTTimesTheSlopesStandardError) {
  // log2 h = 0, 1, 2 and log2 e = 0, 1.1, 2: slope 1, residuals -1/30, 2/30, -1/30, so
  // RSS = 6/900, se = sqrt(RSS / 1 / 2) = 0.0577350, t(1 dof) = 12.706: +-0.733577.
  const OrderFit f = fitOrder({1, 2, 4}, {1, std::exp2(1.1), 4});
  EXPECT_NEAR(f.order, 1.0, 1e-12);
  EXPECT_NEAR(f.hi - f.order, 12.706 * std::sqrt(6.0 / 900 / 2), 1e-9);
  EXPECT_NEAR(f.order - f.lo, 0.733581, 1e-6);
  EXPECT_DOUBLE_EQ(studentT95(1), 12.706);
  EXPECT_DOUBLE_EQ(studentT95(20), 2.086);
  EXPECT_DOUBLE_EQ(studentT95(200), 2.086);
}

TEST(Orders, TheCheckRejectsTheNeighbouringOrders) {
  const auto h = steps(4);
  EXPECT_TRUE(checkOrder(fitOrder(h, powerLaw(h, 1, 2)), 2).pass);
  EXPECT_TRUE(checkOrder(fitOrder(h, powerLaw(h, 1, 2)), 2).resolved);
  // Noise of +-20% on three levels: the estimate passes, the interval (t = 12.7) is too wide
  // to exclude the neighbours.
  const OrderCheck noisy = checkOrder(fitOrder({0.25, 0.125, 0.0625}, {0.0625 * 1.2, 0.015625 * 0.8, 0.00390625 * 1.2}), 2);
  EXPECT_TRUE(noisy.pass) << noisy.why;
  EXPECT_FALSE(noisy.resolved) << noisy.why;
  // A first-order method declared second order fails, and the other way round.
  const OrderCheck first = checkOrder(fitOrder(h, powerLaw(h, 1, 1)), 2);
  EXPECT_FALSE(first.pass);
  EXPECT_NE(first.why.find("1.00 from the declared 2"), std::string::npos) << first.why;
  EXPECT_FALSE(checkOrder(fitOrder(h, powerLaw(h, 1, 2)), 1).pass);
  EXPECT_FALSE(checkOrder(fitOrder(h, powerLaw(h, 1, 3)), 2).pass);
  // Just inside and just outside the window of 0.5.
  EXPECT_TRUE(checkOrder(fitOrder(h, powerLaw(h, 1, 1.45)), 1).pass);
  EXPECT_FALSE(checkOrder(fitOrder(h, powerLaw(h, 1, 1.55)), 1).pass);
  // Two levels give an order but no interval, and no check.
  const OrderFit two = fitOrder({0.5, 0.25}, {0.5, 0.125});
  EXPECT_EQ(two.levels, 2);
  EXPECT_NEAR(two.order, 2.0, 1e-12);
  EXPECT_TRUE(std::isnan(two.lo));
  EXPECT_FALSE(checkOrder(two, 2).pass);
  // Levels at zero error (rounding, the reference itself) are left out, not logged as -inf.
  EXPECT_EQ(fitOrder({0.5, 0.25, 0.125}, {0.25, 0.0625, 0}).levels, 2);
}

TEST(Orders, LevelDifferencesAreUnbiasedWhereATooCloseReferenceIsNot) {
  // u(h) = 1 + h, an exactly first-order method. Its errors against a reference only 2x
  // finer than the finest level, |u(h) - u(h_f / 2)|, look steeper than first order on the
  // finest pair; the differences between consecutive levels keep order 1 exactly.
  const auto h = steps(4);
  const double hRef = h.back() / 2;
  std::vector<double> againstRef, toNext, hNext;
  for (double x : h) againstRef.push_back(std::abs((1 + x) - (1 + hRef)));
  for (size_t i = 0; i + 1 < h.size(); ++i) {
    toNext.push_back(std::abs((1 + h[i]) - (1 + h[i + 1])));
    hNext.push_back(h[i]);
  }
  EXPECT_NEAR(std::log2(againstRef[2] / againstRef[3]), std::log2(3.0), 1e-12);  // 1.58 on the finest pair
  EXPECT_GT(fitOrder(h, againstRef).order, 1.25);  // 1.29 over the four levels
  const OrderFit f = fitOrder(hNext, toNext);
  EXPECT_NEAR(f.order, 1.0, 1e-12);
  EXPECT_TRUE(checkOrder(f, 1).pass);
}

TEST(Orders, RichardsonRecoversTheFinerLevelsError) {
  // u(h) = 1 + h^2 at h = 0.1 and 0.05: the difference 0.0075 over 2^2 - 1 is 0.0025, the
  // finer level's error exactly.
  EXPECT_NEAR(richardsonError(0.01 - 0.0025, 2, 2), 0.0025, 1e-15);
  // A reference 4x finer than a first-order level has a third of that level's distance to it.
  EXPECT_NEAR(richardsonError(0.3, 4, 1), 0.1, 1e-15);
  EXPECT_TRUE(std::isnan(richardsonError(0.3, 1, 1)));
}

TEST(Orders, HalvingCostFromErrorAgainstTime) {
  const std::vector<double> t{1, 2, 4, 8};
  EXPECT_NEAR(halvingCost(t, {1, 0.5, 0.25, 0.125}), 2.0, 1e-12);   // e ~ 1/t
  EXPECT_NEAR(halvingCost(t, {1, std::sqrt(0.5), 0.5, std::sqrt(0.125)}), 4.0, 1e-12);  // e ~ t^-1/2 (sampling)
  EXPECT_TRUE(std::isnan(halvingCost(t, {1, 1, 1, 1})));  // time buys nothing
  EXPECT_TRUE(std::isnan(halvingCost({1}, {1})));
  EXPECT_DOUBLE_EQ(roundingFloor(2.0, std::ldexp(1.0, -24)), 32 * std::ldexp(1.0, -24));
}
