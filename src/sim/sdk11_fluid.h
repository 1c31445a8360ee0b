#pragma once
// The SDK 11 wind: the smoke solver of Fluid.cpp / FluidSim.fx as Hair.cpp drives it
// (stepFluidSimulation), pass for pass, on the CPU. One call of step() is one frame:
//   DemuxTo3DFluidObstacles  OBSTACLES cleared to exterior, then the implicits' cells
//                            voxelized (spheres with a 0.4 shell, cylinders 0.2; the first
//                            implicit that claims a cell wins; hair density is not an obstacle)
//   the impulse host logic   centre on the upwind face (truncated to int), wind force
//                            g_WindForce + a random offset lerped over 15 frames, clamped at 0
//   Advect                   VELOCITY1 = VELOCITY0 at (i+.5, j+.5, k) - dt v, trilinear, clamp;
//                            0 in obstacle cells
//   Gaussian                 alpha-blended impulse into VELOCITY1: a = exp(-(|x - c| s)^2),
//                            v = colour a + v (1 - a), w += a; the centre jittered by lilrand 0.4
//   Divergence               0.5 (dvx/dx + dvy/dy + dvz/dz), boundary neighbours at the
//                            obstacle velocity (0)
//   Jacobi x 2               p = (sum of 6 neighbours - div) / 6, boundary neighbours = centre;
//                            warm-started from the previous frame's pressure
//   Project                  VELOCITY0 = v - (1/1.2) 0.5 grad p, normal components at
//                            boundary neighbours masked to the obstacle velocity
// Only the cells 1..30 of each axis are ever drawn (Grid::InitSlice): the outer layer
// stays 0 (velocity and pressure: an open boundary).
// Storage: R16 half floats as the SDK's textures when halfFloatStorage (each write
// converts by D3D's rule, toward zero), float32 otherwise; OBSTACLES are R8_UNORM (exact here).
// Arithmetic: float32, unfused, in the shaders' order (sdk11_simulate.h); exp from the C
// library (rule N7). Determinism: bitwise (cells of a pass are independent).
#include <cstdint>
#include <functional>
#include <vector>

#include "sim/sdk11_simulate.h"

namespace hairref::sdk11 {

// The fluid's settings as Hair.cpp leaves them (preset 1, InitializeFluidState).
struct FluidParams {
  int size = 32;                      // g_fluidGridWidth/Height/Depth
  float timestep = 2.0f;              // Update(2.0f, ...)
  int jacobiIterations = 2;           // SetNumJacobiIterations(2)
  float rho = 1.2f;                   // the projection's density
  bool halfFloatStorage = true;       // R16_FLOAT / R16G16B16A16_FLOAT textures
  int filterFractionBits = 0;         // trilinear weights quantized (0 exact, 8 D3D11 hardware)
  float g_WindForce = 0.05f;
  Vec3f g_windVector{0.75089055f, 0.12556140f, 0.64838076f};
  float g_windImpulseRandomness = 0.16f;
  int g_windImpulseRandomnessSmoothingInterval = 15;
  float randCenterScale = 0.4f;
};

// float -> IEEE half -> float by D3D's data conversion rules: round toward zero, values
// past the half range clamp to +-65504.
float roundToHalf(float x);

// What one step did (rule N6 counts and the inputs a test wants to see).
struct FluidStepInfo {
  int impulseCell[3] = {0, 0, 0};     // Impulse(x, y, z): the truncated upwind centre
  Vec3f center;                       // the jittered Gaussian centre (cell0 units)
  float windForce = 0, impulseSize = 0;
  uint64_t boundaryCells = 0, interiorCells = 0;
  double maxDivergenceAfter = 0;      // |div| of VELOCITY0 over fluid cells after the projection
};

class Fluid {
 public:
  explicit Fluid(const FluidParams& p);

  // One stepFluidSimulation: the implicits (sphere/cylinder arrays of cbOnceOnly, in hair
  // space) voxelized through gridToWorld (scale(d) g_currentHairTransform), then the passes.
  // rand: the C library's rand() the host shares with the loader (draw order below).
  FluidStepInfo step(const CbOnceOnly& implicits, const Float4x4& gridToWorld, MsvcRand* rand);

  // Where the passes run: the CPU's (below) unless a backend sets its own (gpu/sdk11_vulkan.h
  // runs their twins on a Vulkan device). The host logic (the impulse's centre, colour and
  // size, the random draws) stays in step(); the passes get it and update textures().
  struct PassArgs {
    const CbOnceOnly* implicits = nullptr;
    Float4x4 gridToWorld;
    Vec3f center, color;
    float radius = 0;
  };
  using Passes = std::function<void(const PassArgs&, Fluid&)>;
  void setPasses(Passes p) { passes_ = std::move(p); }
  struct Textures {  // the render targets, [(z n + y) n + x]
    std::vector<Vec4f>&velocity0, &velocity1;
    std::vector<float>&pressure, &tempScalar, &divergence, &obstacles;
  };
  Textures textures() { return {vel0_.texels, vel1_, pressure_, temp_, div_, obstacles_}; }

  const FluidParams& params() const { return p_; }
  // VELOCITY0 as the hair samples it (g_FluidVelocityTexture).
  const VelocityTexture3D& velocity() const { return vel0_; }
  const std::vector<float>& pressure() const { return pressure_; }
  const std::vector<float>& obstacles() const { return obstacles_; }
  uint64_t bytes() const;

  // The passes, each over the inner cells (exposed for the per-rule tests).
  void voxelizeObstacles(const CbOnceOnly& implicits, const Float4x4& gridToWorld, FluidStepInfo* info);
  void advectVelocity();
  void gaussianImpulse(const Vec3f& center, const Vec3f& color, float radius);
  void divergence();
  void jacobi();  // jacobiIterations / 2 rounds of PRESSURE -> TEMPSCALAR -> PRESSURE
  void jacobiSweep(const std::vector<float>& src, std::vector<float>& dst);
  void project();

  size_t index(int i, int j, int k) const { return (size_t(k) * size_t(n_) + size_t(j)) * size_t(n_) + size_t(i); }
  std::vector<Vec4f>& velocity1() { return vel1_; }
  std::vector<Vec4f>& velocity0() { return vel0_.texels; }
  std::vector<float>& pressureMutable() { return pressure_; }
  std::vector<float>& obstaclesMutable() { return obstacles_; }
  const std::vector<float>& divergenceField() const { return div_; }

 private:
  float store(float v) const { return p_.halfFloatStorage ? roundToHalf(v) : v; }
  Vec4f store(const Vec4f& v) const { return {store(v.x), store(v.y), store(v.z), store(v.w)}; }
  bool isBoundary(int i, int j, int k) const;
  template <class F> void forInner(F&& f);

  FluidParams p_;
  int n_;
  VelocityTexture3D vel0_;
  std::vector<Vec4f> vel1_;
  std::vector<float> pressure_, temp_, div_, obstacles_;
  Passes passes_;
  int time_ = 0;                      // stepFluidSimulation's static counter
  bool offsetsDrawn_ = false;
  float prevRandOffset_ = 0, currRandOffset_ = 0;
};

inline constexpr float kObstacleExterior = 1.0f;
inline constexpr float kObstacleBoundary = 128.0f / 255.0f;
inline constexpr float kObstacleInterior = 0.0f;

}  // namespace hairref::sdk11
