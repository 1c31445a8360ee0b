#pragma once
// Image outputs: PNG (sRGB 8-bit, for people) via stb_image_write.
#include <string>
#include <cstdint>
#include <vector>

namespace hairref {

// Linear RGB floats (3 per pixel, rows from the top) -> sRGB PNG.
void writePngLinear(const std::string& path, int width, int height, const std::vector<float>& rgb);
uint8_t linearToSrgb8(float v);
float srgb8ToLinear(uint8_t v);
// Reads a PNG (8-bit sRGB) as linear RGB floats, 3 per pixel; throws naming the file.
std::vector<float> readPngLinear(const std::string& path, int* width, int* height);

}  // namespace hairref
