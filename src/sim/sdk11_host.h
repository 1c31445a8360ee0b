#pragma once
// The Hair.cpp / LoadHairFile.cpp host code around UpdateParticlesSimulate: the static
// buffers CreateBuffers builds from the loaded asset, the implicits'
// InitialTransform, and one frame of OnD3D11FrameRender's simulation part (the head
// increment composed into g_TotalTransform, ExtractAndSetCollisionImplicitMatrices,
// WorldToGrid, the dispatch, then g_RootTransform := the increment). Float32 throughout,
// D3DX operations in the order float4x4 arithmetic gives them (sdk11_simulate.h).
// docs/sdk11.md maps each function to its SDK source and lists what stays open.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/asset.h"
#include <memory>

#include "sim/sdk11_fluid.h"
#include "sim/sdk11_simulate.h"

namespace hairref::sdk11 {

// The Hair.cpp globals that shape the simulation; defaults are the SDK's start-up values
// (preset 1 applied).
struct HostParams {
  float g_timeStep = 0.1f;
  int g_NumTotalConstraintIterations = 20;
  int g_numCFIterations = 50;
  float g_GravityStrength = 0.5f;
  bool g_addGravity = true;
  bool g_collisions = true;           // false: no implicit reaches the shader (counts 0; a hairref
                                      // switch: the SDK's g_collisions acts on its DX10 path only)
  bool g_applyHForce = true;          // wind: the fluid runs and the shader samples its velocity
  FluidParams fluid;
  bool g_addAngularForces = false;
  float g_angularSpringStiffnessMultiplier = 1.0f;
  float g_AngularSpringStiffness = 0.025f;  // the short-hair spring ramp's top
  float g_blendAxis = 0.1f;
  bool g_useShortHair = false;
  SimulateFixes fixes;                // all off: the shader's own behaviour
  std::string str() const;
};

// D3DXMatrixScaling / RotationX/Y/Z / Translation, float.
Float4x4 d3dxScaling(float sx, float sy, float sz);
Float4x4 d3dxRotationX(float rad);
Float4x4 d3dxRotationY(float rad);
Float4x4 d3dxRotationZ(float rad);
Float4x4 d3dxTranslation(float tx, float ty, float tz);
Float4x4 fromRowMajor(const std::array<float, 16>& v);

// CreateForceVB: g_stiffness. t = the map's red channel at the strand's texcoord, point
// sampled by truncation (x = u W, y = v H, clamped to the last texel), as a float texel
// (byte x (1 / 255), the form of D3DX's own colour conversion; D3DX's texture loader is
// not published) times the multiplier (1, short hair 0.15). A strand of fewer than 15
// vertices (short hair: 10) with t > 0.1 is stiff (1) throughout; otherwise
// localStiff = t + (1 - t) 0.1 (the 0.1 product in double) up to local index 5, a linear
// blend to 0 over indices 5..12, 0 from 13 (short hair: stiff region 5, blend 1..8).
// No map: t = 0 everywhere.
std::vector<float> createForceVB(const HairAsset& asset, const Image8* stiffnessMap, bool shortHair);

// CreateMasterStrandSpringLengthVBs: particleDistanceConstraintLengths[i] = |P[i] - P[i+1]|
// and particleAngularLengthAndStiffness[i] = (|P[i] - P[i+2]|, stiffness) over the whole
// vertex array (across strand ends, as the SDK loops); the entries the SDK leaves
// unwritten or reads past the array for are 0 here (the shader never reads them). The
// spring stiffness is 1 for the long hair; short hair ramps g_AngularSpringStiffness to 0
// over 25%..40% of the strand.
void createSpringLengths(const HairAsset& asset, const HostParams& p, std::vector<float>* linear,
                         std::vector<std::array<float, 2>>* angular);

// LoadMayaHair's initial g_coordinateFrames: x along each segment (from the double
// positions), at the root y and z from a random vector (z = x x r, y = x x z), then
// carried segment to segment by the rotation taking the previous x to this one; zero at
// every strand's tip. rand: MSVC's sequence; the three draws of a vector are made right
// to left, as MSVC evaluates constructor arguments.
std::vector<Vec4f> initialCoordinateFrames(const HairAsset& asset, MsvcRand* rand);

// CreateBuffers' random tables for the interpolated strands, in its order and from the
// same rand() sequence (continuing after LoadMayaHair's frames; the wind's draws continue
// after these). random() = float(rand() / 32768.0); BoxMullerTransform draws u1 then u2
// and returns (t cos(2 pi u2), t sin(2 pi u2)), t = sqrt(-2 log u1), in float.
//   CreateStrandColors           4 draws per entry; g_StrandColors is not read by the
//                                render path (RenderPS colours from the hair texture), so
//                                only the draws are made
//   CreateStrandLengths          g_StrandLengths = random() 0.8 + 0.2
//   CreateDeviantStrandsAndStrandSizes  g_strandDeviations (7-CV B-spline per entry, 4
//                                segments of ceil(L / 4) float-stepped u, L =
//                                g_TessellatedMasterStrandLengthMax entries; sd 1.2 / 0.8 /
//                                the rising 0.12, 4 past the thinning cut and 100 at the
//                                last CV: (numCVs - 1) / numCVs is integer 0), g_StrandSizes
//   CreateCurlDeviations         g_curlDeviations: per guide, 13-CV B-spline, sd 1.5
//   CreateStrandBarycentricCoordinates  g_StrandCoordinates, reflected when c1 + c2 > 1
//   CreateRandomCircularCoordinates     g_StrandCircularCoordinates: entry 0 = (0, 0), then
//                                0.25 x Box-Muller pairs inside the unit disc
//   CreateTangentJitter          g_TangentJitter = (random() - 0.5, random() - 0.5)
struct StrandVariables {
  static constexpr int kCount = 1024;  // g_NumStrandVariables (ID & 1023)
  uint32_t lengthMax = 0;              // g_TessellatedMasterStrandLengthMax: the tables' stride
  std::vector<float> g_StrandLengths;
  std::vector<std::array<float, 2>> g_strandDeviations;  // kCount x lengthMax
  std::vector<float> g_StrandSizes;
  std::vector<std::array<float, 2>> g_curlDeviations;    // strands x lengthMax
  std::vector<std::array<float, 2>> g_StrandCoordinates;
  std::vector<std::array<float, 2>> g_StrandCircularCoordinates;
  std::vector<std::array<float, 2>> g_TangentJitter;
  uint64_t draws = 0;                                    // rand() calls made
};
StrandVariables createStrandVariables(MsvcRand* rand, const HairAsset& asset, bool shortHair, float thinning = 0.5f);

// The g_OriginalVectors buffer (angular forces): the root segment in hair space, later
// segments in the parent vertex's initial frame, 0 at the tip.
std::vector<Vec3f> originalVectors(const HairAsset& asset, const std::vector<Vec4f>& frames);

// One collision implicit as LoadCollisionObstacles keeps it.
struct Implicit {
  enum class Type { kSphere, kCylinder, kSphereNoMove };
  Type type = Type::kSphere;
  Float4x4 InitialTransform;  // S Rx Ry Rz T inverse(InitialTotalTransform)
  bool barycentricObstacle = false;  // tagged 'barycentricObstacle': voxelized for the interpolated strands
};
// From the asset's obstacles (their SDK records; an obstacle without one, such as a scene
// obstacle, contributes its own transform rounded to float). Throws past MAX_IMPLICITS.
std::vector<Implicit> collisionImplicits(const HairAsset& asset);
// ExtractAndSetCollisionImplicitMatrices: total = InitialTransform g_TotalTransform, and
// its float inverse, per type in file order.
CbOnceOnly extractCollisionImplicitMatrices(const std::vector<Implicit>& implicits, const Float4x4& totalTransform);

// The side d of the hair-space grid around the head (GridToWorld = scale(d)
// g_currentHairTransform, WorldToGrid its inverse): (longest strand polyline, in float,
// + the 'head' implicit's largest scale) times 2.
float gridDiameter(const HairAsset& asset);
// g_scalpMaxRadius (the head implicit's largest scale in hair space) and the asset's
// InitialTotalTransform in float (HairToWorldTransform).
float scalpMaxRadius(const HairAsset& asset);
Float4x4 initialTotalTransform(const HairAsset& asset);

// The SDK's simulation of one asset, frame by frame.
class Simulation {
 public:
  Simulation(const HostParams& p, const HairAsset& asset, const Image8* stiffnessMap);

  // One rendered frame: g_TotalTransform = g_TotalTransform increment, the implicits and
  // WorldToGrid from it, the wind fluid's step (when g_applyHForce), the dispatch with
  // RootTransformation = the previous frame's increment (the SDK's roots lag the head by
  // a frame) and g_integrate = 0 for the first four dispatches, then g_RootTransform =
  // increment.
  SimulateDiagnostics frame(const Float4x4& increment);
  // A frame's host bookkeeping without the dispatch or the fluid (the transforms and the
  // frame counter), to resume at a later frame from a seeded state (one-step diffs).
  void skipFrame(const Float4x4& increment);

  // Where the dispatch runs: the CPU pass (updateParticlesSimulate) unless a backend sets
  // its own (gpu/sdk11_vulkan.h runs the shader's twin on a Vulkan device). It gets the
  // frame's constants and the wind texture (null without wind) and updates the buffers.
  using Dispatch = std::function<SimulateDiagnostics(const CbPerFrame&, const CbOnceOnly&, SimulateBuffers&,
                                                     const VelocityTexture3D*)>;
  void setDispatch(Dispatch d) { dispatch_ = std::move(d); }
  // The wind fluid's passes likewise (Fluid::setPasses); no-op without the wind.
  void setFluidPasses(Fluid::Passes p) {
    if (fluid_) fluid_->setPasses(std::move(p));
  }

  const SimulateBuffers& buffers() const { return b_; }
  SimulateBuffers& buffers() { return b_; }
  const Float4x4& totalTransform() const { return g_TotalTransform_; }
  // g_TotalTransform before this frame's increment: OnFrameMove (the LOD and the light box,
  // from g_Center) runs before OnD3D11FrameRender composes the increment.
  const Float4x4& previousTotalTransform() const { return previousTotal_; }
  const CbPerFrame& lastPerFrame() const { return cb_; }
  const Float4x4& gridToWorld() const { return gridWorld_; }  // GridToWorld = scale(d) g_currentHairTransform
  const CbOnceOnly& lastOnceOnly() const { return once_; }
  const StrandVariables& strandVariables() const { return vars_; }
  const std::vector<Implicit>& implicits() const { return implicits_; }
  const Fluid* fluid() const { return fluid_.get(); }
  Fluid* fluid() { return fluid_.get(); }  // a one-step diff seeds its textures
  const FluidStepInfo& lastFluidStep() const { return fluidInfo_; }

 private:
  HostParams p_;
  SimulateBuffers b_;
  std::vector<Implicit> implicits_;
  float gridDiameter_ = 1.0f;
  Float4x4 g_TotalTransform_, g_RootTransform_;
  CbPerFrame cb_;
  CbOnceOnly once_;
  int frame_ = 0;  // StepHairSimulation's static counter: 1 at the first dispatch
  StrandVariables vars_;
  Float4x4 gridWorld_;
  Float4x4 previousTotal_;
  MsvcRand rand_;  // the C library's rand(): the loader's frames, CreateBuffers' tables, then the wind
  std::unique_ptr<Fluid> fluid_;
  FluidStepInfo fluidInfo_;
  Dispatch dispatch_;
};

}  // namespace hairref::sdk11
