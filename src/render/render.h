#pragma once
// Rendering (PIPELINE.md section 4), skeleton forms:
//   expandRibbons   two vertices per strand vertex, P -/+ (w/2) normalize(T x (eye - P)),
//                   two triangles per segment (the GPU's camera-facing strips)
//   renderFrame     Embree-traced triangles (robust build, pinned ISA), D3D11 standard
//                   sample pattern per pixel, Kajiya-Kay shading, box resolve (opaque hair)
// Kajiya-Kay (Kajiya and Kay 1989): diffuse = sin(T, L) = sqrt(1 - (T.L)^2);
// specular = ((T.L)(T.E) + sin(T, L) sin(T, E))^p, in the form PIPELINE.md gives.
// Determinism: bitwise on one machine and ISA; parallel over image rows.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"
#include "io/asset.h"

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
  double ka = 0.15, kd = 0.7, ks = 0.25, specPower = 30;  // SDK 11 presets: power 6/30/60
  Vec3d meshColor{0.75, 0.62, 0.55};
  Vec3d background{0.06, 0.06, 0.08};
};

struct RenderParams {
  int width = 640, height = 480;
  int samples = 4;                  // D3D11 standard pattern: 1, 2, 4, 8 or 16
  Camera camera;
  Light light;
  ShadingParams shading;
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
KajiyaKay kajiyaKay(const Vec3d& T, const Vec3d& L, const Vec3d& E, double specPower);

struct ImageF {
  int width = 0, height = 0;
  std::vector<float> rgb;       // linear, 3 per pixel, row-major from the top
  std::vector<float> depth;     // distance to the nearest hit of the centre-most sample (inf: none)
  std::vector<float> coverage;  // fraction of samples that hit hair
};

struct RenderDiagnostics {
  uint64_t rays = 0, hairHits = 0, meshHits = 0;
  std::string embreeConfig;
};

// Triangle meshes for obstacles (unit sphere / cylinder under their transforms).
TriMesh obstacleMesh(const Obstacle& o, int slices = 32, int stacks = 16);

ImageF renderFrame(const RenderParams& p, const Ribbons& ribbons, const std::vector<Vec4f>& strandTangents,
                   const std::vector<Vec4f>& strandAttr, const std::vector<TriMesh>& meshes, RenderDiagnostics* d);

}  // namespace hairref
