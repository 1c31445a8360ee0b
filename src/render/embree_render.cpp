// The only translation unit that includes Embree (compile time, TOOLCHAIN.md).
#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <string>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "core/timing.h"
#include "render/render.h"

namespace hairref {

namespace {
// One Embree device per configuration for the whole run (a device starts its own thread
// pool; frames and their light views share it). Released at exit.
RTCDevice sharedDevice(const std::string& cfg) {
  struct Devices {
    std::mutex m;
    std::map<std::string, RTCDevice> byConfig;
    ~Devices() {
      for (auto& [c, d] : byConfig) rtcReleaseDevice(d);
    }
  };
  static Devices all;
  std::lock_guard<std::mutex> lock(all.m);
  RTCDevice& d = all.byConfig[cfg];
  if (!d) d = rtcNewDevice(cfg.c_str());
  if (!d) {
    all.byConfig.erase(cfg);
    throw Error("embree: cannot create a device with config '" + cfg + "'");
  }
  return d;
}
std::string deviceConfig(const std::string& isa) {
  return "verbose=0" + (isa.empty() || isa == "native" ? std::string() : ",isa=" + isa);
}
// A frame's (or light view's) scene on the shared device.
struct Device {
  RTCDevice dev = nullptr;
  RTCScene scene = nullptr;
  ~Device() {
    if (scene) rtcReleaseScene(scene);
  }
};
void check(RTCDevice d, const char* what) {
  RTCError e = rtcGetDeviceError(d);
  if (e != RTC_ERROR_NONE) throw Error(cat("embree: ", what, " failed with error code ", int(e)));
}

void attachTriangles(RTCDevice dev, RTCScene scene, unsigned id, const std::vector<Vec4f>& v,
                     const std::vector<std::array<uint32_t, 3>>& t) {
  if (t.empty()) return;
  RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, v.data(), 0, sizeof(Vec4f), v.size());
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, t.data(), 0, sizeof(std::array<uint32_t, 3>), t.size());
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, id);
  rtcReleaseGeometry(g);
}

// Every mesh concatenated into one triangle geometry (a padded float4 copy: Embree reads 16 bytes).
struct MergedMesh {
  std::vector<Vec4f> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
};
MergedMesh mergeMeshes(const std::vector<TriMesh>& meshes) {
  MergedMesh out;
  for (auto& m : meshes) {
    const uint32_t base = uint32_t(out.vertices.size());
    for (auto& v : m.positions) out.vertices.push_back(Vec4f(v, 0.0f));
    for (auto& t : m.triangles) out.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  return out;
}

RTCRayHit makeRay(const Vec3d& o, const Vec3d& d, float tnear = 0.0f) {
  RTCRayHit rh{};
  rh.ray.org_x = float(o.x); rh.ray.org_y = float(o.y); rh.ray.org_z = float(o.z);
  rh.ray.dir_x = float(d.x); rh.ray.dir_y = float(d.y); rh.ray.dir_z = float(d.z);
  rh.ray.tnear = tnear;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

// All hits along a shadow ray: the context filter records each hit and rejects it so the
// traversal continues (TOOLCHAIN.md: duplicates happen, so hits are merged per strand).
struct HitRecord { float t; unsigned geom, prim; float u, v, ngx, ngy, ngz; };
// The order of hits along a ray: depth, then geometry, then primitive (ties are resolved the
// same way whatever order Embree reports them in).
bool hitBefore(const HitRecord& a, const HitRecord& b) {
  return a.t != b.t ? a.t < b.t : (a.geom != b.geom ? a.geom < b.geom : a.prim < b.prim);
}
struct CollectContext {
  RTCIntersectContext ctx;
  std::vector<HitRecord>* hits;
  // Optional early exit for transmittance: once this many distinct strands (or a mesh)
  // are crossed, the true transmittance is below the cutoff; the hit is accepted, which
  // ends an occlusion ray.
  int stopAfter = 0;
  const Ribbons* ribbons = nullptr;
  const std::vector<Vec4f>* attr = nullptr;
  uint32_t selfStrand = 0xFFFFFFFFu;
  std::vector<uint32_t>* distinct = nullptr;  // with stopAfter: the distinct strands crossed so far
  bool stopped = false;
  // Camera rays: a mesh hit is recorded and accepted, so Embree shrinks the ray to it and
  // gathers nothing behind it (the sorted list ends at its first mesh; a hit at t <= tfar
  // is still offered, so everything in front of the nearest mesh is gathered).
  bool acceptMeshes = false;
};
void collectFilter(const RTCFilterFunctionNArguments* args) {
  auto* cc = reinterpret_cast<CollectContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    RTCHit h = rtcGetHitFromHitN(args->hit, args->N, i);
    RTCRay r = rtcGetRayFromRayN(args->ray, args->N, i);
    cc->hits->push_back({r.tfar, h.geomID, h.primID, h.u, h.v, h.Ng_x, h.Ng_y, h.Ng_z});
    if (cc->stopAfter > 0) {
      bool stop = h.geomID == 1;
      if (!stop) {
        uint32_t strand = uint32_t((*cc->attr)[cc->ribbons->segmentVertex[h.primID / 2]].x);
        auto& seen = *cc->distinct;
        if (strand != cc->selfStrand && std::find(seen.begin(), seen.end(), strand) == seen.end()) seen.push_back(strand);
        stop = int(seen.size()) >= cc->stopAfter;
      }
      if (stop) { cc->stopped = true; continue; }  // accept: the occlusion ray ends here
    }
    if (cc->acceptMeshes && h.geomID == 1) continue;
    args->valid[i] = 0;
  }
}

// Alpha-to-coverage: the nearest fragment that covers the sample, under the order (t,
// geometry, primitive) of the sorted hit list it replaces. Covering hits (a mesh; a strand
// whose dither passes) are accepted, so Embree shrinks the ray and looks no further behind
// them; the rest are rejected. Embree offers a hit at t <= tfar (ties included), so keeping
// the least (t, geom, prim) among the offered covering hits is that order's minimum.
struct CoverContext {
  RTCIntersectContext ctx;
  const std::vector<Vec4f>* attr = nullptr;
  const uint32_t* segVertex = nullptr;  // per hair primitive / primDivisor: its first strand vertex
  unsigned primDivisor = 1;
  double alpha = 1.0;
  uint32_t sampleIndex = 0;
  bool found = false;
  HitRecord best{};
};
bool coversSample(uint32_t strand, uint32_t sampleIndex, double alpha) {
  return double(uniform01(RngKey{0xa2c, strand, sampleIndex, Purpose::kPixelNoise}, 0)) < alpha;
}
void coverFilter(const RTCFilterFunctionNArguments* args) {
  auto* cc = reinterpret_cast<CoverContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    RTCHit h = rtcGetHitFromHitN(args->hit, args->N, i);
    RTCRay r = rtcGetRayFromRayN(args->ray, args->N, i);
    bool keep = h.geomID == 1 ||
                coversSample(uint32_t((*cc->attr)[cc->segVertex[h.primID / cc->primDivisor]].x), cc->sampleIndex, cc->alpha);
    const HitRecord c{r.tfar, h.geomID, h.primID, h.u, h.v, h.Ng_x, h.Ng_y, h.Ng_z};
    if (keep && cc->found) {
      const HitRecord& b = cc->best;
      keep = hitBefore(c, b);
    }
    if (!keep) { args->valid[i] = 0; continue; }
    cc->best = c;
    cc->found = true;
  }
}
}  // namespace

ImageF renderFrame(const RenderParams& p, const Ribbons& rb, const std::vector<Vec4f>& tan,
                   const std::vector<Vec4f>& attr, const std::vector<TriMesh>& meshes, RenderDiagnostics* diag,
                   const std::vector<Vec4f>* strandPosWidth, const std::vector<uint32_t>* strandOffsets) {
  const auto& pattern = standardSamplePattern(p.samples);
  if (pattern.empty()) throw Error(cat("render: ", p.samples, " samples per pixel is not a D3D11 standard pattern (1, 2, 4, 8, 16)"));
  Device d;
  const std::string cfg = deviceConfig(p.embreeIsa);
  d.dev = sharedDevice(cfg);
  rtcGetDeviceError(d.dev);  // the device outlives frames: drop an error an earlier one left unread
  if (diag) diag->embreeConfig = cfg;
  d.scene = rtcNewScene(d.dev);
  rtcSetSceneFlags(d.scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
  rtcSetSceneBuildQuality(d.scene, RTC_BUILD_QUALITY_MEDIUM);

  // Geometry 0: hair, as ribbons (the GPU's strips; shared buffers, float3 read with stride
  // 16 from float4) or as Embree flat Catmull-Rom curves through the strand vertices (the
  // smooth reference: ray-facing, radius w/2, phantom ends 2 v0 - v1 as in tessellation).
  const bool curves = p.hairGeometry == HairGeometry::kCurves && strandPosWidth && strandOffsets;
  std::vector<Vec4f> curveVerts;
  std::vector<uint32_t> curveIndex, curveSegVertex;
  if (curves) {
    const auto& pw = *strandPosWidth;
    const auto& off = *strandOffsets;
    for (size_t st = 0; st + 1 < off.size(); ++st) {
      const uint32_t b = off[st], e = off[st + 1];
      if (e - b < 2) continue;
      const uint32_t base = uint32_t(curveVerts.size());
      auto radius = [&](uint32_t i) { return 0.5f * pw[i].w; };
      Vec3f first = pw[b].xyz() * 2.0f - pw[b + 1].xyz(), last = pw[e - 1].xyz() * 2.0f - pw[e - 2].xyz();
      curveVerts.push_back(Vec4f(first, radius(b)));
      for (uint32_t i = b; i < e; ++i) curveVerts.push_back(Vec4f(pw[i].xyz(), radius(i)));
      curveVerts.push_back(Vec4f(last, radius(e - 1)));
      for (uint32_t k = 0; k + 1 < e - b; ++k) {
        curveIndex.push_back(base + k);
        curveSegVertex.push_back(b + k);
      }
    }
    if (!curveIndex.empty()) {
      RTCGeometry g = rtcNewGeometry(d.dev, RTC_GEOMETRY_TYPE_FLAT_CATMULL_ROM_CURVE);
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, curveVerts.data(), 0, sizeof(Vec4f), curveVerts.size());
      rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, curveIndex.data(), 0, sizeof(uint32_t), curveIndex.size());
      rtcCommitGeometry(g);
      rtcAttachGeometryByID(d.scene, g, 0);
      rtcReleaseGeometry(g);
    }
  } else {
    attachTriangles(d.dev, d.scene, 0, rb.vertices, rb.triangles);
  }
  // A hair hit's strand vertex (the segment's first) and its parameter along the segment.
  auto segVertex = [&](unsigned prim) { return curves ? curveSegVertex[prim] : rb.segmentVertex[prim / 2]; };
  auto segParam = [&](unsigned prim, float hu, float hv) {
    return curves ? double(hu) : ((prim % 2 == 0) ? double(hv) : double(hu) + double(hv));
  };
  // Geometry 1: every mesh.
  const MergedMesh merged = mergeMeshes(meshes);
  attachTriangles(d.dev, d.scene, 1, merged.vertices, merged.triangles);
  Stopwatch bvhTime;
  rtcCommitScene(d.scene);
  if (diag) diag->bvhSeconds += bvhTime.seconds();
  check(d.dev, "scene build");

  // ---- shadows (LightView): light-facing ribbons, depth map or transmittance rays.
  const ShadowParams& sp = p.shadow;
  const bool shadows = sp.method != ShadowMethod::kNone && strandPosWidth && strandOffsets;
  std::unique_ptr<LightView> light;
  if (shadows)
    light = std::make_unique<LightView>(sp, p.light.direction, *strandPosWidth, tan, attr, *strandOffsets, meshes, p.embreeIsa,
                                        sp.method != ShadowMethod::kTransmittance);
  auto visibilityAt = [&](const Vec3d& pt, uint32_t strand, double width) { return light->visibility(pt, strand, width); };
  std::vector<float> vertexVis;
  if (shadows && sp.perVertex) {
    const auto& pw = *strandPosWidth;
    vertexVis.resize(pw.size());
    parallelFor(pw.size(), [&](size_t i) { vertexVis[i] = float(visibilityAt(Vec3d(pw[i].xyz()), uint32_t(attr[i].x), pw[i].w)); }, 256);
  }

  // Camera basis (left-handed, y up, +x to the right when looking along +z).
  const Camera& c = p.camera;
  Vec3d f = normalize(c.target - c.eye);
  Vec3d r = normalize(cross(c.up, f));
  Vec3d u = cross(f, r);
  const double th = std::tan(c.fovYDeg * 3.14159265358979323846 / 360.0);
  const double aspect = double(p.width) / double(p.height);
  const Vec3d L = normalize(p.light.direction);
  const auto& sh = p.shading;

  ImageF img;
  img.width = p.width;
  img.height = p.height;
  img.rgb.assign(size_t(p.width) * p.height * 3, 0.0f);
  img.depth.assign(size_t(p.width) * p.height, std::numeric_limits<float>::infinity());
  img.coverage.assign(size_t(p.width) * p.height, 0.0f);
  img.shadow.assign(size_t(p.width) * p.height, 1.0f);
  auto ribbonWidth = [&](uint32_t i) {
    return curves ? (*strandPosWidth)[i].w : length(rb.vertices[2 * i + 1].xyz() - rb.vertices[2 * i].xyz());
  };
  std::vector<uint64_t> rowHair(p.height, 0), rowMesh(p.height, 0);

  auto shade = [&](const HitRecord& h, const Vec3d& dir, int x, int y, double* visOut, bool* isHair, bool* isMesh) {
    Vec3d col = sh.background;
    if (h.geom == 0) {
      double t = segParam(h.prim, h.u, h.v);
      uint32_t i = segVertex(h.prim);
      Vec3d T = normalize(lerp(Vec3d(tan[i].xyz()), Vec3d(tan[i + 1].xyz()), t));
      const Vec3d E = -dir;
      const uint32_t strand = uint32_t(attr[i].x);
      // Shifted tangents (Scheuermann): along the ribbon normal that faces the eye.
      Vec3d N = E - T * dot(E, T);
      N = length(N) > 0 ? normalize(N) : Vec3d(0, 0, 0);
      RngKey jk{0x5eed, strand, 0, Purpose::kTangentJitter};
      double jx = double(uniform01(jk, 0)), jy = double(uniform01(jk, 1));
      double noise = double(uniform01(RngKey{0x5eed, uint32_t(y), uint32_t(x), Purpose::kPixelNoise}, 0));
      double s1 = sh.primaryShift + sh.primaryJitter * jx + sh.noiseAmount * (noise - 0.5);
      double s2 = sh.secondaryShift + sh.secondaryJitter * jy;
      KajiyaKay k1 = kajiyaKay(normalize(T + N * s1), L, E, sh.specPower);
      double spec2 = sh.ks2 > 0 ? kajiyaKay(normalize(T + N * s2), L, E, sh.specPower2).specular : 0.0;
      Vec3d base = sh.hairColor;
      if (sh.hairTexture && sh.rootUv) {
        uint32_t guide = uint32_t(attr[i].w);
        if (guide < sh.rootUv->size()) {
          Vec2f uv = (*sh.rootUv)[guide];
          base = Vec3d(sh.hairTexture->sample(uv.x, uv.y, 0), sh.hairTexture->sample(uv.x, uv.y, 1),
                       sh.hairTexture->sample(uv.x, uv.y, 2));
        }
      }
      double vis = 1.0;
      if (shadows) {
        Vec3d hitP = c.eye + dir * double(h.t);
        vis = sp.perVertex ? double(vertexVis[i]) + (double(vertexVis[i + 1]) - double(vertexVis[i])) * t
                           : visibilityAt(hitP, strand, double(ribbonWidth(i)));
        *visOut = vis;
      }
      double rootShade = 0.75 + 0.25 * double(attr[i].z);  // slightly darker near the root
      double diffuse = sh.kd * kajiyaKay(T, L, E, sh.specPower).diffuse * vis;
      col = mul(base, p.light.color) * ((sh.ka + diffuse) * rootShade) +
            p.light.color * (sh.ks * k1.specular * vis) + mul(base, p.light.color) * (sh.ks2 * spec2 * vis);
      *isHair = true;
    } else if (h.geom == 1) {
      Vec3d n = normalize(Vec3d(h.ngx, h.ngy, h.ngz));
      if (dot(n, dir) > 0) n = -n;
      double lam = std::max(0.0, dot(n, L));
      double vis = 1.0;
      if (shadows && lam > 0) {
        Vec3d hitP = c.eye + dir * double(h.t) + n * sp.rayOffset;
        vis = visibilityAt(hitP, 0xFFFFFFFFu, 0.0);
      }
      col = mul(sh.meshColor, p.light.color) * (sh.ka + sh.kd * lam * vis);
      *isMesh = true;
    }
    return col;
  };

  Stopwatch pixelTime;
  parallelFor(size_t(p.height), [&](size_t y) {
    // Scratch for one row's samples, cleared per sample: no allocation per sample once
    // the first samples have sized them.
    std::vector<HitRecord> hits, merged;
    std::vector<ShadedFragment> frags;
    for (int x = 0; x < p.width; ++x) {
      Vec3d acc(0, 0, 0);
      int hairSamples = 0, hairFragments = 0, sampleIndex = 0;
      double shadowSum = 0, coverageSum = 0;
      float nearest = std::numeric_limits<float>::infinity();
      // SSAA x MSAA: ssaa^2 sub-pixels, each with the standard sample pattern scaled into it.
      const int ss = std::max(1, p.ssaa);
      for (int sub = 0; sub < ss * ss; ++sub)
      for (auto& s : pattern) {
        const double ox = (double(sub % ss) + 0.5) / ss - 0.5, oy = (double(sub / ss) + 0.5) / ss - 0.5;
        double sx = (double(x) + 0.5 + ox + s[0] / (16.0 * ss)) / p.width, sy = (double(y) + 0.5 + oy + s[1] / (16.0 * ss)) / p.height;
        Vec3d dir = normalize(f + r * ((2 * sx - 1) * th * aspect) + u * ((1 - 2 * sy) * th));
        // Fragments along this sample's ray: the nearest (opaque) or all of them.
        hits.clear();
        if (p.transparency == Transparency::kAlphaToCoverage) {
          CoverContext cc;
          rtcInitIntersectContext(&cc.ctx);
          cc.ctx.filter = coverFilter;
          cc.attr = &attr;
          cc.segVertex = curves ? curveSegVertex.data() : rb.segmentVertex.data();
          cc.primDivisor = curves ? 1 : 2;
          cc.alpha = p.hairAlpha;
          cc.sampleIndex = uint32_t(sampleIndex);
          RTCRayHit rh = makeRay(c.eye, dir);
          rtcIntersect1(d.scene, &cc.ctx, &rh);
          if (cc.found) hits.push_back(cc.best);
        } else if (p.transparency == Transparency::kOpaque) {
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          RTCRayHit rh = makeRay(c.eye, dir);
          rtcIntersect1(d.scene, &ctx, &rh);
          if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID)
            hits.push_back({rh.ray.tfar, rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z});
        } else {
          CollectContext cc;
          rtcInitIntersectContext(&cc.ctx);
          cc.ctx.filter = collectFilter;
          cc.hits = &hits;
          cc.acceptMeshes = true;
          RTCRayHit rh = makeRay(c.eye, dir);
          rtcIntersect1(d.scene, &cc.ctx, &rh);
          std::sort(hits.begin(), hits.end(), hitBefore);
          // One fragment per strand crossing: hits on one strand within twice its width merge.
          merged.clear();
          for (const HitRecord& h : hits) {
            if (h.geom == 0) {
              uint32_t v = segVertex(h.prim);
              bool dup = false;
              for (auto it = merged.rbegin(); it != merged.rend(); ++it) {
                if (h.t - it->t > 2.0f * ribbonWidth(v) + 1e-6f) break;
                if (it->geom == 0 && attr[segVertex(it->prim)].x == attr[v].x) { dup = true; break; }
              }
              if (dup) continue;
            }
            merged.push_back(h);
            if (h.geom == 1) break;  // meshes are opaque: nothing behind them shows
          }
          hits.swap(merged);
        }
        Vec3d col = sh.background;
        if (p.transparency == Transparency::kOpaque || p.transparency == Transparency::kAlphaToCoverage) {
          // The nearest fragment that covers this sample (A2C: a strand covers sample k
          // with probability alpha, from a counter-based dither; coverFilter chose it).
          for (const HitRecord& h : hits) {
            double vis = 1;
            bool hair = false, mesh = false;
            col = shade(h, dir, int(x), int(y), &vis, &hair, &mesh);
            if (hair) { ++hairSamples; ++rowHair[y]; shadowSum += vis; }
            if (mesh) ++rowMesh[y];
            nearest = std::min(nearest, h.t);
            break;
          }
        } else {
          frags.clear();
          double Aacc = 0;  // fragments behind 1 - 1e-6 accumulated alpha change the colour by < 1e-6
          for (const HitRecord& h : hits) {
            if (Aacc > 1.0 - 1e-6 || (p.transparency == Transparency::kPeel && int(frags.size()) >= p.peelLayers)) break;
            double vis = 1;
            bool hair = false, mesh = false;
            Vec3d fc = shade(h, dir, int(x), int(y), &vis, &hair, &mesh);
            if (hair) { ++rowHair[y]; shadowSum += vis; ++hairFragments; }
            if (mesh) ++rowMesh[y];
            uint32_t key = h.geom == 0 ? uint32_t(attr[segVertex(h.prim)].x) : 0xFFFFFFFFu;
            frags.push_back({h.t, key, fc, hair ? p.hairAlpha : 1.0});
            Aacc += (1.0 - Aacc) * frags.back().alpha;
            nearest = std::min(nearest, h.t);
          }
          double a = 0;
          col = compositeFragments(frags, p.transparency == Transparency::kPeel ? p.peelLayers : 1 << 30, sh.background, &a);
          coverageSum += a;
        }
        ++sampleIndex;
        acc += col;
      }
      size_t px = y * size_t(p.width) + size_t(x);
      const double nSamples = double(pattern.size()) * double(std::max(1, p.ssaa) * std::max(1, p.ssaa));
      acc = acc / nSamples;
      img.rgb[3 * px] = float(acc.x);
      img.rgb[3 * px + 1] = float(acc.y);
      img.rgb[3 * px + 2] = float(acc.z);
      img.depth[px] = nearest;
      const bool composited = p.transparency == Transparency::kExact || p.transparency == Transparency::kPeel;
      img.coverage[px] = composited ? float(coverageSum / nSamples) : float(double(hairSamples) / nSamples);
      const int lit = composited ? hairFragments : hairSamples;
      img.shadow[px] = lit ? float(shadowSum / lit) : 1.0f;
    }
  });
  if (light && light->shadowMap().size > 0) {
    img.shadowMapSize = light->shadowMap().size;
    img.shadowMapDepth = light->shadowMap().depth;
    img.opacityLevels = light->shadowMap().levels;
    img.opacityCounts = light->shadowMap().counts;
  }
  if (diag) {
    diag->pixelSeconds += pixelTime.seconds();
    diag->rays += uint64_t(p.width) * p.height * pattern.size() * uint64_t(std::max(1, p.ssaa) * std::max(1, p.ssaa));
    for (int y = 0; y < p.height; ++y) { diag->hairHits += rowHair[y]; diag->meshHits += rowMesh[y]; }
  }
  return img;
}

struct LightView::Impl {
  ShadowParams sp;
  Vec3d Ld;
  const std::vector<Vec4f>& attr;
  Device d;
  Ribbons ribbons;
  MergedMesh meshes;
  ShadowMap smap;
  Impl(const ShadowParams& s, const Vec3d& l, const std::vector<Vec4f>& a) : sp(s), Ld(normalize(l)), attr(a) {}
};

LightView::LightView(const ShadowParams& sp, const Vec3d& towardLight, const std::vector<Vec4f>& posWidth,
                     const std::vector<Vec4f>& tan, const std::vector<Vec4f>& attr, const std::vector<uint32_t>& offsets,
                     const std::vector<TriMesh>& meshes, const std::string& isa, bool buildDepthMap)
    : impl_(std::make_unique<Impl>(sp, towardLight, attr)) {
  Impl& I = *impl_;
  const Vec3d& Ld = I.Ld;
  I.d.dev = sharedDevice(deviceConfig(isa));
  rtcGetDeviceError(I.d.dev);
  I.meshes = mergeMeshes(meshes);
  Bounds3d box;
  box.grow(posWidth);
  box.grow(I.meshes.vertices);
  const Vec3d lo = box.lo, hi = box.hi;
  const Vec3d centre = (lo + hi) * 0.5;
  const double radius = std::max(length(hi - lo) * 0.5, 1e-6) * 1.01;
  expandRibbons(posWidth, tan, offsets, centre + Ld * (radius * 1e6), &I.ribbons);
  I.d.scene = rtcNewScene(I.d.dev);
  rtcSetSceneFlags(I.d.scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
  rtcSetSceneBuildQuality(I.d.scene, RTC_BUILD_QUALITY_MEDIUM);
  attachTriangles(I.d.dev, I.d.scene, 0, I.ribbons.vertices, I.ribbons.triangles);
  attachTriangles(I.d.dev, I.d.scene, 1, I.meshes.vertices, I.meshes.triangles);
  rtcCommitScene(I.d.scene);
  check(I.d.dev, "light scene build");
  if (!buildDepthMap) return;
  ShadowMap& smap = I.smap;
  Vec3d ref = std::abs(Ld.y) < 0.9 ? Vec3d(0, 1, 0) : Vec3d(1, 0, 0);
  Vec3d ex = normalize(cross(ref, Ld)), ey = cross(Ld, ex);
  smap.size = sp.mapSize;
  smap.dir = -Ld;
  smap.du = ex * (2 * radius / sp.mapSize);
  smap.dv = ey * (2 * radius / sp.mapSize);
  smap.origin = centre + Ld * radius - (ex + ey) * radius;
  const size_t texels = size_t(sp.mapSize) * size_t(sp.mapSize);
  smap.depth.assign(texels, std::numeric_limits<float>::infinity());
  RTCScene scene = I.d.scene;
  const bool opacity = sp.method == ShadowMethod::kOsm || sp.method == ShadowMethod::kDom;
  // Opacity maps need every strand crossing per texel (de-duplicated as for transmittance).
  std::vector<std::vector<float>> crossings(opacity ? texels : 0);
  if (opacity) smap.meshDepth.assign(texels, std::numeric_limits<float>::infinity());
  parallelFor(size_t(sp.mapSize), [&](size_t j) {
    for (int i = 0; i < sp.mapSize; ++i) {
      const size_t t = j * size_t(sp.mapSize) + size_t(i);
      Vec3d o = smap.origin + smap.du * (i + 0.5) + smap.dv * (double(j) + 0.5);
      if (!opacity) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh = makeRay(o, smap.dir);
        rtcIntersect1(scene, &ctx, &rh);
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) smap.depth[t] = rh.ray.tfar;
        continue;
      }
      std::vector<HitRecord> hits;
      CollectContext cc;
      rtcInitIntersectContext(&cc.ctx);
      cc.ctx.filter = collectFilter;
      cc.hits = &hits;
      RTCRayHit rh = makeRay(o, smap.dir);
      rtcIntersect1(scene, &cc.ctx, &rh);
      std::sort(hits.begin(), hits.end(), [](const HitRecord& a, const HitRecord& b) { return a.t != b.t ? a.t < b.t : a.prim < b.prim; });
      std::vector<std::pair<uint32_t, float>> seen;  // strand, last t
      for (const HitRecord& h : hits) {
        if (h.geom == 1) { smap.meshDepth[t] = h.t; break; }  // a mesh is opaque: nothing behind counts
        uint32_t v = I.ribbons.segmentVertex[h.prim / 2];
        uint32_t strand = uint32_t(I.attr[v].x);
        float w = length(I.ribbons.vertices[2 * v + 1].xyz() - I.ribbons.vertices[2 * v].xyz());
        bool dup = false;
        for (auto& sv : seen)
          if (sv.first == strand && h.t - sv.second < 2.0f * w + 1e-6f) { dup = true; sv.second = h.t; }
        if (dup) continue;
        seen.push_back({strand, h.t});
        crossings[t].push_back(h.t);
      }
      smap.depth[t] = crossings[t].empty() ? smap.meshDepth[t] : std::min(crossings[t][0], smap.meshDepth[t]);
    }
  }, 4);
  if (!opacity) return;
  const int L = sp.method == ShadowMethod::kOsm ? std::max(1, sp.osmSlices) : std::max(1, sp.domLayers);
  smap.levels = L;
  smap.counts.assign(texels * size_t(L + 1), 0.0f);
  if (sp.method == ShadowMethod::kOsm) {
    float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
    for (auto& c : crossings)
      for (float z : c)
        if (std::isfinite(z)) { zmin = std::min(zmin, z); zmax = std::max(zmax, z); }
    if (!std::isfinite(zmin)) zmin = zmax = 0;
    smap.sliceDepth.resize(size_t(L + 1));
    for (int k = 0; k <= L; ++k) smap.sliceDepth[size_t(k)] = zmin + (zmax - zmin) * float(k) / float(L);
  } else {
    smap.firstDepth.assign(texels, std::numeric_limits<float>::infinity());
  }
  parallelFor(texels, [&](size_t t) {
    const auto& c = crossings[t];
    if (sp.method == ShadowMethod::kDom && !c.empty()) smap.firstDepth[t] = c[0];
    for (int k = 0; k <= L; ++k) {
      double b = sp.method == ShadowMethod::kOsm ? double(smap.sliceDepth[size_t(k)])
                                                 : (c.empty() ? 0.0 : double(c[0]) + k * sp.domSpacing);
      float n = 0;
      for (float z : c) n += double(z) <= b ? 1.0f : 0.0f;
      smap.counts[t * size_t(L + 1) + size_t(k)] = n;
    }
  }, 256);
}

LightView::~LightView() = default;

const ShadowMap& LightView::shadowMap() const { return impl_->smap; }

double LightView::visibility(const Vec3d& p, uint32_t selfStrand, double selfWidth) const {
  switch (impl_->sp.method) {
    case ShadowMethod::kPcf: return impl_->smap.visibility(p, impl_->sp);
    case ShadowMethod::kOsm:
    case ShadowMethod::kDom: return impl_->smap.opacityVisibility(p, impl_->sp, selfWidth > 0.0);
    default: return transmittance(p, selfStrand, selfWidth);
  }
}

double LightView::transmittance(const Vec3d& pt, uint32_t selfStrand, double selfWidth) const {
  const Impl& I = *impl_;
  // Per-thread scratch, cleared per ray (no allocation per shading point).
  struct Crossing { uint32_t strand; float t; float width; };
  thread_local std::vector<HitRecord> hits;
  thread_local std::vector<uint32_t> distinct;
  thread_local std::vector<Crossing> crossings;
  hits.clear();
  distinct.clear();
  crossings.clear();
  CollectContext cc;
  rtcInitIntersectContext(&cc.ctx);
  cc.ctx.filter = collectFilter;
  cc.hits = &hits;
  cc.distinct = &distinct;
  // Stop once the transmittance is certainly below 1e-6: distinct strands are at most the
  // crossings, so (1 - a)^distinct bounds it from above.
  const double a = std::clamp(I.sp.opacity, 0.0, 1.0);
  cc.stopAfter = a <= 0 ? 0 : a >= 1 ? 1 : int(std::ceil(std::log(1e-6) / std::log(1.0 - a)));
  cc.ribbons = &I.ribbons;
  cc.attr = &I.attr;
  cc.selfStrand = selfStrand;
  RTCRayHit rh = makeRay(pt + I.Ld * I.sp.rayOffset, I.Ld);
  rtcOccluded1(I.d.scene, &cc.ctx, &rh.ray);
  if (cc.stopped) return 0.0;  // below 1e-6 (documented cutoff of the truth)
    // Strand crossings: hits on one strand closer than twice its width are one crossing
    // (shared ribbon edges and split triangles report the same crossing more than once).
    for (auto& h : hits) {
      if (h.geom == 1) return 0.0;  // a mesh is opaque
      uint32_t v = I.ribbons.segmentVertex[h.prim / 2];
      uint32_t strand = uint32_t(I.attr[v].x);
      float w = length(I.ribbons.vertices[2 * v + 1].xyz() - I.ribbons.vertices[2 * v].xyz());
      if (strand == selfStrand && double(h.t) < 4 * std::max(selfWidth, double(w))) continue;
      crossings.push_back({strand, h.t, w});
    }
    std::sort(crossings.begin(), crossings.end(),
              [](const Crossing& a, const Crossing& b) { return a.strand != b.strand ? a.strand < b.strand : a.t < b.t; });
    int n = 0;
    for (size_t k = 0; k < crossings.size(); ++k) {
      if (k > 0 && crossings[k].strand == crossings[k - 1].strand &&
          crossings[k].t - crossings[k - 1].t < 2.0f * crossings[k].width + 1e-6f)
        continue;
      ++n;
    }
  return std::pow(1.0 - I.sp.opacity, double(n));
}

}  // namespace hairref
