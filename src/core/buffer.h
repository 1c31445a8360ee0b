#pragma once
// Named, typed buffers that mirror GPU buffers (name, layout, stride, count).
//
// A Buffer owns bytes; its Layout lists fields with DXGI-style formats, so a diff can
// pair a hairref buffer with a GPU stream-out buffer by name and read both with the same
// description. Formats beyond DXGI (64-bit floats for the double-precision truth mode)
// are marked as hairref extensions.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/vec.h"

namespace hairref {

enum class Format {
  R32G32B32A32_FLOAT,
  R32G32B32_FLOAT,
  R32G32_FLOAT,
  R32_FLOAT,
  R32G32B32A32_UINT,
  R32G32B32_UINT,
  R32_UINT,
  R32_SINT,
  R16_FLOAT,
  R8G8B8A8_UNORM,
  R8_UNORM,
  // hairref extensions (not DXGI): double precision for truth runs.
  X_R64G64B64A64_FLOAT,
  X_R64G64B64_FLOAT,
  X_R64_FLOAT,
};

struct FormatInfo {
  const char* name;
  char kind;        // 'f' float, 'u' unsigned, 'i' signed, 'n' unorm
  int components;
  int componentBytes;
};

const FormatInfo& formatInfo(Format f);
bool parseFormat(const std::string& name, Format* out);
inline int formatBytes(Format f) { return formatInfo(f).components * formatInfo(f).componentBytes; }

struct Field {
  std::string name;
  Format format;
  uint32_t offset;
};

struct Layout {
  std::vector<Field> fields;
  uint32_t stride = 0;

  static Layout single(const std::string& field, Format f) { return Layout{{{field, f, 0}}, uint32_t(formatBytes(f))}; }
  // Fields packed in order.
  static Layout packed(std::vector<std::pair<std::string, Format>> fs);
};

struct Buffer {
  std::string name;      // the GPU buffer's name, e.g. "g_HairVertexPositions"
  std::string stage;     // producing stage, e.g. "sim"
  std::string note;      // what the buffer holds, units and space
  Layout layout;
  uint64_t count = 0;
  // Optional indexing: the name of a buffer of strand start offsets (count strands+1),
  // so a diff can map an element index to (strand, vertex).
  std::string indexedBy;
  std::vector<std::byte> data;

  size_t bytes() const { return data.size(); }
  template <class T> const T* as() const { return reinterpret_cast<const T*>(data.data()); }
  template <class T> T* as() { return reinterpret_cast<T*>(data.data()); }
};

// Builders from typed arrays. float4 arrays keep w as stored.
Buffer makeFloat4Buffer(const std::string& name, const std::string& stage, const std::vector<Vec4f>& v);
Buffer makeFloat4Buffer(const std::string& name, const std::string& stage, const std::vector<Vec4d>& v);
Buffer makeFloatBuffer(const std::string& name, const std::string& stage, const std::vector<float>& v);
Buffer makeFloatBuffer(const std::string& name, const std::string& stage, const std::vector<double>& v);
Buffer makeUintBuffer(const std::string& name, const std::string& stage, const std::vector<uint32_t>& v);
template <class T>
Buffer makeRawBuffer(const std::string& name, const std::string& stage, const Layout& layout, const std::vector<T>& v) {
  Buffer b{name, stage, "", layout, v.size(), "", {}};
  b.data.resize(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(b.data.data(), v.data(), b.data.size());
  return b;
}

}  // namespace hairref
