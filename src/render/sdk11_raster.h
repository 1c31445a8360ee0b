#pragma once
// A Direct3D 11 rasterizer in software, for the sdk11 profile's frames: what the GPU does
// between the geometry shader and the render target, by the D3D11 functional spec's rules.
//   viewport   x = (ndc.x + 1) W / 2, y = (1 - ndc.y) H / 2, depth = ndc.z (MinDepth 0,
//              MaxDepth 1); vertices snapped to 1/256 pixel (8 bits of sub-pixel precision)
//   coverage   the standard sample pattern (1, 4, 8 or 16 samples); a sample is inside when
//              every edge function is positive, or zero on a top or left edge (the top-left
//              rule); exact integer edge functions on the snapped vertices
//   depth      z interpolated linearly in screen space at each sample, tested per sample
//              (Less or Equal), written where it passes
//   shading    once per pixel and primitive, as D3D11 MSAA does for a pixel shader without
//              SV_SampleIndex: attributes interpolated perspective-correctly at the pixel
//              centre (extrapolated when the centre lies outside the triangle; no centroid),
//              the colour written to every covered sample that passed the depth test;
//              derivatives for texture LOD are the forward differences to the pixel centres
//              at x + 1 and y + 1 (a fine-derivative model: D3D's 2 x 2 quads are not
//              simulated)
//   output     colour targets store R8G8B8A8_UNORM per sample (the shader's output clamped
//              to [0, 1], rounded to nearest) or R32_FLOAT; opaque writes (the SDK's hair
//              blends with alpha 1, which is a write)
//   resolve    the box average of a pixel's samples, rounded to nearest (ResolveSubresource
//              for UNORM; the rounding is implementation-defined in D3D11)
//   clipping   triangles leaving 0 <= z <= w are clipped to it in clip space (attributes
//              linear there); x and y are clipped by the pixel bounds (the guard band)
// No back-face culling (the SDK's SolidNoCull).
// Determinism: bitwise; the image is split into bands of rows, each band processing the
// triangles in submission order.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/vec.h"

namespace hairref::sdk11 {

inline constexpr int kMaxAttributes = 8;

struct RasterVertex {
  Vec4f clip;                                // SV_Position before the divide
  std::array<float, kMaxAttributes> attr{};  // interpolated (perspective-correct)
};

struct RenderTarget {
  int width = 0, height = 0, samples = 1;
  std::vector<float> depth;                     // per sample, D32_FLOAT
  std::vector<std::array<uint8_t, 4>> color;    // per sample, R8G8B8A8_UNORM (empty: none)
  std::vector<float> value;                     // per sample, R32_FLOAT (empty: none)
  std::vector<uint8_t> tag;                     // per sample, the DrawState::tag of its last write (0: clear)
  RenderTarget(int w, int h, int samples, bool rgba8, bool r32f);
  void clear(const std::array<float, 4>& rgba, float r32, float depthValue);
  size_t sampleIndex(int x, int y, int s) const { return (size_t(y) * size_t(width) + size_t(x)) * size_t(samples) + size_t(s); }
  // The resolved pixel (box average of the samples, rounded to nearest), RGBA8.
  std::array<uint8_t, 4> resolved(int x, int y) const;
};

// What the pixel shader sees: the interpolated attributes at the pixel centre and their
// forward differences to x + 1 and y + 1, the primitive (triangle index) and pixel.
struct PixelInput {
  std::array<float, kMaxAttributes> attr, ddx, ddy;
  uint32_t primitive;
  int x, y;
};
// Returns the colour (rgba) or, for R32F targets, .x the value. *discard: no write.
using PixelShader = std::function<Vec4f(const PixelInput&)>;

enum class DepthFunc { kLess, kEqual };
struct DrawState {
  DepthFunc depthFunc = DepthFunc::kLess;
  bool depthWrite = true;
  bool colorWrite = true;
  int attributes = 0;  // how many of RasterVertex::attr the shader reads
  uint8_t tag = 1;     // written to RenderTarget::tag with the colour (hairref's bookkeeping, not D3D's)
};

struct DrawStats {
  uint64_t triangles = 0, clipped = 0, shaderInvocations = 0, samplesWritten = 0;
};

// Triangle list: vertices 3 t, 3 t + 1, 3 t + 2 form triangle t.
DrawStats drawTriangles(RenderTarget& rt, const DrawState& st, const std::vector<RasterVertex>& vertices, const PixelShader& ps);

}  // namespace hairref::sdk11
