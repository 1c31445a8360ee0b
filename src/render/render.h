#pragma once
// Rendering (PIPELINE.md section 4):
//   expandRibbons   two vertices per strand vertex, P -/+ (w/2) normalize(T x (eye - P)),
//                   two triangles per segment (the GPU's camera-facing strips)
//   renderFrame     Embree-traced triangles (robust build, pinned ISA), D3D11 standard
//                   sample positions per pixel, each sample shaded (supersampling at the
//                   MSAA positions, not D3D11 MSAA: the sdk11 frame, render/sdk11_render.h,
//                   shades once per pixel), Kajiya-Kay with two shifted highlights,
//                   shadows, box resolve (opaque hair)
// Kajiya-Kay (Kajiya and Kay 1989): diffuse = sin(T, L) = sqrt(1 - (T.L)^2);
// specular = ((T.L)(T.E) + sin(T, L) sin(T, E))^p, in the form PIPELINE.md gives.
// Highlights (Scheuermann 2004): the tangent shifted by s1 = primaryShift + 0.3 jitter.x +
// 0.1 (noise - 0.5) (primary) and s2 = -0.3 + 0.4 jitter.y (secondary), T' = normalize(T
// + s n) with n the ribbon normal facing the eye. The jitter here is uniform in [0, 1), so
// s2 lies in [-0.3, 0.1); the SDK's jitter is in [-0.5, 0.5) (render/sdk11_render.h has
// the SDK's RenderPS).
// Shadows: a light-space depth map of light-facing ribbons with k x k PCF, binary or
// weighted (1 - exp(-sigma d), d = shaded depth - occluder depth), per pixel or per strand
// vertex interpolated along the strand (the GPU); opacity shadow maps (N uniform slices,
// the crossing count interpolated in depth) and deep opacity maps (layers starting at
// each texel's first depth); and the ground truth: transmittance
// along the shadow ray through every strand, prod (1 - opacity) over the crossings (hits
// of one strand closer than 2w along the ray count once; Embree hits collected by a filter
// function).
// Determinism: bitwise on one machine and ISA; parallel over image rows.
#include <array>
#include <memory>
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"
#include "model/asset.h"

namespace hairref {

struct Camera {
  Vec3d eye{0, 2, -22}, target{0, 0, 0}, up{0, 1, 0};
  double fovYDeg = 40;
};

struct Light {
  Vec3d direction{-0.5, 0.8, -0.6};  // toward the light, hair space
  Vec3d color{1, 1, 1};
};

struct ShadingParams {
  Vec3d hairColor{0.36, 0.22, 0.12};
  double ka = 0.15, kd = 0.7, ks = 0.25, specPower = 30;  // the SDK's presets' primary powers are 6/30/60
  double ks2 = 0.0, specPower2 = 8.0;                      // secondary highlight (0: off)
  double primaryShift = 0.0, secondaryShift = -0.3;        // SDK 11: 0.3 jitter.x + 0.1 (noise - 1/2); -0.3 + 0.4 jitter.y
  double primaryJitter = 0.3, secondaryJitter = 0.4, noiseAmount = 0.1;
  const Image8* hairTexture = nullptr;                     // colour at the root uv (hairbase.dds)
  const std::vector<Vec2f>* rootUv = nullptr;              // per guide, for the texture
  Vec3d meshColor{0.75, 0.62, 0.55};
  Vec3d background{0.06, 0.06, 0.08};
};

enum class ShadowMethod { kNone, kPcf, kOsm, kDom, kTransmittance };
struct ShadowParams {
  ShadowMethod method = ShadowMethod::kNone;
  int mapSize = 1024;          // SDK 11: 1024^2
  int pcfTaps = 36;            // k x k taps, k = round(sqrt(taps)): 1, 4, 9, 16, 25, 36
  bool weighted = true;        // 1 - exp(-sigma d) instead of a binary test
  double sigma = 8.0;          // SDK 11
  double bias = 1e-3;          // depth bias (hair units)
  bool perVertex = false;      // evaluate at strand vertices, interpolate along the strand (GPU)
  double opacity = 0.3;        // per-strand opacity (transmittance truth, OSM, DOM)
  int osmSlices = 16;          // opacity shadow maps (Kim and Neumann 2001): uniform slices over the hair's depth range
  int domLayers = 3;           // deep opacity maps (Yuksel and Keyser 2008): layers after the first depth (SDK 11: 3)
  double domSpacing = 0.5;     // uniform layer spacing (hair units; the SDK's unreachable DOM code spaces 3, 6, 9)
  double rayOffset = 1e-4;     // shadow-ray origin offset along the light (rule N3), hair units
  // OSM / DOM at a hair point: remove the shaded strand's own crossing from the interpolated
  // count (the fraction of it the interpolation includes), as the transmittance truth skips
  // it; off: the maps' usual self-shadowing.
  bool excludeSelf = false;
  std::string str() const;
};

enum class Transparency { kOpaque, kExact, kPeel, kAlphaToCoverage };
enum class HairGeometry { kRibbons, kCurves };

struct RenderParams {
  int width = 640, height = 480;
  int samples = 4;                  // D3D11 standard pattern: 1, 2, 4, 8 or 16
  int ssaa = 1;                     // supersampling factor per axis (the talk: 2x SSAA with 8x MSAA)
  HairGeometry hairGeometry = HairGeometry::kRibbons;  // curves: Embree flat Catmull-Rom (smooth reference)
  // Hair transparency: opaque (nearest hit), exact (every hit composited in depth order:
  // the ground truth), peel (the first `peelLayers` layers), or alpha-to-coverage (each
  // sample covered by a strand with probability alpha, nearest covering strand wins).
  Transparency transparency = Transparency::kOpaque;
  double hairAlpha = 1.0;
  int peelLayers = 4;
  Camera camera;
  Light light;
  ShadingParams shading;
  ShadowParams shadow;
  bool drawObstacles = true;        // render implicits as tessellated ellipsoids/cylinders
  std::string embreeIsa = "sse4.2"; // pinned for reference output (TOOLCHAIN.md)
  std::string str() const;
};

// D3D11 standard sample positions, offsets from the pixel centre in 1/16 pixel (x, y down).
const std::vector<std::array<int, 2>>& standardSamplePattern(int count);  // empty if unsupported

struct Ribbons {
  std::vector<Vec4f> vertices;                  // g_RibbonVertices: 2 per strand vertex, w = 0
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<uint32_t> segmentVertex;          // per segment (= triangle / 2): its first strand vertex
  uint64_t degenerate = 0;                      // tangent parallel to the eye vector (rule N6)
};

void expandRibbons(const std::vector<Vec4f>& posWidth, const std::vector<Vec4f>& tangent,
                   const std::vector<uint32_t>& offsets, const Vec3d& eye, Ribbons* out);
inline Ribbons expandRibbons(const std::vector<Vec4f>& posWidth, const std::vector<Vec4f>& tangent,
                             const std::vector<uint32_t>& offsets, const Vec3d& eye) {
  Ribbons r;
  expandRibbons(posWidth, tangent, offsets, eye, &r);
  return r;
}

struct KajiyaKay { double diffuse, specular; };

// One shaded fragment along a ray; key orders fragments at equal depth (strand id).
struct ShadedFragment {
  float t;
  uint32_t key;
  Vec3d color;
  double alpha;
};
// Front-to-back "over" compositing of the first maxLayers fragments in (t, key) order;
// the same result for any input order (frags is sorted in place: the renderer reuses it).
// Returns the colour; *coverage = accumulated alpha.
Vec3d compositeFragments(std::vector<ShadedFragment>& frags, int maxLayers, const Vec3d& background, double* coverage);
KajiyaKay kajiyaKay(const Vec3d& T, const Vec3d& L, const Vec3d& E, double specPower);

struct ImageF {
  int width = 0, height = 0;
  std::vector<float> rgb;       // linear, 3 per pixel, row-major from the top
  std::vector<float> depth;     // distance to the nearest hit over the pixel's samples (inf: none)
  std::vector<float> coverage;  // fraction of samples that hit hair
  std::vector<float> shadow;    // mean light visibility of the pixel's hair samples (1 unshadowed)
  // The light-space maps the frame used (empty when shadows are off or ray traced).
  int shadowMapSize = 0, opacityLevels = 0;
  std::vector<float> shadowMapDepth;  // g_ShadowMap: nearest occluder depth per texel (inf none)
  std::vector<float> opacityCounts;   // g_OpacityMaps: crossings before each level boundary, per texel
};

struct RenderDiagnostics {
  uint64_t rays = 0, hairHits = 0, meshHits = 0;
  std::string embreeConfig;
  // Wall time of the camera scene's BVH build and of the pixel loop (primary rays, their
  // shading and shadows), for the benchmarks; not part of any output.
  double bvhSeconds = 0, pixelSeconds = 0;
};

// Triangle meshes for obstacles (unit sphere / cylinder under their transforms).
TriMesh obstacleMesh(const Obstacle& o, int slices = 32, int stacks = 16);

// strandPosWidth / strandOffsets: the interpolated strands (for light-facing ribbons and
// per-vertex shadows); may be empty when shadows are off.
ImageF renderFrame(const RenderParams& p, const Ribbons& ribbons, const std::vector<Vec4f>& strandTangents,
                   const std::vector<Vec4f>& strandAttr, const std::vector<TriMesh>& meshes, RenderDiagnostics* d,
                   const std::vector<Vec4f>* strandPosWidth = nullptr, const std::vector<uint32_t>* strandOffsets = nullptr);

// What a directional light sees: light-facing ribbons of the strands plus the meshes, a
// depth map for PCF, and transmittance rays (the truth). Owns its Embree scene.
class LightView {
 public:
  LightView(const ShadowParams& sp, const Vec3d& towardLight, const std::vector<Vec4f>& posWidth,
            const std::vector<Vec4f>& tangent, const std::vector<Vec4f>& attr, const std::vector<uint32_t>& offsets,
            const std::vector<TriMesh>& meshes, const std::string& embreeIsa, bool buildDepthMap);
  ~LightView();
  LightView(const LightView&) = delete;
  LightView& operator=(const LightView&) = delete;
  // prod (1 - opacity) over the strand crossings toward the light (0 behind a
  // mesh); the shaded strand's own crossing near p is skipped.
  double transmittance(const Vec3d& p, uint32_t selfStrand, double selfWidth) const;
  // PCF visibility (depth map) or transmittance, by the params' method.
  double visibility(const Vec3d& p, uint32_t selfStrand, double selfWidth) const;
  const struct ShadowMap& shadowMap() const;
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Light-space frame of a directional light over a bounding sphere, and PCF lookups.
struct ShadowMap {
  int size = 0;
  Vec3d origin, du, dv, dir;   // texel (i, j) centre = origin + (i + 0.5) du + (j + 0.5) dv; rays along dir
  std::vector<float> depth;    // distance along dir to the nearest occluder (inf: none)
  // Opacity maps: per texel `levels` crossing counts at depths `levelDepth` (OSM: shared
  // slice depths; DOM: per texel, the first depth plus layer spacings); meshDepth cuts.
  int levels = 0;
  std::vector<float> sliceDepth;  // OSM: levels + 1 boundaries (shared)
  std::vector<float> firstDepth;  // DOM: per texel start depth (inf: empty)
  std::vector<float> counts;      // size * size * (levels + 1): crossings before each boundary
  std::vector<float> meshDepth;   // per texel depth of the first mesh (opaque), inf: none
  // Light visibility in [0, 1] at a point (1 = lit).
  double visibility(const Vec3d& p, const ShadowParams& sp) const;
  double opacityVisibility(const Vec3d& p, const ShadowParams& sp, bool hairPoint = false) const;
};

}  // namespace hairref
