// Density grid (inter-hair forces) and the wind fluid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/parallel.h"
#include "core/rng.h"
#include "sim/density.h"
#include "sim/fluid.h"

using namespace hairref;

namespace {
std::vector<Vec4f> cloud(int n, uint64_t seed, float spread = 1.0f) {
  std::vector<Vec4f> v;
  for (int i = 0; i < n; ++i) {
    RngKey k{seed, uint32_t(i), 0, Purpose::kTest};
    v.push_back(Vec4f(spread * (uniform01(k, 0) - 0.5f), spread * (uniform01(k, 1) - 0.5f), spread * (uniform01(k, 2) - 0.5f), 0));
  }
  return v;
}
DensityField field(int n) {
  DensityField f;
  f.frame = GridFrame::around(n, {-1, -1, -1}, {1, 1, 1}, 0.0);
  return f;
}
}  // namespace

TEST(Density, SplatConservesMassExactlyAndIgnoresOrderAndThreads) {
  auto pts = cloud(5000, 1, 1.8f);
  DensityField a = field(16);
  splatDensity(pts, &a);
  int64_t total = std::accumulate(a.fixedMass.begin(), a.fixedMass.end(), int64_t(0));
  EXPECT_EQ(total, int64_t(pts.size()) * kSplatOne);  // exactly, in fixed point
  std::vector<Vec4f> rev(pts.rbegin(), pts.rend());
  DensityField b = field(16);
  {
    ThreadLimit one(1);
    splatDensity(rev, &b);
  }
  EXPECT_EQ(a.fixedMass, b.fixedMass);
}

TEST(Density, ASingleVertexAtACellCentreLandsInThatCell) {
  DensityField f = field(4);  // cells of 0.5, centres at -0.75, -0.25, 0.25, 0.75
  std::vector<Vec4f> p{{-0.25f, 0.25f, 0.75f, 0}};
  splatDensity(p, &f);
  EXPECT_EQ(f.fixedMass[f.frame.index(1, 2, 3)], kSplatOne);
  DensityParams dp;
  dp.blurRadius = 0;
  finishDensity(dp, {}, &f);
  EXPECT_EQ(f.density[f.frame.index(1, 2, 3)], 1.0f);
}

TEST(Density, BlurConservesMassAwayFromTheBorderAndGradientOfALinearFieldIsExact) {
  DensityField f = field(24);
  std::vector<Vec4f> p(1000, Vec4f(0, 0, 0, 0));  // all hair in one voxel (a hard case)
  splatDensity(p, &f);
  DensityParams dp;
  dp.blurRadius = 5;
  dp.blurSigma = 4;
  finishDensity(dp, {}, &f);
  double sum = 0;
  for (float v : f.density) sum += v;
  EXPECT_NEAR(sum, 1000.0, 1000.0 * 1e-5);
  for (float v : f.density) ASSERT_TRUE(std::isfinite(v));
  // Gradient: set a linear field by hand (density = 3x + 2y - z in hair units).
  DensityField g = field(8);
  g.fixedMass.assign(g.frame.cells(), 0);
  DensityParams nb;
  nb.blurRadius = 0;
  finishDensity(nb, {}, &g);
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        Vec3d c = g.frame.origin + Vec3d(i + 0.5, j + 0.5, k + 0.5) * g.frame.cell;
        g.density[g.frame.index(i, j, k)] = float(3 * c.x + 2 * c.y - c.z);
      }
  // Recompute only the gradient: finishDensity from fixed mass would overwrite the field,
  // so use the force path, which samples the stored gradient after recomputation below.
  std::vector<float> saved = g.density;
  g.gradient.clear();
  // central differences of the saved field, as finishDensity computes them
  DensityField h = g;
  h.fixedMass.assign(h.frame.cells(), 0);
  for (size_t c = 0; c < saved.size(); ++c) h.fixedMass[c] = int64_t(std::llround(double(saved[c]) * double(kSplatOne)));
  finishDensity(nb, {}, &h);
  for (auto& gr : h.gradient) {
    EXPECT_NEAR(gr.x, 3.0f, 1e-4f);
    EXPECT_NEAR(gr.y, 2.0f, 1e-4f);
    EXPECT_NEAR(gr.z, -1.0f, 1e-4f);
  }
}

TEST(Density, ForcePointsDownTheGradientBertailsHasFixedMagnitudeOffIsZero) {
  DensityField f = field(16);
  auto pts = cloud(20000, 5, 0.6f);  // a dense ball at the centre
  splatDensity(pts, &f);
  DensityParams dp;
  dp.blurRadius = 2;
  dp.blurSigma = 1.5;
  dp.threshold = 0.0;
  dp.strength = 2.0;
  finishDensity(dp, {}, &f);
  std::vector<Vec4f> probe{{0.3f, 0.0f, 0.0f, 0}, {0.0f, -0.3f, 0.0f, 0}};
  std::vector<Vec3f> acc;
  densityForce(dp, f, probe, &acc);
  EXPECT_GT(acc[0].x, 0.0f);  // pushed outward, away from the dense centre
  EXPECT_LT(acc[1].y, 0.0f);
  dp.force = DensityForce::kBertails;
  densityForce(dp, f, probe, &acc);
  EXPECT_NEAR(length(acc[0]), 2.0f, 1e-5f);
  EXPECT_NEAR(length(acc[1]), 2.0f, 1e-5f);
  dp.force = DensityForce::kOff;
  densityForce(dp, f, probe, &acc);
  EXPECT_EQ(acc[0], Vec3f(0, 0, 0));
  dp.force = DensityForce::kGradient;
  dp.threshold = 1e9;  // below threshold: no force
  densityForce(dp, f, probe, &acc);
  EXPECT_EQ(acc[1], Vec3f(0, 0, 0));
}

TEST(Wind, ProjectionRemovesMostOfTheDivergenceAndTheTruthSolveMeetsItsResidual) {
  WindParams p;
  p.grid = 16;
  p.impulse = 0.5;
  p.variation = 0.0;
  p.hairObstacles = false;
  GridFrame g = GridFrame::around(16, {-1, -1, -1}, {1, 1, 1}, 0.0);
  WindFluid few(p, g);
  WindDiagnostics d6 = few.step(0, {0, 0, 0}, {}, nullptr);
  WindParams t = p;
  t.pressureTolerance = 1e-6;
  WindFluid truth(t, g);
  WindDiagnostics dt = truth.step(0, {0, 0, 0}, {}, nullptr);
  EXPECT_LT(dt.pressureResidual, 1e-6);
  EXPECT_GT(dt.pressureIterations, 6);
  EXPECT_LT(dt.rmsDivergence, d6.rmsDivergence);
  // Divergence before projection, for scale.
  WindParams none = p;
  none.jacobiIterations = 0;
  WindFluid raw(none, g);
  WindDiagnostics d0 = raw.step(0, {0, 0, 0}, {}, nullptr);
  EXPECT_LT(d6.rmsDivergence, d0.rmsDivergence);
}

TEST(Wind, ImpulseNoiseIsASmoothedCounterBasedSequence) {
  WindParams p;
  p.smoothFrames = 15;
  WindFluid f(p, GridFrame::around(4, {0, 0, 0}, {1, 1, 1}, 0));
  double maxJump = 0;
  for (uint64_t fr = 20; fr < 400; ++fr) {
    double n = f.noise(fr);
    ASSERT_LE(std::abs(n), 1.0);
    maxJump = std::max(maxJump, std::abs(n - f.noise(fr - 1)));
    ASSERT_EQ(n, f.noise(fr));  // pure function of the frame
  }
  EXPECT_LE(maxJump, 2.0 / 15 + 1e-12);  // one draw enters, one leaves the window
  WindParams q = p;
  q.smoothFrames = 1;
  WindFluid raw(q, GridFrame::around(4, {0, 0, 0}, {1, 1, 1}, 0));
  double rawJump = 0;
  for (uint64_t fr = 20; fr < 400; ++fr) rawJump = std::max(rawJump, std::abs(raw.noise(fr) - raw.noise(fr - 1)));
  EXPECT_GT(rawJump, 1.0);
}

TEST(Wind, SolidCellsHaveZeroVelocity) {
  WindParams p;
  p.grid = 12;
  p.ambient = {1, 0, 0};
  p.impulse = 0;
  p.hairObstacles = false;
  Obstacle ball;
  ball.toHair = Mat4::scale(0.5, 0.5, 0.5);
  ball.toObject = ball.toHair.inverse();
  WindFluid f(p, GridFrame::around(12, {-1, -1, -1}, {1, 1, 1}, 0.0));
  WindDiagnostics d = f.step(0, {0, 0, 0}, {ball}, nullptr);
  EXPECT_GT(d.solidCells, 0u);
  for (size_t c = 0; c < f.solid().size(); ++c)
    if (f.solid()[c]) {
      ASSERT_EQ(f.velocity()[c], Vec3f(0, 0, 0));
    }
}

TEST(Grid, ObstacleCellsOverBoundingBoxesMatchEveryCellTested) {
  // markObstacleCells visits only each implicit's bounding box; a brute-force test of
  // every cell centre must mark exactly the same cells (a sphere, a cylinder and a
  // capsule; rotated, scaled, shifted, and partly outside the grid).
  GridFrame g = GridFrame::around(20, {-2, -1, -3}, {3, 2, 1}, 0.1);
  const Vec3d shift(0.3, -0.2, 0.1);
  std::vector<Obstacle> obs(3);
  obs[1].kind = Obstacle::Kind::kCylinder;
  obs[2].kind = Obstacle::Kind::kCapsule;
  obs[0].toHair = Mat4::scale(1.5, 0.7, 1.1) * Mat4::rotationY(0.6) * Mat4::translation(0.5, 0.4, -1.0);
  obs[1].toHair = Mat4::scale(0.4, 0.4, 0.4) * Mat4::translation(2.9, 1.9, 0.9);     // mostly outside
  obs[2].toHair = Mat4::scale(2.0, 0.3, 0.5) * Mat4::rotationX(1.1) * Mat4::translation(-1.0, 0.0, -2.0);
  for (auto& o : obs) o.toObject = o.toHair.inverse();
  std::vector<uint8_t> fast(g.cells(), 0), slow(g.cells(), 0);
  markObstacleCells(g, shift, obs, &fast);
  size_t marked = 0;
  for (int k = 0; k < g.n; ++k)
    for (int j = 0; j < g.n; ++j)
      for (int i = 0; i < g.n; ++i) {
        Vec3d w = g.origin + shift + Vec3d(i + 0.5, j + 0.5, k + 0.5) * g.cell;
        for (auto& o : obs)
          if (o.contains(w)) slow[g.index(i, j, k)] = 1;
        marked += slow[g.index(i, j, k)];
      }
  EXPECT_GT(marked, 100u);
  EXPECT_EQ(fast, slow);
}

TEST(Density, WorldUnitsArePerVolumeWithTheBlurInHairUnits) {
  std::vector<Vec4f> pts = cloud(400, 9);
  DensityField cellF = field(16), worldF = field(16);
  splatDensity(pts, &cellF);
  splatDensity(pts, &worldF);
  DensityParams c;
  c.blurRadius = 0;
  DensityParams w = c;
  w.worldUnits = true;
  finishDensity(c, {}, &cellF);
  finishDensity(w, {}, &worldF);
  const double vol = cellF.frame.cell * cellF.frame.cell * cellF.frame.cell;
  // Both grids are float roundings of exact values (2 ulp ~ 2.4e-7 relative apart at most).
  for (size_t i = 0; i < cellF.density.size(); ++i) ASSERT_NEAR(worldF.density[i], cellF.density[i] / vol, 1e-6 * (1 + cellF.density[i] / vol));
  // Sigma in hair units: 0.3 units on cells of h is sigma 0.3 / h cells, radius ceil(3 sigma / h).
  w.blurRadius = 1;
  w.blurSigma = 0.3;
  const double h = cellF.frame.cell;
  EXPECT_DOUBLE_EQ(w.blurSigmaCells(h), 0.3 / h);
  EXPECT_EQ(w.blurRadiusCells(h), int(std::ceil(0.9 / h)));
  EXPECT_EQ(c.blurRadiusCells(h), 0);  // radius 0: no blur in either unit
}

TEST(Wind, WorldUnitsConvertOnceToGridUnits) {
  WindParams p;
  p.worldUnits = true;
  p.ambient = {0.2, 0, 0};
  p.impulse = 0.5;
  p.sourceRadius = 1.0;
  p.hairObstacleDensity = 8.0;
  p.strength = 2.0;
  WindParams g = p.inGridUnits(0.25);
  EXPECT_FALSE(g.worldUnits);
  EXPECT_DOUBLE_EQ(g.ambient.x, 0.8);  // 0.2 units per time = 0.8 cells per time
  EXPECT_DOUBLE_EQ(g.impulse, 2.0);
  EXPECT_DOUBLE_EQ(g.sourceRadius, 4.0);
  EXPECT_DOUBLE_EQ(g.hairObstacleDensity, 8.0 * 0.25 * 0.25 * 0.25);  // per volume -> per cell
  EXPECT_DOUBLE_EQ(g.strength, 0.5);   // force = (cells per time x 0.25) x 2
  WindParams same = WindParams{}.inGridUnits(0.25);
  EXPECT_EQ(same.impulse, WindParams{}.impulse);  // cell units pass through unchanged
}
