#include "geom/sdk11_interpolate.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"
#include "sim/sdk11_fluid.h"

namespace hairref::sdk11 {

namespace {

constexpr float kPi = 3.14159265f;  // the effect's PI

// texture[y][x] = float(byte / 255.0) at (int(v 256), int(u 256)).
float rawMapAt(const Image8& map, Vec2f uv, const char* what, uint32_t index) {
  const int x = int(uv.x * 256), y = int(uv.y * 256);
  if (x < 0 || y < 0 || x >= 256 || y >= 256)
    throw Error(cat("sdk11 interpolation: ", what, " ", index, " has scalp uv (", uv.x, ", ", uv.y,
                    ") outside [0, 1): the SDK's count lookup would read outside its 256 x 256 map"));
  return float(double(map.texels[size_t(y) * 256 + size_t(x)]) / 255.0);
}

Vec3f lerp3(const Vec3f& a, const Vec3f& b, float wa, float wb) { return a * wa + b * wb; }

}  // namespace

int collisionColumn(int iHair) {
  const float fIndex = float(iHair) / 1000.0f;
  return int((fIndex - std::floor(fIndex)) * 100);  // int(frac(fIndex) 100)
}

int findClosestIndex(float x, float y, float z) {
  if (y > x) return z > y ? 2 : 1;
  return z > x ? 2 : 0;
}

float isolineFactor(int32_t remaining, float lod) { return std::max(float(std::min(kHairsPerPatch, remaining)) * lod, 1.0f); }

int isolineCount(int32_t remaining, float lod) { return int(std::ceil(isolineFactor(remaining, lod))); }

Vec4f sampleLinearWrap(const Image8* img, Vec2f uv) {
  if (!img) return {1, 1, 1, 1};
  const int W = img->width, H = img->height, C = img->channels;
  auto texel = [&](int i, int j) {
    i = ((i % W) + W) % W;
    j = ((j % H) + H) % H;
    const uint8_t* t = &img->texels[(size_t(j) * size_t(W) + size_t(i)) * size_t(C)];
    const float r = float(t[0]) / 255.0f;
    return C < 4 ? Vec4f(r, r, r, 1.0f) : Vec4f(r, float(t[1]) / 255.0f, float(t[2]) / 255.0f, float(t[3]) / 255.0f);
  };
  auto lerp = [](const Vec4f& a, const Vec4f& b, float t) {
    return Vec4f(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t);
  };
  const float tx = uv.x * float(W) - 0.5f, ty = uv.y * float(H) - 0.5f;
  const float fx = std::floor(tx), fy = std::floor(ty);
  const int i0 = int(fx), j0 = int(fy);
  const float ax = tx - fx, ay = ty - fy;
  return lerp(lerp(texel(i0, j0), texel(i0 + 1, j0), ax), lerp(texel(i0, j0 + 1), texel(i0 + 1, j0 + 1), ax), ay);
}

InterpolationInput createInterpolationInput(const HairAsset& a, const TessellationInput& tess, const Image8& clumpMap,
                                            const Image8& densityMap, const std::vector<std::array<uint32_t, 3>>& wisps) {
  for (const Image8* m : {&clumpMap, &densityMap})
    if (m->width != 256 || m->height != 256 || m->channels != 1)
      throw Error(cat(m->source, ": the SDK's strand count maps are 256 x 256 single-byte raw files; this one is ", m->width,
                      " x ", m->height, " with ", m->channels, " channels"));
  if (a.rootUv.size() != a.strandCount()) throw Error("sdk11 interpolation: the asset has no root scalp uv per guide");
  InterpolationInput in;
  in.g_Attributes = a.rootUv;
  // CreateStrandToClumpIndexMap.
  int32_t cum = 0;
  for (uint32_t g = 0; g < a.strandCount(); ++g) {
    const int num = int(rawMapAt(clumpMap, a.rootUv[g], "guide", g) * float(kNumSStrandsPerWisp));
    in.g_MaxSStrandsPerControlHair = std::max(in.g_MaxSStrandsPerControlHair, num);
    cum += num;
    in.g_SStrandsPerMasterStrandCumulative.push_back(cum);
  }
  // CreateStrandToBarycentricIndexMap and CreateTessellatedWispVB.
  in.g_indices = wisps;
  cum = 0;
  for (uint32_t w = 0; w < wisps.size(); ++w) {
    Vec2f avg{0.0f, 0.0f};
    for (uint32_t g : wisps[w]) {
      if (g >= a.strandCount()) throw Error(cat("sdk11 interpolation: wisp ", w, " names guide ", g, " of ", a.strandCount()));
      avg.x += 0.3333f * a.rootUv[g].x;
      avg.y += 0.3333f * a.rootUv[g].y;
    }
    const int num = int(rawMapAt(densityMap, avg, "wisp", w) * float(kNumMStrandsPerWisp));
    in.g_MaxMStrandsPerWisp = std::max(in.g_MaxMStrandsPerWisp, num);
    cum += num;
    in.g_MStrandsPerWispCumulative.push_back(cum);
    std::array<float, 3> roots{};
    std::array<float, 4> lengths{};
    float least = 1e30f;
    for (int k = 0; k < 3; ++k) {
      const uint32_t g = wisps[w][size_t(k)];
      roots[size_t(k)] = float(tess.first(g));
      lengths[size_t(k)] = float(tess.count(g) - 1);
      least = std::min(least, lengths[size_t(k)]);
    }
    lengths[3] = least;
    in.g_MasterStrandRootIndices.push_back(roots);
    in.g_MasterStrandLengths.push_back(lengths);
  }
  return in;
}

float ObstacleTexture::sample(float x, float y, float slice) const {
  const int n = kSize;
  const int k = std::clamp(int(std::nearbyint(slice)), 0, n - 1);  // round to nearest even
  const float tx = std::clamp(x * float(n) - 0.5f, 0.0f, float(n - 1)), ty = std::clamp(y * float(n) - 0.5f, 0.0f, float(n - 1));
  const int i0 = std::min(int(tx), n - 2), j0 = std::min(int(ty), n - 2);
  const float ax = tx - float(i0), ay = ty - float(j0);
  auto at = [&](int i, int j) { return texels[(size_t(k) * size_t(n) + size_t(j)) * size_t(n) + size_t(i)]; };
  const float top = at(i0, j0) + (at(i0 + 1, j0) - at(i0, j0)) * ax;
  const float bottom = at(i0, j0 + 1) + (at(i0 + 1, j0 + 1) - at(i0, j0 + 1)) * ax;
  return top + (bottom - top) * ay;
}

ObstacleTexture voxelizeObstacles(const CbOnceOnly& cb, const std::vector<Implicit>& implicits, const Float4x4& gridToWorld,
                                  float densityThreshold) {
  // The tags, by kind in file order (the host's sphereIsBarycentricObstacle and friends).
  std::array<bool, kMaxImplicits> sphere{}, cylinder{}, noMove{};
  int ns = 0, nc = 0, nn = 0;
  for (const Implicit& im : implicits) {
    if (im.type == Implicit::Type::kSphere) sphere[size_t(ns++)] = im.barycentricObstacle;
    else if (im.type == Implicit::Type::kCylinder) cylinder[size_t(nc++)] = im.barycentricObstacle;
    else noMove[size_t(nn++)] = im.barycentricObstacle;
  }
  ObstacleTexture o;
  const int n = ObstacleTexture::kSize;
  o.texels.assign(size_t(n) * n * n, 0.0f);
  const float inside = roundToHalf(densityThreshold * 2 + 0.0001f);
  parallelFor(size_t(n), [&](size_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        // VS_GRID's texcoords are the texel centres; the slice is gridZIndex / textureDepth.
        const Vec3f g((float(i) + 0.5f) / float(n) - 0.5f, 0.5f - (float(j) + 0.5f) / float(n), float(k) / float(n) - 0.5f);
        const Vec3f p = mulPoint(g, gridToWorld);
        bool in = false;
        for (int s = 0; s < 9 && !in; ++s)
          if (s < cb.g_NumSphereImplicits && sphere[size_t(s)])
            in = length3(mulPoint(p, cb.CollisionSphereInverseTransformations[size_t(s)]) * 1.2f) < 1.0f;
        for (int c = 0; c < 3 && !in; ++c)
          if (c < cb.g_NumCylinderImplicits && cylinder[size_t(c)]) {
            const Vec3f q = mulPoint(p, cb.CollisionCylinderInverseTransformations[size_t(c)]);
            in = std::fabs(q.y) < 0.5f && std::sqrt(q.x * q.x + q.z * q.z) < 1.0f;
          }
        if (!in && cb.g_NumSphereNoMoveImplicits > 0 && noMove[0])
          in = length3(mulPoint(p, cb.SphereNoMoveImplicitInverseTransform[0])) < 1.0f;
        o.texels[(k * size_t(n) + size_t(j)) * size_t(n) + size_t(i)] = in ? inside : 0.0f;
      }
  });
  return o;
}

Vec3f barycentricPosition(const TessellatedBuffers& t, const StrandVariables& sv, const InterpolationInput& in, uint32_t iWisp,
                          int32_t ID, uint32_t vertexID) {
  const auto& c = sv.g_StrandCoordinates[size_t(ID) & 1023];
  const float cz = (1 - c[0]) - c[1];
  const auto& roots = in.g_MasterStrandRootIndices[iWisp];
  const Vec3f m0 = t.g_TessellatedMasterStrand[size_t(std::floor(roots[0])) + vertexID].xyz();
  const Vec3f m1 = t.g_TessellatedMasterStrand[size_t(std::floor(roots[1])) + vertexID].xyz();
  const Vec3f m2 = t.g_TessellatedMasterStrand[size_t(std::floor(roots[2])) + vertexID].xyz();
  return (m0 * c[0] + m1 * c[1]) + m2 * cz;
}

InterpolatedVertex interpolateDSSingleStrand(const InterpolateConstants& k, const TessellationInput& tin,
                                             const TessellatedBuffers& t, const StrandVariables& sv,
                                             const InterpolationInput& in, const Image8* clumpMapRGBA, uint32_t guide,
                                             int32_t ID, uint32_t vertexID) {
  // InterpolateConstHSSingleStrand's per-patch values.
  const uint32_t root = tin.first(guide);
  const int32_t masterStrandLength = int32_t(tin.count(guide));
  const Vec2f texcoords = in.g_Attributes[guide];
  const float totalLength = tin.g_Lengths[guide];
  const float hairDensity = sampleLinearWrap(clumpMapRGBA, texcoords).x;
  // The domain shader.
  const size_t e = size_t(ID) & 1023;
  const size_t vi = root + vertexID;
  const float l = t.g_TessellatedLengthsToRoots[vi];
  std::array<float, 2> cc = sv.g_StrandCircularCoordinates[e];
  std::array<float, 2> jitter = sv.g_strandDeviations[e * sv.lengthMax + vertexID];
  if (k.doCurlyHair) {
    const auto& curl = sv.g_curlDeviations[size_t(guide) * sv.lengthMax + vertexID];
    jitter = {jitter[0] + curl[0], jitter[1] + curl[1]};
  }
  cc = {cc[0] + jitter[0], cc[1] + jitter[1]};
  const Vec3f Y = t.g_tessellatedCoordinateFrames[3 * vi + 1].xyz(), Z = t.g_tessellatedCoordinateFrames[3 * vi + 2].xyz();
  const float radius = k.g_clumpWidth * (k.g_topWidth * (1 - l) + k.g_bottomWidth * l);
  InterpolatedVertex o;
  o.Position = (t.g_TessellatedMasterStrand[vi].xyz() + (Y * cc[0]) * radius) + (Z * cc[1]) * radius;
  if (vertexID == 0) o.Position = o.Position - t.g_tessellatedCoordinateFrames[3 * vi].xyz() * 0.25f;
  o.width = hairDensity;
  const float maxLength = (1.0f - k.g_thinning) + k.g_thinning * sv.g_StrandLengths[e];
  if (l > maxLength || int32_t(vertexID) == masterStrandLength - 2) o.width = kEpsilon;
  const float lt = k.g_lt * maxLength;
  if (l > lt) o.width *= (1 + (lt * (1 - k.g_lv)) / (1 - lt)) - ((1 - k.g_lv) * l) / (1 - lt);
  o.width *= k.g_fWidthHairsLOD;
  o.tex = (l * totalLength) / k.g_maxLengthToRoot;
  o.Tangent = normalize3(t.g_TessellatedTangents[vi].xyz());
  o.scalpTexcoords = texcoords;
  o.ID = ID;
  return o;
}

InterpolatedVertex interpolateDSMultiStrand(const InterpolateConstants& k, const TessellatedBuffers& t,
                                            const StrandVariables& sv, const InterpolationInput& in,
                                            const TessellationInput& tin, const Image8* baryMapRGBA, uint32_t iWisp,
                                            int32_t ID, uint32_t vertexID, float collisions) {
  // InterpolateConstHSMultiStrand's per-patch values.
  const std::array<uint32_t, 3>& g = in.g_indices[iWisp];
  const auto& roots = in.g_MasterStrandRootIndices[iWisp];
  const float lengthsw = in.g_MasterStrandLengths[iWisp][3];
  const size_t e = size_t(ID) & 1023;
  const auto& c = sv.g_StrandCoordinates[e];
  const float cx = c[0], cy = c[1], cz = (1 - c[0]) - c[1];
  const Vec2f uv0 = in.g_Attributes[g[0]], uv1 = in.g_Attributes[g[1]], uv2 = in.g_Attributes[g[2]];
  const Vec2f baryUv{(cx * uv0.x + cy * uv1.x) + cz * uv2.x, (cx * uv0.y + cy * uv1.y) + cz * uv2.y};
  const float density = sampleLinearWrap(baryMapRGBA, baryUv).x;
  std::array<size_t, 3> vi{};
  std::array<float, 3> ltr{};
  std::array<Vec3f, 3> pm{};
  for (size_t q = 0; q < 3; ++q) {
    vi[q] = size_t(std::floor(roots[q])) + vertexID;
    ltr[q] = t.g_TessellatedLengthsToRoots[vi[q]];
    pm[q] = t.g_TessellatedMasterStrand[vi[q]].xyz();
  }
  const Vec3f baryP = (pm[0] * cx + pm[1] * cy) + pm[2] * cz;
  const size_t closest = size_t(findClosestIndex(cx, cy, cz));
  const float baryL = (cx * ltr[0] + cy * ltr[1]) + cz * ltr[2];
  const int buffer = kCollisionBlend;
  float clumpWeight = 0.0f, barycentricWeight = 1.0f, l;
  Vec2f texcoords;
  InterpolatedVertex o;
  if (collisions < float(int(vertexID) + buffer)) {
    const auto& cc = sv.g_StrandCircularCoordinates[e];  // no deviations here
    const float cl = ltr[closest];
    const Vec2f cuv = in.g_Attributes[g[closest]];
    const Vec3f Y = t.g_tessellatedCoordinateFrames[3 * vi[closest] + 1].xyz();
    const Vec3f Z = t.g_tessellatedCoordinateFrames[3 * vi[closest] + 2].xyz();
    const float radius = k.g_clumpWidth * (k.g_topWidth * (1 - cl) + k.g_bottomWidth * cl);
    const Vec3f clumpP = (pm[closest] + (Y * cc[0]) * radius) + (Z * cc[1]) * radius;
    clumpWeight = ((float(vertexID) - collisions) + float(buffer)) / float(buffer);
    clumpWeight = std::clamp(clumpWeight, 0.0f, 1.0f);
    clumpWeight = std::sin((clumpWeight - 0.5f) * kPi) * 0.5f + 0.5f;
    barycentricWeight = 1.0f - clumpWeight;
    o.Position = lerp3(baryP, clumpP, barycentricWeight, clumpWeight);
    texcoords = {baryUv.x * barycentricWeight + cuv.x * clumpWeight, baryUv.y * barycentricWeight + cuv.y * clumpWeight};
    l = baryL * barycentricWeight + cl * clumpWeight;
  } else {
    o.Position = baryP;
    texcoords = baryUv;
    l = baryL;
  }
  if (vertexID == 0) o.Position = o.Position - t.g_tessellatedCoordinateFrames[3 * vi[closest]].xyz() * 0.25f;
  o.width = density;
  const float lt = k.g_lt + density * ((k.g_lt - 0.2f) - k.g_lt);  // lerp(g_lt, g_lt - 0.2, r)
  if (l > lt) o.width *= (1 + (lt * (1 - k.g_lv)) / (1 - lt)) - ((1 - k.g_lv) * l) / (1 - lt);
  o.width *= k.g_fWidthHairsLOD;
  const float baryTotal = (cx * tin.g_Lengths[g[0]] + cy * tin.g_Lengths[g[1]]) + cz * tin.g_Lengths[g[2]];
  const float totalLength = baryTotal * barycentricWeight + tin.g_Lengths[g[closest]] * clumpWeight;
  o.tex = (l * totalLength) / k.g_maxLengthToRoot;
  const float maxLength = (1.0f - k.g_thinning) + k.g_thinning * sv.g_StrandLengths[e];
  if (l > maxLength || int(vertexID) == int(lengthsw) - 1) o.width = kEpsilon;
  const Vec3f t0 = t.g_TessellatedTangents[vi[0]].xyz(), t1 = t.g_TessellatedTangents[vi[1]].xyz(),
              t2 = t.g_TessellatedTangents[vi[2]].xyz();
  const Vec3f tc = t.g_TessellatedTangents[vi[closest]].xyz();
  o.Tangent = normalize3(lerp3((t0 * cx + t1 * cy) + t2 * cz, tc, barycentricWeight, clumpWeight));
  o.scalpTexcoords = texcoords;
  o.ID = ID;
  return o;
}

CollisionsTexture renderCollisions(const InterpolateConstants& k, const TessellationInput& tin, const TessellatedBuffers& t,
                                   const StrandVariables& sv, const InterpolationInput& in, const ObstacleTexture& obstacles) {
  CollisionsTexture ct;
  ct.wisps = int(in.g_indices.size());
  ct.texels.assign(size_t(ct.wisps) * kMaxInterpolatedPerWisp, 1000.0f);
  const float threshold = k.g_densityThreshold * 1.8f;
  std::vector<PatchDraw> draws = planDraws(in, tin, k.g_fNumHairsLOD);
  draws.erase(std::remove_if(draws.begin(), draws.end(), [](const PatchDraw& d) { return !d.multi; }), draws.end());
  // Patches of one wisp (several iFirstPatchHair passes) write the same row: per wisp,
  // in draw order, so the min-blend is a plain min.
  parallelFor(in.g_indices.size(), [&](size_t w) {
    for (const PatchDraw& d : draws) {
      if (d.patch != w) continue;
      for (int h = 0; h < d.hairs; ++h) {
        const int iHair = d.hairIndex(h);
        float& texel = ct.texels[w * kMaxInterpolatedPerWisp + size_t(collisionColumn(iHair))];
        // The GS emits each line's first point: vertices 0 .. lengths.w - 2.
        for (uint32_t v = 0; v + 1 < d.vertices; ++v) {
          const Vec3f p = barycentricPosition(t, sv, in, uint32_t(w), d.firstID + iHair, v);
          const Vec4f g = mulPoint4(p, k.WorldToGrid);
          const float gx = g.x + 0.5f, gy = g.y + 0.5f, gz = g.z + 0.5f;
          const float dens = obstacles.sample(gx, 1 - gy, gz * float(ObstacleTexture::kSize));
          if (dens > threshold) texel = std::min(texel, float(v));
        }
      }
    }
  });
  return ct;
}

std::vector<PatchDraw> planDraws(const InterpolationInput& in, const TessellationInput& tin, float lod) {
  std::vector<PatchDraw> draws;
  for (int first = 0; first < in.g_MaxMStrandsPerWisp; first += kHairsPerPatch)
    for (uint32_t w = 0; w < in.g_indices.size(); ++w) {
      const int32_t before = first + (w > 0 ? in.g_MStrandsPerWispCumulative[w - 1] : 0);
      const int32_t remaining = in.g_MStrandsPerWispCumulative[w] - before;
      draws.push_back({true, w, before, isolineCount(remaining, lod), uint32_t(in.g_MasterStrandLengths[w][3]), remaining <= 0,
                       isolineFactor(remaining, lod)});
    }
  for (int first = 0; first < in.g_MaxSStrandsPerControlHair; first += kHairsPerPatch)
    for (uint32_t g = 0; g < tin.g_tessellatedMasterStrandRootIndex.size(); ++g) {
      const int32_t before = first + (g > 0 ? in.g_SStrandsPerMasterStrandCumulative[g - 1] : 0);
      const int32_t remaining = in.g_SStrandsPerMasterStrandCumulative[g] - before;
      draws.push_back({false, g, before, isolineCount(remaining, lod), tin.count(g) - 1, remaining <= 0, isolineFactor(remaining, lod)});
    }
  return draws;
}

std::vector<StrandDraw> layoutInterpolatedHair(const InterpolateConstants& k, const TessellationInput& tin,
                                               const StrandVariables& sv, const InterpolationInput& in, InterpolatedHair* out) {
  const std::vector<PatchDraw> draws = planDraws(in, tin, k.g_fNumHairsLOD);
  out->offsets.assign(1, 0);
  out->multi.clear();
  out->guide.clear();
  out->mStrands = out->sStrands = out->extraDraws = 0;
  std::vector<StrandDraw> strands;
  for (const PatchDraw& d : draws) {
    if (d.extra) out->extraDraws += uint32_t(d.hairs);
    for (int h = 0; h < d.hairs; ++h) {
      const int iHair = d.hairIndex(h);
      strands.push_back({d.multi, d.patch, d.firstID + iHair, collisionColumn(iHair), d.vertices});
      out->offsets.push_back(out->offsets.back() + d.vertices);
      out->multi.push_back(d.multi ? 1 : 0);
      uint32_t g = d.patch;
      if (d.multi) {
        const auto& c = sv.g_StrandCoordinates[size_t(d.firstID + iHair) & 1023];
        g = in.g_indices[d.patch][size_t(findClosestIndex(c[0], c[1], (1 - c[0]) - c[1]))];
      }
      out->guide.push_back(g);
      (d.multi ? out->mStrands : out->sStrands) += 1;
    }
  }
  out->vertices.resize(out->offsets.back());
  return strands;
}

void renderInterpolatedHair(const InterpolateConstants& k, const TessellationInput& tin, const TessellatedBuffers& t,
                            const StrandVariables& sv, const InterpolationInput& in, const CollisionsTexture& collisions,
                            const Image8* clumpMapRGBA, const Image8* baryMapRGBA, InterpolatedHair* out) {
  const std::vector<StrandDraw> strands = layoutInterpolatedHair(k, tin, sv, in, out);
  parallelFor(strands.size(), [&](size_t s) {
    const StrandDraw& d = strands[s];
    for (uint32_t v = 0; v < d.vertices; ++v)
      out->vertices[out->offsets[s] + v] =
          d.multi ? interpolateDSMultiStrand(k, t, sv, in, tin, baryMapRGBA, d.patch, d.ID, v, collisions.at(int(d.patch), d.column))
                  : interpolateDSSingleStrand(k, tin, t, sv, in, clumpMapRGBA, d.patch, d.ID, v);
  }, 16);
}

}  // namespace hairref::sdk11
