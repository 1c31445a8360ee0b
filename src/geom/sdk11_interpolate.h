#pragma once
// The SDK 11 Hair sample's interpolation passes (Hair/Hair.fx), pass for pass, on the
// path the sample runs at start-up: HYBRID (multi-strand "M" strands, then clump "S"
// strands) through the DX11 hardware tessellator (g_useDX11), one isoline patch per wisp
// (M) or guide (S):
//   InterpolateConstHSMultiStrand / InterpolateDSMultiStrand         M strands
//   InterpolateConstHSSingleStrand / InterpolateDSSingleStrand_NORMAL S strands
//   InterpolateDSMultiStrandCollisionsWithGS + InterpolatePSMultiStrandCollisions
//                                                the collision texture the M pass reads
// and the host code that builds their inputs (CreateStrandToClumpIndexMap,
// CreateStrandToBarycentricIndexMap, CreateTessellatedWispVB,
// CreateCollisionDetectionResources). The obstacle texture is DensityGrid.cpp's
// voxelizeObstacles (sim/sdk11_fluid.h has the wind grid; this one is its own).
// Arithmetic: float32, unfused, HLSL left to right (core/sdk11_math.h), lerp(a, b, t) =
// a + t (b - a), texture filtering with exact weights. Determinism: bitwise; parallel
// over patches.
#include <array>
#include <cstdint>
#include <vector>

#include "core/sdk11_math.h"
#include "core/vec.h"
#include "geom/sdk11_tessellate.h"
#include "model/asset.h"
#include "sim/sdk11_host.h"

namespace hairref::sdk11 {

inline constexpr int kHairsPerPatch = 64;            // NHAIRS_PER_PATCH
inline constexpr int kSegmentsPerPatch = 64;         // NSEGMENTS_PER_PATCH
inline constexpr int kMaxInterpolatedPerWisp = 200;  // MAX_INTERPOLATED_HAIR_PER_WISP: the collision texture's width
inline constexpr int kNumMStrandsPerWisp = 45;       // g_NumMStrandsPerWisp
inline constexpr int kNumSStrandsPerWisp = 80;       // g_NumSStrandsPerWisp
inline constexpr float kEpsilon = 0.0001f;           // EPSILON: the width of a cut vertex
inline constexpr int kCollisionBlend = 60;           // the M pass's blend length B

// The static inputs the host builds at load.
struct InterpolationInput {
  std::vector<Vec2f> g_Attributes;                          // t0: each guide's root scalp uv
  std::vector<int32_t> g_SStrandsPerMasterStrandCumulative; // t35: inclusive cumulative S count per guide
  std::vector<std::array<uint32_t, 3>> g_indices;           // each wisp's three guides (the scalp mesh's faces)
  std::vector<int32_t> g_MStrandsPerWispCumulative;         // t35 (sic): inclusive cumulative M count per wisp
  std::vector<std::array<float, 3>> g_MasterStrandRootIndices;  // t12: the guides' first tessellated vertex, as floats
  std::vector<std::array<float, 4>> g_MasterStrandLengths;  // t14: (count - 1) per guide, .w the least of the three
  int g_MaxSStrandsPerControlHair = 0, g_MaxMStrandsPerWisp = 0;
  uint32_t totalS() const { return g_SStrandsPerMasterStrandCumulative.empty() ? 0u : uint32_t(g_SStrandsPerMasterStrandCumulative.back()); }
  uint32_t totalM() const { return g_MStrandsPerWispCumulative.empty() ? 0u : uint32_t(g_MStrandsPerWispCumulative.back()); }
};

// The strand count maps are 256 x 256 raw bytes, texture[y][x] = byte / 255.0 (double,
// stored float), looked up by truncation at (int(v 256), int(u 256)); S: the guide's root
// uv x 80; M: 0.3333f uv0 + 0.3333f uv1 + 0.3333f uv2 (summed from 0) x 45. Throws on a
// map of another size, a uv outside [0, 1) or a wisp naming a missing guide.
InterpolationInput createInterpolationInput(const HairAsset& asset, const TessellationInput& tess, const Image8& clumpMap,
                                            const Image8& densityMap, const std::vector<std::array<uint32_t, 3>>& wisps);

// The effect's per-frame and constant globals the passes read (Hair.fx defaults; the
// host leaves the widths at their fx values and sets the LOD factors per frame:
// g_fNumHairsLOD = min(1, 20 / |eye - g_Center|)^1.2, g_fWidthHairsLOD =
// 1 / clamp(g_fNumHairsLOD, 0.1, 1); both 1 at the start-up camera).
struct InterpolateConstants {
  float g_clumpWidth = 1.0f, g_topWidth = 0.7f, g_bottomWidth = 0.05f;
  float g_thinning = 0.5f, g_lt = 0.7f, g_lv = 0.05f;
  float g_fNumHairsLOD = 1.0f, g_fWidthHairsLOD = 1.0f;
  bool doCurlyHair = false;   // g_bCurlyHair
  float g_maxLengthToRoot = 1.0f;  // the longest guide (TessellationInput::g_maxHairLength)
  float g_densityThreshold = 10.4f;
  Float4x4 WorldToGrid;       // the obstacle grid's (the simulation's cbPerFrame WorldToGrid)
};

// HairGrid::voxelizeObstacles' Texture_Voxelized_Obstacles: 32 slices of 32 x 32 R16F.
struct ObstacleTexture {
  static constexpr int kSize = 32;
  std::vector<float> texels;  // [(slice * 32 + row) * 32 + column]
  // SampleLevel(samLinearClamp, (x, y, slice), 0) of a Texture2DArray: bilinear in x, y
  // (clamp), the slice rounded to the nearest and clamped.
  float sample(float x, float y, float slice) const;
};
// A texel (i, j, k) holds g_densityThreshold 2 + 0.0001 rounded to half (20.796875) when
// its grid point ((i + 0.5) / 32 - 0.5, 0.5 - (j + 0.5) / 32, k / 32 - 0.5), taken to
// world by GridToWorld, is inside an implicit tagged 'barycentricObstacle'
// (evaluateVertexInsideImplicits): a sphere (the first 9) when length(1.2 local) < 1
// (radius 1 / 1.2), a cylinder (the first 3) when |y| < 0.5 and length(xz) < 1, the first
// no-move sphere when length(local) < 1; otherwise 0.
ObstacleTexture voxelizeObstacles(const CbOnceOnly& cb, const std::vector<Implicit>& implicits, const Float4x4& gridToWorld,
                                  float densityThreshold);

// g_CollisionsTexture: R32F, 200 x wisps, cleared to 1000 and min-blended: per wisp
// (row) and group of 10 strands (column iHair / 10) the least vertex index found inside
// an obstacle. Indexed [wisp * 200 + column] (texture row = wisps - 1 - wisp).
struct CollisionsTexture {
  int wisps = 0;
  std::vector<float> texels;
  float at(int wisp, int column) const { return texels[size_t(wisp) * kMaxInterpolatedPerWisp + size_t(column)]; }
};

// One domain-shader output (the fields InterpolateGS and RenderPS read).
struct InterpolatedVertex {
  Vec3f Position;
  float width;
  Vec3f Tangent;        // normalized
  float tex;            // length along the strand: l totalLength / g_maxLengthToRoot
  Vec2f scalpTexcoords;
  int32_t ID;           // InstanceID: the strand's index among its kind (M or S)
};

// The DS outputs of one frame in draw order (M patches, then S), each drawn isoline
// one strand; the vertex passes of one patch (g_iSubHairFirstVert 0, 64) are joined.
// Layout of the dump buffers: packed, strand after strand (the DX11 path streams
// nothing out; the stream-out path's record fields are kept:
// g_InterpolatedPositionAndWidth = (P, width), g_InterpolatedIdAlphaTex = (asfloat(ID),
// 1, tex, scalp u), g_InterpolatedTangent = (T, scalp v)).
struct InterpolatedHair {
  std::vector<uint32_t> offsets;  // first vertex of each drawn strand, plus the total
  std::vector<uint8_t> multi;     // per strand: 1 M, 0 S
  std::vector<uint32_t> guide;    // per strand: S its guide, M the wisp guide its coordinates are closest to
  std::vector<InterpolatedVertex> vertices;
  uint32_t mStrands = 0, sStrands = 0;
  uint32_t extraDraws = 0;        // strands drawn by the hull shaders' max(count, 1) for empty patches
  uint32_t strandCount() const { return uint32_t(offsets.size() - 1); }
};

// The hull shaders' isoline factor of a patch, max(min(64, count - first) LOD, 1), and
// its isoline count, rounded up as the integer partitioning does.
float isolineFactor(int32_t remaining, float lod);
int isolineCount(int32_t remaining, float lod);

// InterpolateDSSingleStrand_NORMAL for S strand ID of guide `guide` at vertexID.
InterpolatedVertex interpolateDSSingleStrand(const InterpolateConstants& k, const TessellationInput& tin,
                                             const TessellatedBuffers& t, const StrandVariables& sv,
                                             const InterpolationInput& in, const Image8* densityThicknessMapClump,
                                             uint32_t guide, int32_t ID, uint32_t vertexID);
// InterpolateDSMultiStrand for M strand ID (iHair within wisp iWisp) at vertexID, with
// the collision texture's first colliding vertex c for its group.
InterpolatedVertex interpolateDSMultiStrand(const InterpolateConstants& k, const TessellatedBuffers& t,
                                            const StrandVariables& sv, const InterpolationInput& in,
                                            const TessellationInput& tin, const Image8* densityThicknessMapBarycentric,
                                            uint32_t iWisp, int32_t ID, uint32_t vertexID, float c);
// The multi-strand point before the collision blend (baryP) and the closest guide.
Vec3f barycentricPosition(const TessellatedBuffers& t, const StrandVariables& sv, const InterpolationInput& in,
                          uint32_t iWisp, int32_t ID, uint32_t vertexID);
int findClosestIndex(float x, float y, float z);

// INSTANCED_INTERPOLATED_COLLISION: every M strand's vertices 0 .. lengths.w - 2 tested
// against the obstacle texture (> g_densityThreshold 1.8), min-blended per group.
CollisionsTexture renderCollisions(const InterpolateConstants& k, const TessellationInput& tin, const TessellatedBuffers& t,
                                   const StrandVariables& sv, const InterpolationInput& in, const ObstacleTexture& obstacles);
// A strand's column in the collision texture: int(frac(iHair / 1000.f) 100), iHair / 10.
int collisionColumn(int iHair);

// One patch's isolines in renderHairWithTessellation's order: M wisps for
// iFirstPatchHair = 0, 64, ... below g_MaxMStrandsPerWisp, then S guides likewise below
// g_MaxSStrandsPerControlHair. A patch with nothing left still draws max(., 1) = 1 strand
// (its ID the next patch's first): `extra` marks those.
struct PatchDraw {
  bool multi;
  uint32_t patch;     // wisp or guide
  int32_t firstID;    // nHairsBefore
  int hairs;          // isolines: ceil(edges), as the integer partitioning rounds
  uint32_t vertices;  // per isoline: M lengths.w, S MasterStrandLength - 1
  bool extra;
  float edges = 1;    // Edges[0], the hull shader's (fractional under LOD) isoline factor
  // The domain shader's hair index of isoline h: int((h / hairs) Edges[0] + 0.5), which
  // repeats and skips indices when the LOD factor makes Edges[0] fractional.
  int hairIndex(int h) const { return int((float(h) / float(hairs)) * edges + 0.5f); }
};
std::vector<PatchDraw> planDraws(const InterpolationInput& in, const TessellationInput& tin, float numHairsLOD);

// One drawn strand of the frame (an isoline of a patch), as the domain shader sees it.
struct StrandDraw {
  bool multi;
  uint32_t patch;     // wisp (M) or guide (S)
  int32_t ID;         // InstanceID: firstID + the isoline's hair index
  int column;         // its collision-texture column (M)
  uint32_t vertices;  // isoline vertices
};
// The host's half of the draws (the hull shaders' counts and the tessellator's isolines):
// every drawn strand in draw order, and out's offsets, kinds and guides (its vertices
// sized, not filled).
std::vector<StrandDraw> layoutInterpolatedHair(const InterpolateConstants& k, const TessellationInput& tin,
                                               const StrandVariables& sv, const InterpolationInput& in, InterpolatedHair* out);

// The frame's M then S draws.
void renderInterpolatedHair(const InterpolateConstants& k, const TessellationInput& tin, const TessellatedBuffers& t,
                            const StrandVariables& sv, const InterpolationInput& in, const CollisionsTexture& collisions,
                            const Image8* densityThicknessMapClump, const Image8* densityThicknessMapBarycentric,
                            InterpolatedHair* out);

// samLinear (wrap, bilinear, exact weights, level 0) of an 8-bit texture at uv, as
// SampleLevel(samLinear, uv, 0); a one-channel map reads (r, r, r, 1); null: white.
Vec4f sampleLinearWrap(const Image8* img, Vec2f uv);

}  // namespace hairref::sdk11
