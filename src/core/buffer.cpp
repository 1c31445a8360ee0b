#include "core/buffer.h"


namespace hairref {

const FormatInfo& formatInfo(Format f) {
  static const FormatInfo kInfo[] = {
      {"R32G32B32A32_FLOAT", 'f', 4, 4}, {"R32G32B32_FLOAT", 'f', 3, 4}, {"R32G32_FLOAT", 'f', 2, 4},
      {"R32_FLOAT", 'f', 1, 4},          {"R32G32B32A32_UINT", 'u', 4, 4}, {"R32G32B32_UINT", 'u', 3, 4},
      {"R32_UINT", 'u', 1, 4},           {"R32_SINT", 'i', 1, 4},          {"R16_FLOAT", 'f', 1, 2},
      {"R8G8B8A8_UNORM", 'n', 4, 1},     {"R8_UNORM", 'n', 1, 1},          {"X_R64G64B64A64_FLOAT", 'f', 4, 8},
      {"X_R64G64B64_FLOAT", 'f', 3, 8},  {"X_R64_FLOAT", 'f', 1, 8},
  };
  return kInfo[int(f)];
}

bool parseFormat(const std::string& name, Format* out) {
  for (int i = 0; i <= int(Format::X_R64_FLOAT); ++i) {
    if (name == formatInfo(Format(i)).name) {
      *out = Format(i);
      return true;
    }
  }
  return false;
}

Layout Layout::packed(std::vector<std::pair<std::string, Format>> fs) {
  Layout l;
  uint32_t off = 0;
  for (auto& [n, f] : fs) {
    l.fields.push_back({n, f, off});
    off += uint32_t(formatBytes(f));
  }
  l.stride = off;
  return l;
}

Buffer makeFloat4Buffer(const std::string& name, const std::string& stage, const std::vector<Vec4f>& v) {
  return makeRawBuffer(name, stage, Layout::single("value", Format::R32G32B32A32_FLOAT), v);
}
Buffer makeFloat4Buffer(const std::string& name, const std::string& stage, const std::vector<Vec4d>& v) {
  return makeRawBuffer(name, stage, Layout::single("value", Format::X_R64G64B64A64_FLOAT), v);
}
Buffer makeFloatBuffer(const std::string& name, const std::string& stage, const std::vector<float>& v) {
  return makeRawBuffer(name, stage, Layout::single("value", Format::R32_FLOAT), v);
}
Buffer makeFloatBuffer(const std::string& name, const std::string& stage, const std::vector<double>& v) {
  return makeRawBuffer(name, stage, Layout::single("value", Format::X_R64_FLOAT), v);
}
Buffer makeUintBuffer(const std::string& name, const std::string& stage, const std::vector<uint32_t>& v) {
  return makeRawBuffer(name, stage, Layout::single("value", Format::R32_UINT), v);
}

}  // namespace hairref
