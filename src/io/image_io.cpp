#include "io/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/error.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>

namespace hairref {

uint8_t linearToSrgb8(float v) {
  if (!(v > 0.0f)) return 0;  // also maps NaN to 0 (the float image keeps the NaN)
  if (v >= 1.0f) return 255;
  double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(double(v), 1.0 / 2.4) - 0.055;
  return uint8_t(std::lround(s * 255.0));
}

float srgb8ToLinear(uint8_t v) {
  double s = v / 255.0;
  return float(s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
}

std::vector<float> readPngLinear(const std::string& path, int* w, int* h) {
  int comps = 0;
  unsigned char* px = stbi_load(path.c_str(), w, h, &comps, 3);
  if (!px) fail(path, "", std::string("cannot read PNG: ") + stbi_failure_reason());
  std::vector<float> rgb(size_t(*w) * size_t(*h) * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = srgb8ToLinear(px[i]);
  stbi_image_free(px);
  return rgb;
}

void writePngLinear(const std::string& path, int w, int h, const std::vector<float>& rgb) {
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = linearToSrgb8(rgb[i]);
  if (!stbi_write_png(path.c_str(), w, h, 3, px.data(), w * 3)) fail(path, "", "cannot write PNG");
}

}  // namespace hairref
