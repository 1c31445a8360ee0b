// The only translation unit that includes Embree (compile time, TOOLCHAIN.md).
#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/parallel.h"
#include "render/render.h"

namespace hairref {

namespace {
struct Device {
  RTCDevice dev = nullptr;
  RTCScene scene = nullptr;
  ~Device() {
    if (scene) rtcReleaseScene(scene);
    if (dev) rtcReleaseDevice(dev);
  }
};
void check(RTCDevice d, const char* what) {
  RTCError e = rtcGetDeviceError(d);
  if (e != RTC_ERROR_NONE) throw Error(cat("embree: ", what, " failed with error code ", int(e)));
}
}  // namespace

ImageF renderFrame(const RenderParams& p, const Ribbons& rb, const std::vector<Vec4f>& tan,
                   const std::vector<Vec4f>& attr, const std::vector<TriMesh>& meshes, RenderDiagnostics* diag) {
  const auto& pattern = standardSamplePattern(p.samples);
  if (pattern.empty()) throw Error(cat("render: ", p.samples, " samples per pixel is not a D3D11 standard pattern (1, 2, 4, 8, 16)"));
  Device d;
  std::string cfg = "verbose=0" + (p.embreeIsa.empty() || p.embreeIsa == "native" ? std::string() : ",isa=" + p.embreeIsa);
  d.dev = rtcNewDevice(cfg.c_str());
  if (!d.dev) throw Error("embree: cannot create a device with config '" + cfg + "'");
  if (diag) diag->embreeConfig = cfg;
  d.scene = rtcNewScene(d.dev);
  rtcSetSceneFlags(d.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(d.scene, RTC_BUILD_QUALITY_MEDIUM);

  // Geometry 0: hair ribbons (shared buffers, float3 read with stride 16 from float4).
  if (!rb.triangles.empty()) {
    RTCGeometry g = rtcNewGeometry(d.dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, rb.vertices.data(), 0, sizeof(Vec4f),
                               rb.vertices.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, rb.triangles.data(), 0,
                               sizeof(std::array<uint32_t, 3>), rb.triangles.size());
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(d.scene, g, 0);
    rtcReleaseGeometry(g);
  }
  // Geometry 1: every mesh concatenated (padded float4 copy: Embree reads 16 bytes).
  std::vector<Vec4f> mv;
  std::vector<std::array<uint32_t, 3>> mt;
  for (auto& m : meshes) {
    uint32_t base = uint32_t(mv.size());
    for (auto& v : m.positions) mv.push_back(Vec4f(v, 0.0f));
    for (auto& t : m.triangles) mt.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  if (!mt.empty()) {
    RTCGeometry g = rtcNewGeometry(d.dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, mv.data(), 0, sizeof(Vec4f), mv.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, mt.data(), 0, sizeof(std::array<uint32_t, 3>),
                               mt.size());
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(d.scene, g, 1);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(d.scene);
  check(d.dev, "scene build");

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
  std::vector<uint64_t> rowHair(p.height, 0), rowMesh(p.height, 0);

  parallelFor(size_t(p.height), [&](size_t y) {
    for (int x = 0; x < p.width; ++x) {
      Vec3d acc(0, 0, 0);
      int hairSamples = 0;
      float nearest = std::numeric_limits<float>::infinity();
      for (auto& s : pattern) {
        double sx = (double(x) + 0.5 + s[0] / 16.0) / p.width, sy = (double(y) + 0.5 + s[1] / 16.0) / p.height;
        Vec3d dir = normalize(f + r * ((2 * sx - 1) * th * aspect) + u * ((1 - 2 * sy) * th));
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh{};
        rh.ray.org_x = float(c.eye.x); rh.ray.org_y = float(c.eye.y); rh.ray.org_z = float(c.eye.z);
        rh.ray.dir_x = float(dir.x); rh.ray.dir_y = float(dir.y); rh.ray.dir_z = float(dir.z);
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.mask = 0xFFFFFFFFu;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(d.scene, &ctx, &rh);
        Vec3d col = sh.background;
        if (rh.hit.geomID == 0) {
          uint32_t seg = rh.hit.primID / 2;
          double t = (rh.hit.primID % 2 == 0) ? rh.hit.v : double(rh.hit.u) + double(rh.hit.v);
          uint32_t i = rb.segmentVertex[seg];
          Vec3d T = normalize(lerp(Vec3d(tan[i].xyz()), Vec3d(tan[i + 1].xyz()), t));
          KajiyaKay kk = kajiyaKay(T, L, -dir, sh.specPower);
          double rootShade = 0.75 + 0.25 * double(attr[i].z);  // slightly darker near the root
          col = mul(sh.hairColor, p.light.color) * ((sh.ka + sh.kd * kk.diffuse) * rootShade) + p.light.color * (sh.ks * kk.specular);
          ++hairSamples;
          ++rowHair[y];
        } else if (rh.hit.geomID == 1) {
          Vec3d n = normalize(Vec3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
          if (dot(n, dir) > 0) n = -n;
          double lam = std::max(0.0, dot(n, L));
          col = mul(sh.meshColor, p.light.color) * (sh.ka + sh.kd * lam);
          ++rowMesh[y];
        }
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) nearest = std::min(nearest, rh.ray.tfar);
        acc += col;
      }
      size_t px = y * size_t(p.width) + size_t(x);
      acc = acc / double(pattern.size());
      img.rgb[3 * px] = float(acc.x);
      img.rgb[3 * px + 1] = float(acc.y);
      img.rgb[3 * px + 2] = float(acc.z);
      img.depth[px] = nearest;
      img.coverage[px] = float(hairSamples) / float(pattern.size());
    }
  });
  if (diag) {
    diag->rays += uint64_t(p.width) * p.height * pattern.size();
    for (int y = 0; y < p.height; ++y) { diag->hairHits += rowHair[y]; diag->meshHits += rowMesh[y]; }
  }
  return img;
}

}  // namespace hairref
