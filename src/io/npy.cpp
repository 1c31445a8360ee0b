#include "io/npy.h"

#include <charconv>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "io/text.h"

namespace hairref {

namespace {
std::string dtypeOf(Format f) {
  const FormatInfo& fi = formatInfo(f);
  if (fi.kind == 'n') return "|u1";
  char k = fi.kind == 'f' ? 'f' : (fi.kind == 'u' ? 'u' : 'i');
  return std::string(fi.componentBytes == 1 ? "|" : "<") + k + std::to_string(fi.componentBytes);
}

void writeWithHeader(const std::string& path, const std::string& dict, const void* data, size_t bytes) {
  std::string h = dict;
  // Total header (10 bytes preamble + dict + '\n') padded to a multiple of 64.
  size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::ofstream f(path, std::ios::binary);
  if (!f) fail(path, "", "cannot open for writing");
  const char magic[] = "\x93NUMPY\x01\x00";
  f.write(magic, 8);
  uint16_t hl = uint16_t(h.size());
  f.write(reinterpret_cast<const char*>(&hl), 2);
  f.write(h.data(), std::streamsize(h.size()));
  f.write(static_cast<const char*>(data), std::streamsize(bytes));
  if (!f) fail(path, "", "write failed (disk full?)");
}
}  // namespace

std::string npyHeader(const Buffer& b) {
  std::ostringstream os;
  const auto& fs = b.layout.fields;
  bool plain = fs.size() == 1 && fs[0].offset == 0 && uint32_t(formatBytes(fs[0].format)) == b.layout.stride;
  if (plain) {
    int comps = formatInfo(fs[0].format).components;
    os << "{'descr': '" << dtypeOf(fs[0].format) << "', 'fortran_order': False, 'shape': (" << b.count;
    if (comps > 1) os << ", " << comps;
    else os << ",";
    os << "), }";
  } else {
    os << "{'descr': {'names': [";
    for (size_t i = 0; i < fs.size(); ++i) os << (i ? ", " : "") << "'" << fs[i].name << "'";
    os << "], 'formats': [";
    for (size_t i = 0; i < fs.size(); ++i) {
      int comps = formatInfo(fs[i].format).components;
      os << (i ? ", " : "") << "('" << dtypeOf(fs[i].format) << "', (" << comps << ",))";
    }
    os << "], 'offsets': [";
    for (size_t i = 0; i < fs.size(); ++i) os << (i ? ", " : "") << fs[i].offset;
    os << "], 'itemsize': " << b.layout.stride << "}, 'fortran_order': False, 'shape': (" << b.count << ",), }";
  }
  return os.str();
}

void writeNpy(const std::string& path, const Buffer& b) { writeWithHeader(path, npyHeader(b), b.data.data(), b.data.size()); }

void writeNpyFloat(const std::string& path, const std::vector<float>& v, const std::vector<size_t>& shape) {
  std::ostringstream os;
  os << "{'descr': '<f4', 'fortran_order': False, 'shape': (";
  for (size_t i = 0; i < shape.size(); ++i) os << (i ? ", " : "") << shape[i];
  if (shape.size() == 1) os << ",";
  os << "), }";
  writeWithHeader(path, os.str(), v.data(), v.size() * 4);
}

Buffer readNpy(const std::string& path) {
  std::string d = readWholeFile(path);
  if (d.size() < 10 || d.compare(0, 6, "\x93NUMPY") != 0) fail(path, "byte 0", "not a .npy file (missing magic)");
  uint8_t major = uint8_t(d[6]);
  size_t hl, start;
  if (major == 1) {
    hl = uint8_t(d[8]) | (size_t(uint8_t(d[9])) << 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (d.size() < 12) fail(path, "byte 8", "truncated header");
    hl = uint8_t(d[8]) | (size_t(uint8_t(d[9])) << 8) | (size_t(uint8_t(d[10])) << 16) | (size_t(uint8_t(d[11])) << 24);
    start = 12;
  } else {
    fail(path, "byte 6", cat("unsupported .npy version ", int(major)));
  }
  if (start + hl > d.size()) fail(path, "byte 8", "header runs past the end of the file");
  std::string h = d.substr(start, hl);
  auto field = [&](const std::string& key) {
    size_t k = h.find("'" + key + "'");
    if (k == std::string::npos) fail(path, "header", "missing '" + key + "'");
    return k + key.size() + 2;
  };
  size_t dp = h.find('\'', field("descr"));
  size_t de = h.find('\'', dp + 1);
  if (dp == std::string::npos || de == std::string::npos) fail(path, "header", "structured dtypes are not read back; expected a plain dtype");
  std::string descr = h.substr(dp + 1, de - dp - 1);
  if (h.find("True", field("fortran_order")) < h.find(',', field("fortran_order")))
    fail(path, "header", "fortran_order arrays are not supported");
  size_t sp = h.find('(', field("shape"));
  size_t se = sp == std::string::npos ? sp : h.find(')', sp);
  if (se == std::string::npos) fail(path, "header", "the shape is not a '(n, ...)' tuple");
  std::vector<uint64_t> shape;
  std::string inner = h.substr(sp + 1, se - sp - 1);
  std::stringstream ss(inner);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    auto t = trim(tok);
    if (t.empty()) continue;
    uint64_t n = 0;
    auto res = std::from_chars(t.data(), t.data() + t.size(), n);
    if (res.ec != std::errc() || res.ptr != t.data() + t.size() || n > (uint64_t(1) << 40))
      fail(path, "header", cat("shape entry ", quoteText(t), " is not a dimension (an integer up to 2^40)"));
    shape.push_back(n);
  }
  if (shape.empty()) fail(path, "header", "a 0-dimensional array is not a buffer");
  // (n,) and (n, c <= 4) map to n elements of c components; more dimensions flatten into
  // elements of the last dimension (images H x W x 3), or of 1 component (H x W).
  uint64_t comps = 1, elems = 1;
  if (shape.size() >= 2 && shape.back() <= 4) {
    comps = shape.back();
    for (size_t i = 0; i + 1 < shape.size(); ++i) elems *= shape[i];
  } else {
    for (auto v : shape) elems *= v;
  }
  long double product = 1;  // the same product without wrapping: a shape the file cannot hold
  for (auto v : shape) product *= (long double)v;
  if (product > (long double)(uint64_t(1) << 40)) fail(path, "header", cat("the shape holds ", double(product), " values; the file cannot"));
  Format f;
  std::string base;
  if (descr == "<f4") base = "R32";
  else if (descr == "<f8") base = "X_R64";
  else if (descr == "<u4") base = "R32";
  else if (descr == "<i4") base = "R32";
  else if (descr == "<f2") base = "R16";
  else if (descr == "|u1") base = "R8";
  else fail(path, "header", "unsupported dtype '" + descr + "'");
  std::string name;
  const char* ch[] = {"R", "G", "B", "A"};
  if (comps < 1 || comps > 4) fail(path, "header", cat(comps, " components per element; 1 to 4 supported"));
  std::string bits = base.substr(base.find('R') + 1);
  std::string pre = base.substr(0, base.find('R'));
  for (uint64_t c = 0; c < comps; ++c) name += std::string(ch[c]) + bits;
  std::string suffix = descr[1] == 'f' ? "_FLOAT" : descr[1] == 'u' ? (descr == "|u1" ? "_UNORM" : "_UINT") : "_SINT";
  if (!parseFormat(pre + name + suffix, &f)) fail(path, "header", "no buffer format for dtype '" + descr + cat("' with ", comps, " components"));
  Buffer b;
  b.name = path;
  b.layout = Layout::single("value", f);
  b.count = elems;
  uint64_t bytes = b.count * b.layout.stride;
  size_t dataStart = start + hl;
  if (d.size() - dataStart != bytes)
    fail(path, cat("byte ", dataStart), cat("shape needs ", bytes, " data bytes, the file has ", d.size() - dataStart));
  b.data.resize(bytes);
  if (bytes > 0) std::memcpy(b.data.data(), d.data() + dataStart, bytes);  // a (0, N) shape has no data
  return b;
}

}  // namespace hairref
