#include "io/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/error.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO_UNUSED
#include <stb_image_write.h>

namespace hairref {

uint8_t linearToSrgb8(float v) {
  if (!(v > 0.0f)) return 0;  // also maps NaN to 0 (the float image keeps the NaN)
  if (v >= 1.0f) return 255;
  double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(double(v), 1.0 / 2.4) - 0.055;
  return uint8_t(std::lround(s * 255.0));
}

void writePngLinear(const std::string& path, int w, int h, const std::vector<float>& rgb) {
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = linearToSrgb8(rgb[i]);
  if (!stbi_write_png(path.c_str(), w, h, 3, px.data(), w * 3)) fail(path, "", "cannot write PNG");
}

}  // namespace hairref
