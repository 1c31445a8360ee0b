#include "render/sdk11_render.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace hairref::sdk11 {

namespace {

constexpr size_t kTrianglesPerDraw = 1u << 18;  // the hair goes to the rasterizer in draws of this many

float hlslPow(float x, float y) { return std::exp2(y * std::log2(x)); }
Vec3f crossf(const Vec3f& a, const Vec3f& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
float saturate(float x) { return std::clamp(x, 0.0f, 1.0f); }

Vec4f lerp4(const Vec4f& a, const Vec4f& b, float t) {
  return {a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t};
}

// samAniso's Sample (implicit LOD): the major axis of the texel-space footprint split in
// N = min(ceil(major / minor), 16) taps, each trilinear at log2(major / N). D3D11 leaves
// anisotropic filtering implementation-defined; this is the textbook form.
Vec4f sampleAniso(const std::vector<Image8>& levels, Vec2f uv, const std::array<float, 4>& d) {
  if (levels.empty()) return {1, 1, 1, 1};
  const float W = float(levels[0].width), H = float(levels[0].height);
  const float ax = d[0] * W, ay = d[1] * H, bx = d[2] * W, by = d[3] * H;
  const float la = std::sqrt(ax * ax + ay * ay), lb = std::sqrt(bx * bx + by * by);
  const float major = std::max(la, lb), minor = std::min(la, lb);
  const int n = minor > 0.0f ? std::clamp(int(std::ceil(major / minor)), 1, 16) : (major > 0.0f ? 16 : 1);
  const float lod = std::clamp(major > 0.0f ? std::log2(major / float(n)) : 0.0f, 0.0f, float(levels.size() - 1));
  const int l0 = int(std::floor(lod)), l1 = std::min(l0 + 1, int(levels.size()) - 1);
  const float ft = lod - float(l0);
  const float du = (la >= lb ? d[0] : d[2]), dv = (la >= lb ? d[1] : d[3]);
  Vec4f acc(0, 0, 0, 0);
  for (int k = 0; k < n; ++k) {
    const float s = (float(k) + 0.5f) / float(n) - 0.5f;
    const Vec2f p{uv.x + du * s, uv.y + dv * s};
    const Vec4f c = lerp4(sampleLinearWrap(&levels[size_t(l0)], p), sampleLinearWrap(&levels[size_t(l1)], p), ft);
    acc = Vec4f(acc.x + c.x, acc.y + c.y, acc.z + c.z, acc.w + c.w);
  }
  const float inv = 1.0f / float(n);
  return {acc.x * inv, acc.y * inv, acc.z * inv, acc.w * inv};
}

// PCF_FILTER: W x W SampleCmpLevelZero taps (COMPARISON_MIN_MAG_LINEAR, clamp, LESS_EQUAL)
// starting (W - 1) / 2 texels before the point, with the 0.3 bias.
float pcfFilter(const std::vector<float>& map, int size, float u, float v, float d, int W) {
  d -= 0.3f;
  const float texel = 1.0f / float(size);
  u -= (float(W - 1) / 2.0f) * texel;
  v -= (float(W - 1) / 2.0f) * texel;
  auto cmp = [&](int i, int j) {
    i = std::clamp(i, 0, size - 1);
    j = std::clamp(j, 0, size - 1);
    return d <= map[size_t(j) * size_t(size) + size_t(i)] ? 1.0f : 0.0f;
  };
  float lit = 0.0f;
  for (int i = 0; i < W; ++i)
    for (int j = 0; j < W; ++j) {
      const float tx = (u + float(i) * texel) * float(size) - 0.5f, ty = (v + float(j) * texel) * float(size) - 0.5f;
      const float fx = std::floor(tx), fy = std::floor(ty);
      const int x0 = int(fx), y0 = int(fy);
      const float ax = tx - fx, ay = ty - fy;
      const float top = cmp(x0, y0) + (cmp(x0 + 1, y0) - cmp(x0, y0)) * ax;
      const float bottom = cmp(x0, y0 + 1) + (cmp(x0 + 1, y0 + 1) - cmp(x0, y0 + 1)) * ax;
      lit += top + (bottom - top) * ay;
    }
  return lit * (1.0f / float(W * W));
}

}  // namespace

const HairShadingParameters& hairShadingPreset(int i) {
  static const HairShadingParameters presets[3] = {
      {0.4f, 0.3f, 1.0f, 0.3f, 6.0f, 6.0f, 0.2f, 600.0f, {111 / 255.0f, 77 / 255.0f, 42 / 255.0f, 1.0f}},
      {0.3f, 0.4f, 0.6f, 0.2f, 30.0f, 15.0f, 0.2f, 600.0f, {132 / 255.0f, 106 / 255.0f, 79 / 255.0f, 1.0f}},
      {0.4f, 0.4f, 0.8f, 0.2f, 60.0f, 15.0f, 0.1f, 600.0f, {255 / 255.0f, 75 / 255.0f, 4 / 255.0f, 1.0f}}};
  if (i < 0 || i > 2) throw Error(cat("sdk11 render: hair shading preset ", i, " (0 blond, 1 brown, 2 red)"));
  return presets[i];
}

Float4x4 lookAtLH(const Vec3f& eye, const Vec3f& at, const Vec3f& up) {
  const Vec3f z = d3dxNormalize(at - eye);
  const Vec3f x = d3dxNormalize(crossf(up, z));
  const Vec3f y = crossf(z, x);
  Float4x4 m;
  m.m = {{{x.x, y.x, z.x, 0}, {x.y, y.y, z.y, 0}, {x.z, y.z, z.z, 0}, {-dot(x, eye), -dot(y, eye), -dot(z, eye), 1}}};
  return m;
}

Float4x4 perspectiveFovLH(float fovY, float aspect, float zn, float zf) {
  const float ys = 1.0f / std::tan(fovY / 2), xs = ys / aspect;
  Float4x4 m;
  m.m = {{{xs, 0, 0, 0}, {0, ys, 0, 0}, {0, 0, zf / (zf - zn), 1}, {0, 0, -zn * zf / (zf - zn), 0}}};
  return m;
}

Float4x4 orthoLH(float w, float h, float zn, float zf) {
  Float4x4 m;
  m.m = {{{2 / w, 0, 0, 0}, {0, 2 / h, 0, 0}, {0, 0, 1 / (zf - zn), 0}, {0, 0, zn / (zn - zf), 1}}};
  return m;
}

LightMatrices updateLightMatrices(const Vec3f& lightEye, const Vec3f& c, float e) {
  LightMatrices L;
  Float4x4 t;
  t.m[3] = {-c.x, -c.y, -c.z, 1};
  const Float4x4 worldView = multiply(t, lookAtLH(lightEye, Vec3f(0, 0, 0), Vec3f(0, 1, 0)));
  Vec3f lo(FLT_MAX, FLT_MAX, FLT_MAX), hi(-FLT_MAX, -FLT_MAX, -FLT_MAX);
  for (int k = 0; k < 8; ++k) {
    const Vec3f corner(c.x + ((k & 1) ? e : -e), c.y + ((k & 2) ? e : -e), c.z + ((k & 4) ? e : -e));
    const Vec3f q = mulPointHost(corner, worldView);
    lo = Vec3f(std::min(lo.x, q.x), std::min(lo.y, q.y), std::min(lo.z, q.z));
    hi = Vec3f(std::max(hi.x, q.x), std::max(hi.y, q.y), std::max(hi.z, q.z));
  }
  const float w = 2 * std::max(std::fabs(lo.x), std::fabs(hi.x)), h = 2 * std::max(std::fabs(lo.y), std::fabs(hi.y));
  const Float4x4 proj = orthoLH(w, h, lo.z, hi.z);
  L.mLightView = worldView;
  L.mLightViewProj = multiply(worldView, proj);
  Float4x4 clip2tex;
  clip2tex.m = {{{0.5f, 0, 0, 0}, {0, -0.5f, 0, 0}, {0, 0, 1, 0}, {0.5f, 0.5f, 0, 1}}};
  L.mLightViewProjClip2Tex = multiply(L.mLightViewProj, clip2tex);
  const Float4x4 inv = inverse(L.mLightViewProj);
  L.lightCenter = mulPointHost(Vec3f(0, 0, 0.5f), inv);
  L.vLightDir = d3dxNormalize(mulPointHost(Vec3f(0, 0, 1), inv) - L.lightCenter);
  return L;
}

float shadowPCF(const std::vector<float>& map, int size, float u, float v, float z) {
  const int i0 = int(std::floor(u * float(size))), j0 = int(std::floor(v * float(size)));
  float shadow = 0.0f;
  for (int dx = -5; dx <= 5; dx += 2)
    for (int dy = -5; dy <= 5; dy += 2) {
      const int i = std::clamp(i0 + dx, 0, size - 1), j = std::clamp(j0 + dy, 0, size - 1);
      const float z0 = map[size_t(j) * size_t(size) + size_t(i)];
      // exp(x) as fxc lowers it, exp2(x log2(e)); / 36 as a multiply by its reciprocal.
      shadow += z >= z0 ? 1.0f - std::exp2((-8.0f * std::max(z - z0, 0.0f)) * 1.44269504f) : 0.0f;
    }
  return shadow * (1.0f / 36.0f);
}

Vec4f renderPS(const HairShadingParameters& p, const Sdk11Textures& tx, const StrandVariables& sv, const Vec3f& Tin, float texX,
               float texY, const std::array<float, 4>& dTex, float shadow, Vec2f scalp, int32_t ID, const Vec3f& V, const Vec3f& L) {
  float ksP = p.ksP, ksS = p.ksS, kd = p.kd, ka = p.ka;
  const Vec4f baseColor = sampleLinearWrap(tx.hairTexture, scalp);
  const Vec4f specColor((p.specColor[0] + baseColor.x) * 0.5f, (p.specColor[1] + baseColor.y) * 0.5f,
                        (p.specColor[2] + baseColor.z) * 0.5f, (p.specColor[3] + baseColor.w) * 0.5f);
  const auto& tj = sv.g_TangentJitter[size_t(ID) & 1023];
  Vec3f out = baseColor.xyz();
  Vec4f hairSpecTex = tx.hairSpecMaps ? sampleAniso((*tx.hairSpecMaps)[size_t(ID) & 3], {texX, texY}, dTex) : Vec4f(1, 1, 1, 1);
  const Vec4f specNoise = sampleLinearWrap(tx.specularNoise, {texX, texY});
  hairSpecTex.x = hairSpecTex.x + 0.5f;
  kd *= hairSpecTex.x;
  if (texY < 0.025f) {
    kd *= 0.75f;
    ka *= 0.75f;
    ksP *= 0.75f;
    ksS *= 0.75f;
  }
  Vec3f T = Tin;
  const Vec3f sideVec = normalize3(crossf(V, T));
  const Vec3f N = normalize3(crossf(T, sideVec));
  T = T + N * (hairSpecTex.x - 0.5f) * 0.2f;
  T = normalize3(T);
  Vec3f TP = T;
  TP = TP + N * (0.3f * tj[0]);
  TP = TP + N * (specNoise.x - 0.5f) * 0.1f;
  TP = normalize3(TP);
  Vec3f TS = T;
  TS = TS + N * (-0.3f + 0.4f * tj[1]);
  TS = TS + N * (specNoise.x - 0.5f) * 0.1f;
  TS = normalize3(TS);
  const float TdotL = dot(T, L), sinTL = std::sqrt(1 - TdotL * TdotL);
  const float TPdotL = dot(TP, L), sinTPL = std::sqrt(1 - TPdotL * TPdotL);
  const float TPdotE = dot(TP, V), sinTPE = std::sqrt(1 - TPdotE * TPdotE);
  const float TSdotL = dot(TS, L), sinTSL = std::sqrt(1 - TSdotL * TSdotL);
  const float TSdotE = dot(TS, V), sinTSE = std::sqrt(1 - TSdotE * TSdotE);
  const float lightDiffuse = 1 - shadow;
  const float lightSpec = hlslPow(lightDiffuse, 2);
  const float specPrimary = std::fabs(TPdotL * TPdotE + sinTPL * sinTPE);
  const float primary = lightSpec * (ksP * hlslPow(specPrimary, p.specPowerPrimary));
  const float secondary = lightSpec * (ksS * hlslPow(std::fabs(TSdotL * TSdotE + sinTSL * sinTSE), p.specPowerSecondary));
  const float sparkles = lightSpec * (p.ksP_sparkles * hlslPow(specPrimary, p.specPowerPrimarySparkles));
  const float kdSin = kd * sinTL;
  out = Vec3f((((ka * out.x + lightDiffuse * (kdSin * out.x)) + primary) + secondary * specColor.x) + sparkles,
              (((ka * out.y + lightDiffuse * (kdSin * out.y)) + primary) + secondary * specColor.y) + sparkles,
              (((ka * out.z + lightDiffuse * (kdSin * out.z)) + primary) + secondary * specColor.z) + sparkles);
  return {out.x, out.y, out.z, 1.0f};
}

Sdk11Frame renderSdk11Frame(const Sdk11RenderParams& p, const Sdk11Scene& sc) {
  Sdk11Frame fr;
  fr.width = p.width;
  fr.height = p.height;
  const InterpolatedHair& hair = *sc.hair;
  const StrandVariables& sv = *sc.vars;
  const HairShadingParameters& shade = hairShadingPreset(p.preset);
  // The frame's constants: the eye and light as the hair sees them (z-mirrored by the
  // inverse InitialTotalTransform), g_Center, the light box.
  const Float4x4 worldToHair = inverse(sc.hairToWorld);
  const Vec3f eyeHair = mulPointHost(p.eye, worldToHair);  // TransformedEyePosition
  const auto& T = sc.lightBoxTransform.m;
  const Vec3f center(T[3][0], T[3][1], T[3][2]);            // g_Center as OnFrameMove used it
  const LightMatrices light = updateLightMatrices(p.lightEye, center, sc.maxHairLength + sc.scalpMaxRadius);
  Float4x4 rotScale = worldToHair;
  rotScale.m[3] = {0, 0, 0, 1};
  const Vec3f lightDirHair = d3dxNormalize(mulPointHost(light.vLightDir, rotScale));  // vLightDirObjectSpace
  const Float4x4 view = lookAtLH(p.eye, p.at, Vec3f(0, 1, 0));
  const Float4x4 viewProj = multiply(view, perspectiveFovLH(p.fovY, float(p.width) / float(p.height), p.zNear, p.zFar));
  const Float4x4 faceViewProj = multiply(sc.totalTransform, viewProj);
  const Float4x4 hairToLightWorld = p.fixShadowMirror ? Float4x4::identity() : sc.hairToWorld;

  // InterpolateGS: four corners per segment facing `eye`; the corners pass through `toClip`.
  std::vector<uint32_t> segments;  // each segment's first vertex
  for (uint32_t s = 0; s < hair.strandCount(); ++s)
    for (uint32_t i = hair.offsets[s]; i + 1 < hair.offsets[s + 1]; ++i) segments.push_back(i);
  auto ribbonCorners = [&](uint32_t i, const Vec3f& eye, std::array<Vec3f, 4>* c) {
    const InterpolatedVertex &a = hair.vertices[i], &b = hair.vertices[i + 1];
    const float width = sv.g_StrandSizes[size_t(a.ID) & 1023] * 0.95f;  // g_widthMulGS
    const Vec3f tangent = normalize3(b.Position - a.Position);
    const Vec3f sideVec = normalize3(crossf(eye - a.Position, tangent));
    const Vec3f w0 = sideVec * 0.5f * width * a.width, w1 = sideVec * 0.5f * width * b.width;
    *c = {a.Position - w0, a.Position + w0, b.Position - w1, b.Position + w1};
  };
  constexpr std::array<int, 6> kStrip = {0, 1, 2, 2, 1, 3};  // the strip's triangles (0 1 2), (2 1 3)

  // ---- shadow map (hair, then the face)
  const int S = p.shadowMapSize;
  RenderTarget shadowRt(S, S, 1, false, true);
  shadowRt.clear({0, 0, 0, 0}, FLT_MAX, 1.0f);
  fr.hairShadow.assign(hair.vertices.size(), 0.0f);
  if (p.shadows && sc.shadowMapPass) {
    Sdk11ShadowPass pass;
    pass.hair = &hair;
    pass.vars = &sv;
    pass.segments = &segments;
    pass.face = sc.face && p.face ? sc.face : nullptr;
    pass.hairToLightWorld = hairToLightWorld;
    pass.totalTransform = sc.totalTransform;
    pass.light = light;
    pass.size = S;
    sc.shadowMapPass(pass, &shadowRt.value, &fr.hairShadow);
  } else if (p.shadows) {
    DrawState st;
    st.attributes = 1;
    const PixelShader depthPS = [](const PixelInput& in) { return Vec4f(in.attr[0], 0, 0, 0); };  // RenderDepthPSSmall
    for (size_t first = 0; first < segments.size(); first += kTrianglesPerDraw / 2) {
      const size_t n = std::min(segments.size() - first, kTrianglesPerDraw / 2);
      std::vector<RasterVertex> v(n * 6);
      parallelFor(n, [&](size_t k) {
        std::array<Vec3f, 4> c;
        ribbonCorners(segments[first + k], light.lightCenter, &c);
        for (int q = 0; q < 6; ++q) {
          const Vec3f pos = mulPoint(c[size_t(kStrip[size_t(q)])], hairToLightWorld);
          RasterVertex& r = v[6 * k + size_t(q)];
          r.clip = mulPoint4(pos, light.mLightViewProj);
          r.attr[0] = mulPoint4(pos, light.mLightView).z;
        }
      }, 1024);
      const DrawStats d = drawTriangles(shadowRt, st, v, depthPS);
      fr.shadowDraw.triangles += d.triangles;
      fr.shadowDraw.samplesWritten += d.samplesWritten;
    }
    if (sc.face && p.face) {
      std::vector<RasterVertex> v;
      for (const auto& tri : sc.face->triangles)
        for (uint32_t idx : tri) {
          const Vec3f w = mulPoint(sc.face->positions[idx], sc.totalTransform);
          RasterVertex r;
          r.clip = mulPoint4(w, light.mLightViewProj);
          r.attr[0] = mulPoint4(w, light.mLightView).z;
          v.push_back(r);
        }
      drawTriangles(shadowRt, st, v, depthPS);
    }
    // ShadowPCF per hair vertex (SHADOWS_VS).
    parallelFor(hair.vertices.size(), [&](size_t i) {
      const Vec3f pos = mulPoint(hair.vertices[i].Position, hairToLightWorld);
      const Vec4f tc = mulPoint4(pos, light.mLightViewProjClip2Tex);
      fr.hairShadow[i] = shadowPCF(shadowRt.value, S, tc.x, tc.y, mulPoint4(pos, light.mLightView).z);
    }, 4096);
  }
  fr.shadowMap = shadowRt.value;

  // ---- the main pass
  const float planeR = 30.0f, planeH = -10.0f;  // CreatePlane(30, -10)
  const Vec3f q[4] = {{-planeR, planeH, planeR}, {planeR, planeH, planeR}, {planeR, planeH, -planeR}, {-planeR, planeH, -planeR}};
  const std::array<Vec3f, 6> floorVertices = {q[0], q[1], q[2], q[0], q[2], q[3]};
  const Vec3f lightPos = center - light.vLightDir;  // vLightPos
  const Vec3f V = normalize3(eyeHair - Vec3f(1, 1, 1));  // RenderPS's constant view vector
  const bool drawFace = sc.face && p.face, drawScalp = sc.scalp && p.face;
  if (sc.mainPass) {
    Sdk11MainPass mp;
    mp.params = &p;
    mp.shading = &shade;
    mp.textures = &sc.textures;
    mp.hair = &hair;
    mp.vars = &sv;
    mp.segments = &segments;
    mp.hairShadow = &fr.hairShadow;
    mp.shadowMap = &fr.shadowMap;
    mp.face = drawFace ? sc.face : nullptr;
    mp.scalp = drawScalp ? sc.scalp : nullptr;
    mp.floor = p.floor;
    mp.floorVertices = floorVertices;
    mp.viewProj = viewProj;
    mp.faceViewProj = faceViewProj;
    mp.totalTransform = sc.totalTransform;
    mp.light = light;
    mp.eyeHair = eyeHair;
    mp.viewVector = V;
    mp.lightDirHair = lightDirHair;
    mp.lightPos = lightPos;
    sc.mainPass(mp, &fr.pixels, &fr.hairCoverage);
    return fr;
  }
  RenderTarget rt(p.width, p.height, p.samples, true, false);
  rt.clear({0.3176f, 0.3176f, 0.3176f, 0.0f}, 0, 1.0f);
  auto lit = [&](const Vec3f& w, int W) {
    if (!p.shadows) return 1.0f;
    const Vec4f tc = mulPoint4(w, light.mLightViewProjClip2Tex);
    return pcfFilter(shadowRt.value, S, tc.x, tc.y, mulPoint4(w, light.mLightView).z, W);
  };
  // The meshes' vertices: clip position, world position, normal, uv (MeshVS / MeshVSShadows).
  auto meshVertices = [&](const TriMesh& m) {
    std::vector<RasterVertex> v;
    for (const auto& tri : m.triangles)
      for (uint32_t idx : tri) {
        RasterVertex r;
        const Vec3f pos = m.positions[idx];
        r.clip = mulPoint4(pos, faceViewProj);
        const Vec3f w = mulPoint(pos, sc.totalTransform);
        const Vec3f n = m.normals.empty() ? Vec3f(0, 0, 1) : normalize3(m.normals[idx]);
        const Vec2f uv = m.uvs.empty() ? Vec2f{0, 0} : m.uvs[idx];
        r.attr = {w.x, w.y, w.z, n.x, n.y, n.z, uv.x, uv.y};
        v.push_back(r);
      }
    return v;
  };
  const std::vector<RasterVertex> faceVerts = drawFace ? meshVertices(*sc.face) : std::vector<RasterVertex>{};
  const std::vector<RasterVertex> scalpVerts = drawScalp ? meshVertices(*sc.scalp) : std::vector<RasterVertex>{};
  {
    // RenderMeshDepthPass: the face and the scalp into depth only (Less, writes).
    DrawState st;
    st.colorWrite = false;
    const PixelShader none = [](const PixelInput&) { return Vec4f(0, 0, 0, 0); };
    if (drawFace) drawTriangles(rt, st, faceVerts, none);
    if (drawScalp) drawTriangles(rt, st, scalpVerts, none);
  }
  if (p.floor) {
    // PSDrawPlane: white x (the per-vertex light vector, interpolated and renormalized,
    // against the normal) x 16 x 16 PCF, alpha included.
    std::vector<RasterVertex> v;
    for (const Vec3f& c : floorVertices) {
      RasterVertex rv;
      rv.clip = mulPoint4(c, viewProj);
      const Vec3f toLight = normalize3(lightPos - c);
      rv.attr = {c.x, c.y, c.z, toLight.x, toLight.y, toLight.z, 0, 0};
      v.push_back(rv);
    }
    DrawState st;
    st.attributes = 6;
    fr.floorDraw = drawTriangles(rt, st, v, [&](const PixelInput& in) {
      const Vec3f w(in.attr[0], in.attr[1], in.attr[2]), toLight(in.attr[3], in.attr[4], in.attr[5]);
      const float c = dot(Vec3f(0, 1, 0), normalize3(toLight)) * lit(w, 16);
      return Vec4f(c, c, c, c);
    });
  }
  const Vec3f L2(-0.102307f, -0.729127f, 0.676688f);
  DrawState equal;
  equal.depthFunc = DepthFunc::kEqual;  // DepthTestOnly: Equal after the pre-pass, no writes
  equal.depthWrite = false;
  equal.attributes = 8;
  if (drawFace) {
    // MeshPSShadows. meshAOMap.dds is not shipped: its clamp(AO, 0.6, 1) is taken as
    // white, ambientColor = 1 (docs/sdk11.md, G5).
    fr.faceDraw = drawTriangles(rt, equal, faceVerts, [&](const PixelInput& in) {
      const Vec3f w(in.attr[0], in.attr[1], in.attr[2]), N(in.attr[3], in.attr[4], in.attr[5]);
      const Vec3f ambientColor(1.0f, 1.0f, 1.0f);
      const float ambient = ambientColor.x * 0.15f;
      const float shadowLit = lit(w, 22);
      const float diffuse = 0.5f * dot(-N, light.vLightDir) + 0.5f;
      const float key = 0.15f * (ambient + saturate(dot(-N, L2)));
      const Vec3f E = normalize3(eyeHair - w);
      const Vec3f R = E - N * (2.0f * dot(N, E));
      const float spec = hlslPow(std::max(dot(R, light.vLightDir), 0.0f), 5.0f);
      const float k = (diffuse * 0.85f + spec * 0.1f) * shadowLit;
      return Vec4f(k * ambientColor.x + key, k * ambientColor.y + key, k * ambientColor.z + key, 1.0f);
    });
  }
  if (drawScalp) {
    // MeshPS with g_useScalpTexture: the hair texture at the scalp's uv, no shadow.
    drawTriangles(rt, equal, scalpVerts, [&](const PixelInput& in) {
      const Vec3f w(in.attr[0], in.attr[1], in.attr[2]), N(in.attr[3], in.attr[4], in.attr[5]);
      const Vec4f ambientColor = sampleLinearWrap(sc.textures.hairTexture, {in.attr[6], in.attr[7]});
      const float diffuse = 0.5f * dot(-N, light.vLightDir) + 0.5f;
      const Vec3f E = normalize3(eyeHair - w);
      const Vec3f R = E - N * (2.0f * dot(N, E));
      const float spec = hlslPow(std::max(dot(R, light.vLightDir), 0.0f), 5.0f);
      const float k = diffuse * 1.0f + spec * 0.1f;
      return Vec4f(k * ambientColor.x, k * ambientColor.y, k * ambientColor.z, 1.0f);
    });
  }
  {
    // The hair: M strands, then S (hair.vertices is in that order), InterpolateGS + RenderPS.
    DrawState st;
    st.attributes = 6;
    st.tag = 2;
    for (size_t first = 0; first < segments.size(); first += kTrianglesPerDraw / 2) {
      const size_t n = std::min(segments.size() - first, kTrianglesPerDraw / 2);
      std::vector<RasterVertex> v(n * 6);
      parallelFor(n, [&](size_t k) {
        const uint32_t i = segments[first + k];
        std::array<Vec3f, 4> c;
        ribbonCorners(i, eyeHair, &c);
        const InterpolatedVertex &a = hair.vertices[i], &b = hair.vertices[i + 1];
        const Vec3f ta = normalize3(a.Tangent), tb = normalize3(b.Tangent);
        for (int q = 0; q < 6; ++q) {
          const int corner = kStrip[size_t(q)];
          const bool second = corner >= 2;
          RasterVertex& r = v[6 * k + size_t(q)];
          r.clip = mulPoint4(c[size_t(corner)], viewProj);
          const Vec3f t = second ? tb : ta;
          r.attr = {t.x, t.y, t.z, fr.hairShadow[second ? i + 1 : i], float(corner & 1), second ? b.tex : a.tex, 0, 0};
        }
      }, 1024);
      const DrawStats d = drawTriangles(rt, st, v, [&](const PixelInput& in) {
        const InterpolatedVertex& a = hair.vertices[segments[first + in.primitive / 2]];
        return renderPS(shade, sc.textures, sv, Vec3f(in.attr[0], in.attr[1], in.attr[2]), in.attr[4], in.attr[5],
                        {in.ddx[4], in.ddx[5], in.ddy[4], in.ddy[5]}, in.attr[3], a.scalpTexcoords, a.ID, V, lightDirHair);
      });
      fr.hairDraw.triangles += d.triangles;
      fr.hairDraw.shaderInvocations += d.shaderInvocations;
      fr.hairDraw.samplesWritten += d.samplesWritten;
      fr.hairDraw.clipped += d.clipped;
    }
  }
  fr.pixels.resize(size_t(p.width) * size_t(p.height));
  fr.hairCoverage.resize(fr.pixels.size());
  parallelFor(size_t(p.height), [&](size_t y) {
    for (int x = 0; x < p.width; ++x) {
      fr.pixels[y * size_t(p.width) + size_t(x)] = rt.resolved(x, int(y));
      int hairSamples = 0;
      for (int k = 0; k < rt.samples; ++k) hairSamples += rt.tag[rt.sampleIndex(x, int(y), k)] == 2 ? 1 : 0;
      fr.hairCoverage[y * size_t(p.width) + size_t(x)] = float(hairSamples) / float(rt.samples);
    }
  }, 1);
  return fr;
}

}  // namespace hairref::sdk11
