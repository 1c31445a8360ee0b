#pragma once
// Counter-based randomness (rule N5): every random number is a pure function of
// (seed, strand, vertex, purpose, draw). No state, no generator shared across threads,
// so results do not depend on thread count or evaluation order.
//
// The mixer is the 64-bit finalizer of SplitMix64 applied over the key words; it passes
// the usual avalanche tests and is cheap. Uniform floats use the top 24 bits, so every
// value is exactly representable in float32 and the same in float and double builds.
#include <cmath>
#include <cstdint>

namespace hairref {

enum class Purpose : uint32_t {
  kClumpOffset = 1,
  kWidth = 2,
  kBarycentric = 3,
  kDeviation = 4,
  kTangentJitter = 5,
  kProcedural = 6,
  kWind = 7,
  kPixelNoise = 8,
  kPerturb = 9,
  kTest = 99,
};

struct RngKey {
  uint64_t seed = 0;
  uint32_t strand = 0;
  uint32_t vertex = 0;
  Purpose purpose = Purpose::kTest;
};

constexpr uint64_t mix64(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

constexpr uint64_t randomU64(const RngKey& k, uint32_t draw) {
  uint64_t h = mix64(k.seed);
  h = mix64(h ^ ((uint64_t(k.strand) << 32) | k.vertex));
  h = mix64(h ^ ((uint64_t(uint32_t(k.purpose)) << 32) | draw));
  return h;
}

// Uniform in [0, 1), a multiple of 2^-24.
constexpr float uniform01(const RngKey& k, uint32_t draw) {
  return float(randomU64(k, draw) >> 40) * (1.0f / 16777216.0f);
}

struct Gaussian2 {
  double x, y;
  uint32_t drawsUsed;
};

// A pair of independent standard normals by Marsaglia's polar method. Uses std::log and
// std::sqrt: sqrt is correctly rounded, log comes from the C library (rule N7).
// Consumes draws starting at firstDraw; returns how many it used so callers can chain.
inline Gaussian2 gaussianPair(const RngKey& k, uint32_t firstDraw) {
  uint32_t d = firstDraw;
  for (int attempt = 0; attempt < 64; ++attempt) {
    double u = 2.0 * double(uniform01(k, d)) - 1.0;
    double v = 2.0 * double(uniform01(k, d + 1)) - 1.0;
    d += 2;
    double s = u * u + v * v;
    if (s > 0.0 && s < 1.0) {
      double f = std::sqrt(-2.0 * std::log(s) / s);
      return {u * f, v * f, d - firstDraw};
    }
  }
  // Probability of reaching here is (1 - pi/4)^64 ~ 1e-43: deterministic fallback.
  return {0.0, 0.0, d - firstDraw};
}

}  // namespace hairref
