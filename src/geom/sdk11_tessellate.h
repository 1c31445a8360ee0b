#pragma once
// The SDK 11 Hair sample's tessellation passes (Hair/Hair.fx), pass for pass, and the
// LoadHairFile.cpp / Hair.cpp host code that builds their static inputs. What the
// `sdk11` profile runs after UpdateParticlesSimulate, in the frame's order:
//   TessellateGSBSplineSB        positions and (unnormalized) tangents, pass TessellateSB
//   TessellateVSBSplineSBCFs     coordinate frames from the simulated frames, pass
//                                TessellateCoordinateFramesSB
//   TessellateVSBSplineLengths   fractional lengths to the root, pass TessellateLengths
// The uniform cubic B-spline: basis = mul(float4(u^3, u^2, u, 1), basisMatrix) with the
// matrix [-1 3 -3 1; 3 -6 3 0; -3 0 3 0; 1 4 1 0] / 6, u in {0, 0.5, 1} (2 segments per
// control segment plus an end vertex), the first and last control points repeated.
// Arithmetic: float32, unfused, core/sdk11_math.h's orders; sums `acc += b * C` left to
// right from 0 as the shaders write them. Buffers carry the SDK's names and layouts
// (docs/sdk11.md). Determinism: bitwise; parallel over tessellated vertices.
#include <array>
#include <cstdint>
#include <vector>

#include "core/sdk11_math.h"
#include "core/vec.h"
#include "model/asset.h"

namespace hairref::sdk11 {

inline constexpr int kNumTessellationSegments = 2;  // NUM_TESSELLATION_SEGMENTS (Hair.h)

// HairAdjacencyVertex: one point of the tessellation draw (8 bytes).
struct HairAdjacencyVertex {
  uint32_t controlVertexIndex;
  float u;  // -2, -1.5 at a strand's first segment; 2, 2.5, 3 at its last; 0, 0.5 between
};

// The static inputs the host builds once at load.
struct TessellationInput {
  std::vector<HairAdjacencyVertex> g_TessellatedMasterStrandVBInitial;  // CreateMasterStrandTesselatedInputVB
  std::vector<int32_t> g_tessellatedMasterStrandRootIndex;  // t17: cumulative END of each strand's tessellated vertices
  std::vector<float> g_LengthsToRoots;  // t21: per control vertex, running length / strand length (root 0, tip 1)
  std::vector<float> g_Lengths;         // t26: per strand, its length (hair units)
  uint32_t g_TessellatedMasterStrandLengthMax = 0;  // the most tessellated vertices of a strand (2n - 1)
  float g_maxHairLength = 0;            // g_maxLengthToRoot: the longest strand
  uint32_t vertexCount() const { return uint32_t(g_TessellatedMasterStrandVBInitial.size()); }
  // First tessellated vertex of strand s and its count.
  uint32_t first(uint32_t s) const { return s == 0 ? 0u : uint32_t(g_tessellatedMasterStrandRootIndex[s - 1]); }
  uint32_t count(uint32_t s) const { return uint32_t(g_tessellatedMasterStrandRootIndex[s]) - first(s); }
};

// LoadHairFile.cpp's tessellated offsets, CreateMasterStrandTesselatedInputVB and
// CreateMasterStrandSpringLengthVBs' lengths to root (float running sum of sqrtf of the
// control-vertex differences, then divided by the total). Throws on a strand of fewer
// than 3 control vertices (the SDK's first segment would read the next strand).
TessellationInput createTessellationInput(const HairAsset& asset);

// The pass outputs, N = input.vertexCount() float4 each (frames: 3 per vertex, x y z).
struct TessellatedBuffers {
  std::vector<Vec4f> g_TessellatedMasterStrand;      // t9: xyz, w = the B-spline blend of the pin flags starting from C0.w
  std::vector<Vec4f> g_TessellatedTangents;          // t22: derivative (not normalized), w = 0
  std::vector<Vec4f> g_tessellatedCoordinateFrames;  // t19: x (chord to the next tessellated vertex), y, z; w = 0
  std::vector<float> g_TessellatedLengthsToRoots;    // t20: blended fractional length to the root
};

// The four basis weights at u (the row vector times the basis matrix).
std::array<float, 4> bsplineBasis(float u);
// The control-point window of a draw point: the first of the four control vertices and u
// decoded into [0, 1] (u < 0: +2, u > 1: -2); *repeat is -1 at the first segment (C0 = C1),
// +1 at the last (C3 = C2), 0 between.
struct ControlWindow {
  uint32_t first;
  float u;
  int repeat;
};
ControlWindow controlWindow(const HairAdjacencyVertex& v);

// TessellateGSBSplineSB: position and tangent of every tessellated vertex from the
// simulated control vertices g_MasterStrandSB (particlePositions).
void tessellateGSBSplineSB(const TessellationInput& in, const std::vector<Vec4f>& g_MasterStrandSB, TessellatedBuffers* out);
// TessellateVSBSplineSBCFs: frames from g_coordinateFramesSB (3 float4 per control
// vertex; only y and z are read), x from the tessellated positions written by the pass
// above (at a strand's last vertex the chord reaches the next strand's root, and the last
// vertex of the buffer reads 0, as Buffer.Load out of range does), Gram-Schmidt.
void tessellateVSBSplineSBCFs(const TessellationInput& in, const std::vector<Vec4f>& g_coordinateFramesSB, TessellatedBuffers* out);
// TessellateVSBSplineLengths: the basis over g_LengthsToRoots.
void tessellateVSBSplineLengths(const TessellationInput& in, TessellatedBuffers* out);

// GramSchmidtOrthoNormalize(x, inout y, inout z): y -= dot(x, y) x, normalize;
// z = (z - dot(x, z) x) - dot(y, z) y with the new y, normalize. x is not renormalized.
void gramSchmidtOrthoNormalize(const Vec3f& x, Vec3f& y, Vec3f& z);

}  // namespace hairref::sdk11
