#pragma once
// The SDK 11 guide-hair simulation, pass for pass: the compute shader
// UpdateParticlesSimulate (Hair/HairSimulateCS.hlsl, one thread group per guide strand)
// and the Hair.cpp host code that builds its buffers and constant buffers. This is what
// the `sdk11` profile runs; the generic solvers of sim.h are the `talk`/custom profiles
// and the truth modes.
//
// Arithmetic: IEEE binary32, unfused (rule N2), in the shader's operation order:
// mul, dot, length and normalize as core/sdk11_math.h gives them; a / b correctly
// rounded; asin, sin, cos the C library's (rule N7).
// Buffers carry the shader's names and layouts (docs/sdk11.md has the table).
// Determinism: bitwise; strands (thread groups) are independent and run in parallel.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/sdk11_math.h"
#include "core/vec.h"

namespace hairref::sdk11 {

inline constexpr int kMaxImplicits = 10;  // MAX_IMPLICITS
inline constexpr int kBlockSize = 64;     // BLOCK_SIZE: the longest strand a group holds

// cbPerFrame (register b0): the host's per-dispatch constants.
struct CbPerFrame {
  Float4x4 additionalTransformation, RootTransformation, currentHairTransformation, WorldToGrid;
  int g_bApplyHorizontalForce = 1;
  int g_bAddGravity = 1;
  int g_numConstraintIterations = 20;
  int g_numCFIterations = 50;
  float g_angularStiffness = 1.0f;  // g_angularSpringStiffnessMultiplier
  float g_gravityStrength = 0.5f;
  float TimeStep = 0.1f;
  int g_integrate = 1;
  int g_bApplyAdditionalTransform = 0;
  int g_restoreToDefault = 0;
  float g_blendAxis = 0.1f;
  int g_addAngularForces = 0;
};

// cbOnceOnly (register b1): the collision implicits. Despite the name the host rewrites
// it every frame, with the implicits under the current head pose.
struct CbOnceOnly {
  int g_NumSphereImplicits = 0;
  int g_NumCylinderImplicits = 0;
  int g_NumSphereNoMoveImplicits = 0;
  std::array<Float4x4, kMaxImplicits> CollisionSphereTransformations{}, CollisionSphereInverseTransformations{};
  std::array<Float4x4, kMaxImplicits> CollisionCylinderTransformations{}, CollisionCylinderInverseTransformations{};
  std::array<Float4x4, kMaxImplicits> SphereNoMoveImplicitInverseTransform{};
};

// g_FluidVelocityTexture (t4): a 3D texture sampled through the host's sampler
// (MIN_MAG_LINEAR_MIP_POINT, clamp; the texture has one mip). Texel (x, y, z) at texels[(z * height + y) * width + x].
struct VelocityTexture3D {
  int width = 0, height = 0, depth = 0;
  std::vector<Vec4f> texels;
  // SampleLevel(samLinearClamp, uvw, 0): texel space t = uvw * size - 0.5, clamped to the
  // edge texels, trilinear. fractionBits > 0 quantizes the weights to that many bits, as
  // D3D11 hardware filters (8 on the NVIDIA GPUs the SDK targets); 0 keeps them exact.
  Vec4f sampleLinearClamp(const Vec3f& uvw, int fractionBits) const;
};

// The shader's resources, SDK names and layouts. Vertex v of strand s is at
// g_SimulationStrandOffsets[s - 1] (0 for s = 0) + local index.
struct SimulateBuffers {
  std::vector<Vec4f> particlePositions;                 // u0: xyz, w < 0 pinned
  std::vector<Vec4f> previousParticlePositions;         // u1: the positions at the step's start
  std::vector<Vec4f> g_coordinateFrames;                // u2: 3 float4 per vertex (x, y, z axes); zero at the tip
  std::vector<int32_t> g_SimulationStrandOffsets;       // t0: end (one past the last vertex) of each strand
  std::vector<float> particleDistanceConstraintLengths; // t1: rest length of (i, i+1)
  std::vector<float> g_stiffness;                       // t2: per-vertex stiffness (force.w)
  std::vector<Vec4f> g_OriginalMasterStrand;            // t3: rest pose, hair space
  std::vector<std::array<float, 2>> particleAngularLengthAndStiffness;  // t5: (rest |p[i+2]-p[i]|, spring stiffness)
  std::vector<Vec3f> g_OriginalVectors;                 // t6: rest segment in the parent frame (angular forces)
  uint32_t strandCount() const { return uint32_t(g_SimulationStrandOffsets.size()); }
};

// Where hairref departs from the shader on purpose, off in the sdk11 profile (the
// shader's behaviour); each is a separate option so a scene can ask for the fix.
struct SimulateFixes {
  bool sphereCentre = false;  // a vertex at a sphere's centre: the shader divides 0/0 (NaN); fixed: push along +y
  bool cylinderAxis = false;  // a vertex on a cylinder's axis: normalize(0) (NaN); fixed: the axial exit
  bool frameAngle = false;    // frames: asin(|x0 x x1|) is wrong above 90 degrees; fixed: atan2(|cross|, dot)
  int filterFractionBits = 0; // wind texture weights quantized to this many bits (0 exact, 8 D3D11 hardware)
};

// Counts of what the dispatch met (rule N6), summed over strands in strand order.
struct SimulateDiagnostics {
  uint64_t nonFinite = 0;      // vertices that left the dispatch NaN or Inf (the shader does not contain them)
  uint64_t sphereCentres = 0;  // SphereConstraint calls at len == 0
  uint64_t cylinderAxes = 0;   // CylinderConstraint calls on the axis
};

// ---- the shader's functions, one each (exposed for the per-rule tests)
bool isFree(const Vec4f& particle);
// DistanceConstraint(particle0, particle1, targetDistance, stiffness).
void distanceConstraint(Vec4f& particle0, Vec4f& particle1, float targetDistance, float stiffness = 1.0f);
Vec3f sphereConstraint(const Vec4f& position, const CbOnceOnly& cb, int i, const SimulateFixes& fix, uint64_t* centres);
Vec3f cylinderConstraint(const Vec4f& position, const CbOnceOnly& cb, int i, const SimulateFixes& fix, uint64_t* axes);
// A speed-up that never changes a bit: a bounding ball per implicit (hair space, double,
// with a margin far above float rounding), outside which the shader's push is exactly 0.
// A culled implicit still adds +0 to the point, as the shader does (so -0 becomes +0).
struct ImplicitCull {
  std::array<std::array<double, 4>, kMaxImplicits> sphere{}, cylinder{};  // centre xyz, radius^2
  static ImplicitCull of(const CbOnceOnly& cb);
};
// Whether p lies outside one implicit's ball (then its push, or its voxel claim, is none).
bool cullOutside(const std::array<double, 4>& ball, const Vec4f& p);
// Spheres first, then cylinders, each pushing the point in turn.
void addObstacleCollisionResponse(Vec4f& position, const CbOnceOnly& cb, const SimulateFixes& fix, SimulateDiagnostics* d,
                                  const ImplicitCull* cull = nullptr);
bool isInsideSphere(const Vec3f& position, const Float4x4& inverseTransform);
// addForcesAndIntegrate(position, oldPosition, force, vertexID); force.w = g_stiffness.
Vec4f addForcesAndIntegrate(Vec4f position, Vec4f oldPosition, Vec4f force, uint32_t vertexID, const CbPerFrame& cb,
                            const CbOnceOnly& once, const SimulateBuffers& b, const VelocityTexture3D* wind,
                            const SimulateFixes& fix, SimulateDiagnostics* d, const ImplicitCull* cull = nullptr);
struct CoordinateFrame4 {
  Vec4f xAxis, yAxis, zAxis;
};
// rotateVector(axis, theta, prevVec, newVec): the shader recomputes cos and sin of theta.
Float4x4 rotationMatrix(const Vec3f& rotationAxis, float theta);
Vec3f rotateVector(const Vec3f& rotationAxis, float theta, const Vec3f& prevVec);
CoordinateFrame4 updateCoordinateFrame(const CoordinateFrame4& cf, const Vec4f& vertex1, const Vec4f& vertex2,
                                       float blendAxis, const SimulateFixes& fix);
CoordinateFrame4 propagateCoordinateFrame(const CoordinateFrame4& cf, const CoordinateFrame4& prevCF,
                                          const SimulateFixes& fix);

// One dispatch of UpdateParticlesSimulate over every strand (one thread group each):
// frames updated from the step's start positions and propagated root to tip, forces and
// Verlet integration (previousParticlePositions := the start positions, every vertex),
// then g_numConstraintIterations x {even distance, odd distance, springs 1, springs 2,
// collisions}. wind may be null when g_bApplyHorizontalForce is 0. Throws on a strand
// longer than BLOCK_SIZE (the shader would overrun its group).
SimulateDiagnostics updateParticlesSimulate(const CbPerFrame& cb, const CbOnceOnly& once, SimulateBuffers& b,
                                            const VelocityTexture3D* wind, const SimulateFixes& fix = {});

// Throws when a strand is longer than BLOCK_SIZE (`who` names the caller in the message).
void checkStrandsFitGroups(const SimulateBuffers& b, const char* who);

// The spring pairs (i, i + 2) one strand of n vertices gets, in the order the two batches
// apply them (threads t < halfAng1 at id = 4 floor(t / 2) + t mod 2, then id + 2 for t < halfAng2).
std::vector<std::pair<int, int>> springPairs(int n);

}  // namespace hairref::sdk11
