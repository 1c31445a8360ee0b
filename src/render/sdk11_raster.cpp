#include "render/sdk11_raster.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"
#include "render/render.h"

namespace hairref::sdk11 {

namespace {

constexpr int kSub = 256;  // sub-pixel steps per pixel
constexpr int kBand = 8;   // rows per band

struct Setup {
  std::array<int64_t, 3> X, Y;  // snapped screen positions, 1/256 pixel
  std::array<float, 3> z, invW;
  std::array<int, 3> order;     // the vertex indices (0..2) after orienting the area positive
  int64_t area;
  int x0, x1, y0, y1;           // pixel bbox, inclusive
  std::array<bool, 3> topLeft;  // per edge (v1 v2), (v2 v0), (v0 v1)
};

// E_ab(p) = (bx - ax)(py - ay) - (by - ay)(px - ax)
inline int64_t edge(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t px, int64_t py) {
  return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

bool setUp(const RenderTarget& rt, const RasterVertex* v, Setup* s) {
  std::array<int64_t, 3> X{}, Y{};
  std::array<float, 3> z{}, iw{};
  for (int i = 0; i < 3; ++i) {
    const Vec4f& c = v[i].clip;
    if (!(c.w > 0.0f)) return false;  // (clipping leaves none)
    const float inv = 1.0f / c.w;
    const float nx = c.x * inv, ny = c.y * inv;
    z[size_t(i)] = c.z * inv;
    iw[size_t(i)] = inv;
    const double sx = double((nx + 1.0f) * 0.5f * float(rt.width)), sy = double((1.0f - ny) * 0.5f * float(rt.height));
    if (!std::isfinite(sx) || !std::isfinite(sy) || std::fabs(sx) > 1e7 || std::fabs(sy) > 1e7) return false;
    X[size_t(i)] = std::llround(sx * kSub);
    Y[size_t(i)] = std::llround(sy * kSub);
  }
  int64_t area = edge(X[0], Y[0], X[1], Y[1], X[2], Y[2]);
  if (area == 0) return false;
  s->order = {0, 1, 2};
  if (area < 0) {
    std::swap(X[1], X[2]);
    std::swap(Y[1], Y[2]);
    std::swap(z[1], z[2]);
    std::swap(iw[1], iw[2]);
    s->order = {0, 2, 1};
    area = -area;
  }
  s->X = X;
  s->Y = Y;
  s->z = z;
  s->invW = iw;
  s->area = area;
  auto tl = [&](int a, int b) {
    const int64_t dx = X[size_t(b)] - X[size_t(a)], dy = Y[size_t(b)] - Y[size_t(a)];
    return dy < 0 || (dy == 0 && dx > 0);
  };
  s->topLeft = {tl(1, 2), tl(2, 0), tl(0, 1)};
  const int64_t minX = std::min({X[0], X[1], X[2]}), maxX = std::max({X[0], X[1], X[2]});
  const int64_t minY = std::min({Y[0], Y[1], Y[2]}), maxY = std::max({Y[0], Y[1], Y[2]});
  s->x0 = int(std::max<int64_t>(0, minX / kSub - 1));
  s->x1 = int(std::min<int64_t>(rt.width - 1, maxX / kSub + 1));
  s->y0 = int(std::max<int64_t>(0, minY / kSub - 1));
  s->y1 = int(std::min<int64_t>(rt.height - 1, maxY / kSub + 1));
  return s->x0 <= s->x1 && s->y0 <= s->y1;
}

// Edge functions of a point (1/256 units): e0 opposite vertex 0, etc.
inline std::array<int64_t, 3> edges(const Setup& s, int64_t px, int64_t py) {
  return {edge(s.X[1], s.Y[1], s.X[2], s.Y[2], px, py), edge(s.X[2], s.Y[2], s.X[0], s.Y[0], px, py),
          edge(s.X[0], s.Y[0], s.X[1], s.Y[1], px, py)};
}

inline bool inside(const Setup& s, const std::array<int64_t, 3>& e) {
  for (int i = 0; i < 3; ++i)
    if (e[size_t(i)] < 0 || (e[size_t(i)] == 0 && !s.topLeft[size_t(i)])) return false;
  return true;
}

// Perspective-correct attributes at a point with edge functions e.
void interpolate(const Setup& s, const RasterVertex* v, int n, const std::array<int64_t, 3>& e, std::array<float, kMaxAttributes>& out) {
  std::array<float, 3> q{};
  float sum = 0.0f;
  for (int i = 0; i < 3; ++i) {
    const float b = float(double(e[size_t(i)]) / double(s.area));
    q[size_t(i)] = b * s.invW[size_t(i)];
    sum += q[size_t(i)];
  }
  const float inv = 1.0f / sum;
  for (int a = 0; a < n; ++a) {
    float acc = 0.0f;
    for (int i = 0; i < 3; ++i) acc += q[size_t(i)] * v[s.order[size_t(i)]].attr[size_t(a)];
    out[size_t(a)] = acc * inv;
  }
}

uint8_t unorm8(float c) {
  if (!(c > 0.0f)) return 0;  // NaN writes 0, as D3D's float-to-UNORM conversion
  if (c >= 1.0f) return 255;
  return uint8_t(std::floor(c * 255.0f + 0.5f));
}

// Sutherland-Hodgman against 0 <= z and z <= w in clip space (D3D11's near and far
// planes; x and y are left to the guard band, i.e. the pixel bounds), attributes linear
// in clip space.
bool insideDepthRange(const RasterVertex& v) { return v.clip.z >= 0.0f && v.clip.z <= v.clip.w; }

std::vector<RasterVertex> clipToDepthRange(const RasterVertex* tri) {
  std::vector<RasterVertex> poly(tri, tri + 3), next;
  for (int plane = 0; plane < 2; ++plane) {
    auto dist = [&](const RasterVertex& v) { return plane == 0 ? v.clip.z : v.clip.w - v.clip.z; };
    next.clear();
    for (size_t i = 0; i < poly.size(); ++i) {
      const RasterVertex &a = poly[i], &b = poly[(i + 1) % poly.size()];
      const float da = dist(a), db = dist(b);
      if (da >= 0.0f) next.push_back(a);
      if ((da >= 0.0f) != (db >= 0.0f)) {
        const float t = da / (da - db);
        RasterVertex m;
        m.clip = Vec4f(a.clip.x + (b.clip.x - a.clip.x) * t, a.clip.y + (b.clip.y - a.clip.y) * t,
                       a.clip.z + (b.clip.z - a.clip.z) * t, a.clip.w + (b.clip.w - a.clip.w) * t);
        for (size_t k = 0; k < m.attr.size(); ++k) m.attr[k] = a.attr[k] + (b.attr[k] - a.attr[k]) * t;
        next.push_back(m);
      }
    }
    poly.swap(next);
    if (poly.size() < 3) return {};
  }
  std::vector<RasterVertex> fan;
  for (size_t i = 1; i + 1 < poly.size(); ++i) {
    fan.push_back(poly[0]);
    fan.push_back(poly[i]);
    fan.push_back(poly[i + 1]);
  }
  return fan;
}

}  // namespace

RenderTarget::RenderTarget(int w, int h, int s, bool rgba8, bool r32f) : width(w), height(h), samples(s) {
  if (standardSamplePattern(s).empty()) throw Error(cat("sdk11 raster: ", s, " samples is not a D3D11 standard pattern"));
  const size_t n = size_t(w) * size_t(h) * size_t(s);
  depth.assign(n, 1.0f);
  tag.assign(n, 0);
  if (rgba8) color.assign(n, {0, 0, 0, 0});
  if (r32f) value.assign(n, 0.0f);
}

void RenderTarget::clear(const std::array<float, 4>& rgba, float r32, float depthValue) {
  std::fill(depth.begin(), depth.end(), depthValue);
  const std::array<uint8_t, 4> c{unorm8(rgba[0]), unorm8(rgba[1]), unorm8(rgba[2]), unorm8(rgba[3])};
  std::fill(color.begin(), color.end(), c);
  std::fill(value.begin(), value.end(), r32);
  std::fill(tag.begin(), tag.end(), uint8_t(0));
}

std::array<uint8_t, 4> RenderTarget::resolved(int x, int y) const {
  std::array<uint8_t, 4> out{};
  for (int c = 0; c < 4; ++c) {
    int sum = 0;
    for (int s = 0; s < samples; ++s) sum += color[sampleIndex(x, y, s)][size_t(c)];
    out[size_t(c)] = uint8_t((2 * sum + samples) / (2 * samples));  // nearest, halves up
  }
  return out;
}

DrawStats drawTriangles(RenderTarget& rt, const DrawState& st, const std::vector<RasterVertex>& verts, const PixelShader& ps) {
  DrawStats stats;
  const size_t nt = verts.size() / 3;
  stats.triangles = nt;
  const std::vector<std::array<int, 2>>& pattern = standardSamplePattern(rt.samples);
  std::vector<std::array<int64_t, 2>> sampleOffset;  // 1/256 pixel from the pixel's corner
  for (auto& p : pattern) sampleOffset.push_back({kSub / 2 + int64_t(p[0]) * (kSub / 16), kSub / 2 + int64_t(p[1]) * (kSub / 16)});
  // Clip the triangles that leave 0 <= z <= w; their pieces follow them in order.
  std::vector<uint8_t> clip(nt);
  parallelFor(nt, [&](size_t t) {
    clip[t] = insideDepthRange(verts[3 * t]) && insideDepthRange(verts[3 * t + 1]) && insideDepthRange(verts[3 * t + 2]) ? 0 : 1;
  }, 4096);
  std::vector<RasterVertex> extra;             // the pieces' vertices
  std::vector<uint32_t> source;                // per piece, its triangle
  std::vector<std::array<uint32_t, 2>> pieces(nt, {0, 0});  // per clipped triangle: first piece, count
  for (size_t t = 0; t < nt; ++t) {
    if (!clip[t]) continue;
    ++stats.clipped;
    const std::vector<RasterVertex> fan = clipToDepthRange(&verts[3 * t]);
    pieces[t] = {uint32_t(source.size()), uint32_t(fan.size() / 3)};
    for (size_t k = 0; k < fan.size() / 3; ++k) source.push_back(uint32_t(t));
    extra.insert(extra.end(), fan.begin(), fan.end());
  }
  const size_t total = nt + source.size();
  auto vertsOf = [&](size_t k) { return k < nt ? &verts[3 * k] : &extra[3 * (k - nt)]; };
  auto sourceOf = [&](size_t k) { return k < nt ? uint32_t(k) : source[k - nt]; };
  // Set up and bin (serial: submission order is kept within each band).
  std::vector<Setup> setups(total);
  std::vector<uint8_t> ok(total);
  parallelFor(total, [&](size_t k) { ok[k] = (k >= nt || !clip[k]) && setUp(rt, vertsOf(k), &setups[k]) ? 1 : 0; }, 1024);
  const int bands = (rt.height + kBand - 1) / kBand;
  std::vector<std::vector<uint32_t>> bin(static_cast<size_t>(bands));
  auto binOne = [&](size_t k) {
    if (!ok[k]) return;
    for (int b = setups[k].y0 / kBand; b <= setups[k].y1 / kBand; ++b) bin[size_t(b)].push_back(uint32_t(k));
  };
  for (size_t t = 0; t < nt; ++t) {
    if (!clip[t]) binOne(t);
    else
      for (uint32_t p = 0; p < pieces[t][1]; ++p) binOne(nt + pieces[t][0] + p);
  }
  std::atomic<uint64_t> invocations{0}, written{0};
  parallelFor(size_t(bands), [&](size_t b) {
    uint64_t inv = 0, wr = 0;
    const int by0 = int(b) * kBand, by1 = std::min(rt.height - 1, by0 + kBand - 1);
    PixelInput in;
    std::array<float, kMaxAttributes> ax{}, ay{};
    for (uint32_t t : bin[b]) {
      const Setup& s = setups[t];
      const RasterVertex* v = vertsOf(t);
      for (int y = std::max(s.y0, by0); y <= std::min(s.y1, by1); ++y)
        for (int x = s.x0; x <= s.x1; ++x) {
          uint32_t pass = 0;
          std::array<float, 16> sampleZ{};
          for (int k = 0; k < rt.samples; ++k) {
            const int64_t px = int64_t(x) * kSub + sampleOffset[size_t(k)][0], py = int64_t(y) * kSub + sampleOffset[size_t(k)][1];
            const std::array<int64_t, 3> e = edges(s, px, py);
            if (!inside(s, e)) continue;
            float zz = 0.0f;
            for (int i = 0; i < 3; ++i) zz += float(double(e[size_t(i)]) / double(s.area)) * s.z[size_t(i)];
            const float d = rt.depth[rt.sampleIndex(x, y, k)];
            const bool passes = st.depthFunc == DepthFunc::kLess ? zz < d : zz == d;
            if (!passes) continue;
            pass |= 1u << k;
            sampleZ[size_t(k)] = zz;
          }
          if (!pass) continue;
          Vec4f c(0, 0, 0, 0);
          if (st.colorWrite) {
            const int64_t cx = int64_t(x) * kSub + kSub / 2, cy = int64_t(y) * kSub + kSub / 2;
            interpolate(s, v, st.attributes, edges(s, cx, cy), in.attr);
            interpolate(s, v, st.attributes, edges(s, cx + kSub, cy), ax);
            interpolate(s, v, st.attributes, edges(s, cx, cy + kSub), ay);
            for (int a = 0; a < st.attributes; ++a) {
              in.ddx[size_t(a)] = ax[size_t(a)] - in.attr[size_t(a)];
              in.ddy[size_t(a)] = ay[size_t(a)] - in.attr[size_t(a)];
            }
            in.primitive = sourceOf(t);
            in.x = x;
            in.y = y;
            c = ps(in);
            ++inv;
          }
          const std::array<uint8_t, 4> c8{unorm8(c.x), unorm8(c.y), unorm8(c.z), unorm8(c.w)};
          for (int k = 0; k < rt.samples; ++k) {
            if (!(pass >> k & 1u)) continue;
            const size_t i = rt.sampleIndex(x, y, k);
            if (st.depthWrite) rt.depth[i] = sampleZ[size_t(k)];
            if (st.colorWrite) {
              if (!rt.color.empty()) rt.color[i] = c8;
              if (!rt.value.empty()) rt.value[i] = c.x;
              rt.tag[i] = st.tag;
            }
            ++wr;
          }
        }
    }
    invocations += inv;
    written += wr;
  }, 1);
  stats.shaderInvocations = invocations;
  stats.samplesWritten = written;
  return stats;
}

}  // namespace hairref::sdk11
