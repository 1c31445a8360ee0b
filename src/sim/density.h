#pragma once
// Inter-hair forces (PIPELINE.md section 2): hair (and optionally obstacles) voxelized into
// a low-resolution density grid, blurred, and a force along the negative density gradient
// pushes vertices out of dense regions (volume preservation). The SDK 11 build builds the
// grid (32^3, blur radius 5, sigma 4, threshold 10.4, constant 0.001) but never applies
// the force: `force = "off"` reproduces that; `"bertails"` is the fixed-magnitude local
// force of Bertails et al. 2005 for comparison.
//
// Splat: trilinear, in fixed point. Each vertex's eight weights are products of 10-bit
// fractions, so they sum to exactly 2^30; cells accumulate int64 with integer atomics.
// The grid is therefore mass-conserving exactly and independent of the order and thread
// count (rule N4). Density is in vertices per cell.
// Blur: separable Gaussian, zero outside the grid (the grid is padded so hair stays
// inside). Gradient: central differences (one-sided at the border), per hair unit,
// sampled trilinearly at each vertex.
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"
#include "io/asset.h"
#include "sim/grid.h"

namespace hairref {

enum class DensityForce { kGradient, kBertails, kOff };

struct DensityParams {
  int grid = 32;
  double pad = 0.15;           // grid box = rest hair bounds padded by this fraction
  int blurRadius = 5;          // cells; 0 = no blur
  double blurSigma = 4.0;
  double threshold = 10.4;     // force only where density exceeds this (vertices per cell)
  double strength = 0.001;     // force constant (acceleration per unit gradient, or magnitude for bertails)
  DensityForce force = DensityForce::kGradient;
  bool obstacles = false;      // add implicit obstacles to the density
  double obstacleDensity = 20.0;
  std::string str() const;
};

inline constexpr int64_t kSplatOne = int64_t(1) << 30;

struct DensityField {
  GridFrame frame;
  Vec3d shift{0, 0, 0};                 // the grid follows the head's translation
  std::vector<int64_t> fixedMass;       // splat, units of 2^-30 vertex
  std::vector<float> density;           // g_HairDensity: after obstacles and blur
  std::vector<Vec3f> gradient;          // g_HairDensityGradient (per hair unit)
  uint64_t clamped = 0;                 // vertices outside the grid, clamped into border cells
  uint64_t bytes() const {
    return fixedMass.size() * 8 + density.size() * 4 + gradient.size() * sizeof(Vec3f);
  }
};

// Fixed-point trilinear splat of every finite vertex into field->fixedMass.
template <class Real>
void splatDensity(const std::vector<Vec4<Real>>& pos, DensityField* field);

// Obstacles, blur and gradient from field->fixedMass.
void finishDensity(const DensityParams& p, const std::vector<Obstacle>& obstacles, DensityField* field);

// Per-vertex acceleration (zero for pinned vertices and below the threshold).
template <class Real>
void densityForce(const DensityParams& p, const DensityField& field, const std::vector<Vec4<Real>>& pos,
                  std::vector<Vec3<Real>>* accel);

// The normalized 1D Gaussian kernel of the blur (2 radius + 1 taps).
std::vector<double> gaussianKernel(int radius, double sigma);

}  // namespace hairref
