#pragma once
// OpenEXR output of linear float images: one file with R, G, B and any extra named
// float channels (depth, coverage, shadow), 32-bit float, for diffs in other tools.
#include <string>
#include <utility>
#include <vector>

namespace hairref {

void writeExr(const std::string& path, int width, int height, const std::vector<float>& rgb,
              const std::vector<std::pair<std::string, const std::vector<float>*>>& extra);
// Reads R, G, B of an EXR as linear floats (3 per pixel); throws naming the file.
std::vector<float> readExrRgb(const std::string& path, int* width, int* height);

}  // namespace hairref
