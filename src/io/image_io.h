#pragma once
// Image outputs: PNG (sRGB 8-bit, for people) via stb_image_write.
#include <string>
#include <vector>

namespace hairref {

// Linear RGB floats (3 per pixel, rows from the top) -> sRGB PNG.
void writePngLinear(const std::string& path, int width, int height, const std::vector<float>& rgb);
uint8_t linearToSrgb8(float v);

}  // namespace hairref
