#include "io/formats.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/error.h"
#include "io/binary.h"
#include "io/sdk11.h"
#include "io/text.h"

namespace hairref {

// ---------------------------------------------------------------- .sdkmesh
// Layout facts (DXUT SDKMESH version 101, 8-byte packing): header 104 bytes, vertex
// buffer header 288 bytes (counts at 0/8/16, 32 declaration elements of 8 bytes at 24,
// data offset at 280), index buffer header 32 bytes, mesh record 224 bytes.
std::vector<TriMesh> loadSdkMesh(const std::string& path) {
  ByteReader b(path, readWholeFile(path));
  b.need(0, 104, "the SDKMESH header");
  uint32_t version = b.get<uint32_t>(0, "version");
  if (version != 101) b.failAt(0, cat("SDKMESH version ", version, " is not supported (expected 101)"));
  if (b.get<uint8_t>(4, "endianness") != 0) b.failAt(4, "big-endian SDKMESH is not supported");
  uint32_t nvb = b.get<uint32_t>(32, "vertex buffer count"), nib = b.get<uint32_t>(36, "index buffer count");
  uint32_t nmesh = b.get<uint32_t>(40, "mesh count");
  uint64_t vbOff = b.get<uint64_t>(56, "offset"), ibOff = b.get<uint64_t>(64, "offset"), meshOff = b.get<uint64_t>(72, "offset");
  // Counts are checked against the file size before anything is allocated.
  b.need(vbOff, uint64_t(nvb) * 288, cat(nvb, " vertex buffer headers"));
  b.need(ibOff, uint64_t(nib) * 32, cat(nib, " index buffer headers"));
  b.need(meshOff, uint64_t(nmesh) * 224, cat(nmesh, " mesh records"));
  std::vector<TriMesh> out;
  for (uint32_t m = 0; m < nmesh; ++m) {
    uint64_t mo = meshOff + uint64_t(m) * 224;
    TriMesh mesh;
    const char* nm = b.ptr(mo);
    mesh.name.assign(nm, strnlen(nm, 100));
    uint8_t nStreams = b.get<uint8_t>(mo + 100, "stream count");
    if (nStreams == 0) continue;
    uint32_t vbi = b.get<uint32_t>(mo + 104, "vertex buffer index");
    uint32_t ibi = b.get<uint32_t>(mo + 168, "index buffer index");
    if (vbi >= nvb || ibi >= nib) b.failAt(mo + 104, cat("mesh ", m, " refers to buffer ", vbi, "/", ibi, " of ", nvb, "/", nib));
    uint64_t vh = vbOff + uint64_t(vbi) * 288;
    uint64_t nv = b.get<uint64_t>(vh, "vertex count"), stride = b.get<uint64_t>(vh + 16, "stride");
    uint64_t vdata = b.get<uint64_t>(vh + 280, "vertex data offset");
    int posOff = -1, nrmOff = -1, uvOff = -1;
    for (int e = 0; e < 32; ++e) {
      uint64_t eo = vh + 24 + 8 * e;
      uint16_t stream = b.get<uint16_t>(eo, "decl");
      if (stream == 0xFF) break;  // D3DDECL_END
      uint16_t off = b.get<uint16_t>(eo + 2, "decl");
      uint8_t type = b.get<uint8_t>(eo + 4, "decl"), usage = b.get<uint8_t>(eo + 6, "decl");
      if (usage == 0 && type == 2) posOff = off;  // POSITION, FLOAT3
      if (usage == 3 && type == 2) nrmOff = off;  // NORMAL, FLOAT3 (packed normals are skipped)
      if (usage == 5 && type == 1 && uvOff < 0) uvOff = off;  // TEXCOORD0, FLOAT2
    }
    if (posOff < 0) b.failAt(vh + 24, cat("mesh ", m, " has no float3 POSITION element"));
    if (stride < uint64_t(posOff) + 12) b.failAt(vh + 16, cat("stride ", stride, " is too small"));
    if (nrmOff >= 0 && stride < uint64_t(nrmOff) + 12)
      b.failAt(vh + 16, cat("stride ", stride, " cannot hold the NORMAL element at offset ", nrmOff));
    // Bounded before multiplying: a count and stride whose product wraps would pass need().
    if (nv > (uint64_t(1) << 32) || stride > 65535) b.failAt(vh, cat(nv, " vertices of stride ", stride, " cannot be in a file"));
    b.need(vdata, nv * stride, cat(nv, " vertices of stride ", stride));
    uint64_t ih = ibOff + uint64_t(ibi) * 32;
    uint64_t ni = b.get<uint64_t>(ih, "index count");
    uint32_t itype = b.get<uint32_t>(ih + 16, "index type");
    uint64_t idata = b.get<uint64_t>(ih + 24, "index data offset");
    uint64_t isz = itype == 0 ? 2 : 4;
    if (itype > 1) b.failAt(ih + 16, cat("index type ", itype, " is neither 16 nor 32 bit"));
    if (ni > (uint64_t(1) << 40)) b.failAt(ih, cat(ni, " indices cannot be in a file"));
    b.need(idata, ni * isz, cat(ni, " indices"));
    mesh.positions.resize(nv);
    if (nrmOff >= 0) mesh.normals.resize(nv);
    if (uvOff >= 0 && stride >= uint64_t(uvOff) + 8) mesh.uvs.resize(nv);
    for (uint64_t v = 0; v < nv; ++v) {
      float p[3];
      std::memcpy(p, b.ptr(vdata + v * stride + posOff), 12);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        b.failAt(vdata + v * stride + posOff, cat("vertex ", v, " of mesh ", m, " is NaN or Inf"));
      mesh.positions[v] = {p[0], p[1], p[2]};
      if (nrmOff >= 0) {
        std::memcpy(p, b.ptr(vdata + v * stride + nrmOff), 12);
        mesh.normals[v] = {p[0], p[1], p[2]};
      }
      if (!mesh.uvs.empty()) {
        std::memcpy(p, b.ptr(vdata + v * stride + uvOff), 8);
        mesh.uvs[v] = {p[0], p[1]};
      }
    }
    mesh.triangles.reserve(ni / 3);
    for (uint64_t t = 0; t + 2 < ni; t += 3) {
      std::array<uint32_t, 3> tri{};
      for (int k = 0; k < 3; ++k)
        tri[k] = isz == 2 ? b.get<uint16_t>(idata + (t + k) * 2, "index") : b.get<uint32_t>(idata + (t + k) * 4, "index");
      for (int k = 0; k < 3; ++k)
        if (tri[k] >= nv) b.failAt(idata + t * isz, cat("index ", tri[k], " is outside the ", nv, " vertices of mesh ", m));
      mesh.triangles.push_back(tri);
    }
    out.push_back(std::move(mesh));
  }
  if (out.empty()) fail(path, "", "no meshes found");
  return out;
}

// ---------------------------------------------------------------- cyHair .hair
namespace {
constexpr uint32_t kCySegments = 1, kCyPoints = 2, kCyThickness = 4, kCyTransparency = 8, kCyColors = 16;
}

void loadCyHair(const std::string& path, HairAsset* asset, CyHairExtras* extras) {
  ByteReader b(path, readWholeFile(path));
  b.need(0, 128, "the 128-byte HAIR header");
  if (std::memcmp(b.ptr(0), "HAIR", 4) != 0) b.failAt(0, "missing 'HAIR' signature: not a cyHair file");
  uint32_t hairs = b.get<uint32_t>(4, "hair count"), points = b.get<uint32_t>(8, "point count");
  uint32_t flags = b.get<uint32_t>(12, "array flags"), dseg = b.get<uint32_t>(16, "default segments");
  if (hairs == 0 || points == 0) b.failAt(4, cat(hairs, " hairs of ", points, " points: the file holds no hair"));
  CyHairExtras ex;
  ex.defaultThickness = b.get<float>(20, "default thickness");
  ex.defaultTransparency = b.get<float>(24, "default transparency");
  ex.defaultColor = {b.get<float>(28, "colour"), b.get<float>(32, "colour"), b.get<float>(36, "colour")};
  ex.info.assign(b.ptr(40), strnlen(b.ptr(40), 88));
  if (!(flags & kCyPoints)) b.failAt(12, "the file has no points array (flag bit 2)");
  if (hairs == 0 || hairs > kMaxStrands) b.failAt(4, cat("hair count ", hairs, " is outside 1..", kMaxStrands));
  // Every array's size is checked against the file before allocation.
  uint64_t off = 128;
  uint64_t segBytes = (flags & kCySegments) ? uint64_t(hairs) * 2 : 0;
  b.need(off, segBytes + uint64_t(points) * 12, cat(hairs, " segment counts and ", points, " points"));
  std::vector<uint32_t> segs(hairs, dseg);
  if (flags & kCySegments) {
    for (uint32_t h = 0; h < hairs; ++h) segs[h] = b.get<uint16_t>(off + 2ull * h, "segments");
    off += segBytes;
  } else if (dseg == 0) {
    b.failAt(16, "no segments array and a default of 0 segments");
  }
  uint64_t sum = 0;
  for (uint32_t h = 0; h < hairs; ++h) {
    if (segs[h] == 0) b.failAt(128 + 2ull * h, cat("hair ", h, " has 0 segments"));
    sum += segs[h] + 1;
  }
  if (sum != points) b.failAt(8, cat("point count ", points, " differs from the segments' total ", sum));
  uint64_t ptOff = off;
  off += uint64_t(points) * 12;
  auto readFloats = [&](uint32_t bit, int comps, const char* what, std::vector<float>* dst) {
    if (!(flags & bit)) return;
    b.need(off, uint64_t(points) * 4 * comps, what);
    dst->resize(size_t(points) * comps);
    std::memcpy(dst->data(), b.ptr(off), dst->size() * 4);
    off += uint64_t(points) * 4 * comps;
  };
  std::vector<float> colorsFlat;
  readFloats(kCyThickness, 1, "the thickness array", &ex.thickness);
  readFloats(kCyTransparency, 1, "the transparency array", &ex.transparency);
  readFloats(kCyColors, 3, "the colour array", &colorsFlat);
  for (size_t i = 0; i + 2 < colorsFlat.size(); i += 3) ex.colors.push_back({colorsFlat[i], colorsFlat[i + 1], colorsFlat[i + 2]});
  uint64_t p = 0;
  std::vector<Vec4f> strand;
  for (uint32_t h = 0; h < hairs; ++h) {
    strand.clear();
    for (uint32_t k = 0; k <= segs[h]; ++k, ++p) {
      float v[3];
      std::memcpy(v, b.ptr(ptOff + p * 12), 12);
      if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
        b.failAt(ptOff + p * 12, cat("point ", p, " (hair ", h, ") is NaN or Inf"));
      strand.push_back(Vec4f(v[0], v[1], v[2], 0.0f));
    }
    setSdkPinFlags(strand);
    asset->addStrand(strand);
  }
  asset->source += (asset->source.empty() ? "" : ", ") + path;
  asset->notes.push_back("cyHair has no pin flags: the SDK 11 rule pins the first two vertices of each strand");
  if (extras) *extras = std::move(ex);
}

void writeCyHair(const std::string& path, const HairAsset& a, const std::vector<float>* thickness, const std::string& info) {
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    if (a.strandSize(s) - 1 > 65535) fail(path, cat("strand ", s), "has more than 65,535 segments: cyHair stores u16");
  std::ofstream f(path, std::ios::binary);
  if (!f) fail(path, "", "cannot open for writing");
  char header[128] = {};
  std::memcpy(header, "HAIR", 4);
  uint32_t hairs = a.strandCount(), points = a.vertexCount();
  uint32_t flags = kCySegments | kCyPoints | (thickness ? kCyThickness : 0);
  uint32_t dseg = 0;
  float dthick = 1.0f, dtrans = 0.0f, dcol[3] = {1, 1, 1};
  std::memcpy(header + 4, &hairs, 4);
  std::memcpy(header + 8, &points, 4);
  std::memcpy(header + 12, &flags, 4);
  std::memcpy(header + 16, &dseg, 4);
  std::memcpy(header + 20, &dthick, 4);
  std::memcpy(header + 24, &dtrans, 4);
  std::memcpy(header + 28, dcol, 12);
  std::memcpy(header + 40, info.data(), std::min<size_t>(info.size(), 87));
  f.write(header, 128);
  for (uint32_t s = 0; s < hairs; ++s) {
    uint16_t seg = uint16_t(a.strandSize(s) - 1);
    f.write(reinterpret_cast<const char*>(&seg), 2);
  }
  for (auto& p : a.positions) {
    float v[3] = {p.x, p.y, p.z};
    f.write(reinterpret_cast<const char*>(v), 12);
  }
  if (thickness) {
    if (thickness->size() != points) fail(path, "", "thickness array size differs from the point count");
    f.write(reinterpret_cast<const char*>(thickness->data()), std::streamsize(points * 4));
  }
  if (!f) fail(path, "", "write failed (disk full?)");
}

// ---------------------------------------------------------------- TressFX .tfx
void loadTfx(const std::string& path, HairAsset* asset) {
  ByteReader b(path, readWholeFile(path));
  b.need(0, 16, "the TressFX header");
  float version = b.get<float>(0, "version");
  uint32_t strands = b.get<uint32_t>(4, "strand count"), vps = b.get<uint32_t>(8, "vertices per strand");
  if (!std::isfinite(version)) b.failAt(0, "version is not a number");
  if (strands == 0 || strands > kMaxStrands) b.failAt(4, cat("strand count ", strands, " is outside 1..", kMaxStrands));
  if (vps < 2 || vps > uint32_t(kMaxVerticesPerStrand)) b.failAt(8, cat("vertices per strand ", vps, " is outside 2..", kMaxVerticesPerStrand));
  uint64_t total = uint64_t(strands) * vps;
  if (!(version >= 1.0f && version < 100.0f)) b.failAt(0, cat("version ", version, " is not a TressFX version (3.x or 4.x)"));
  int major = int(std::floor(version));
  std::vector<Vec4f> strand;
  std::string what;
  if (major == 3) {
    b.need(0, 296, "the 296-byte TressFX 3 header");
    int32_t bothEnds = b.get<int32_t>(16, "both-ends-pinned flag");
    uint32_t vOff = b.get<uint32_t>(144, "vertex offset");
    if (vOff == 0) vOff = 296;  // AMD's exporter leaves 0 when data follows the header
    b.need(vOff, total * 12, cat(strands, " x ", vps, " float3 vertices"));
    for (uint32_t s = 0; s < strands; ++s) {
      strand.clear();
      for (uint32_t k = 0; k < vps; ++k) {
        uint64_t o = vOff + (uint64_t(s) * vps + k) * 12;
        float v[3];
        std::memcpy(v, b.ptr(o), 12);
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
          b.failAt(o, cat("vertex ", k, " of strand ", s, " is NaN or Inf"));
        strand.push_back(Vec4f(v[0], v[1], v[2], 0.0f));
      }
      setSdkPinFlags(strand, 2, bothEnds ? 2 : 0);
      asset->addStrand(strand);
    }
    what = cat("TressFX 3: ", path, ": vertices 0 and 1 pinned", bothEnds ? " and the last two (both-ends flag)" : "");
    if (strands % 64)
      what += cat("; all ", strands, " strands kept (AMD's 3.x loader truncates to ", strands / 64 * 64, ")");
  } else if (major == 4) {
    b.need(0, 160, "the 160-byte TressFX 4 header");
    uint32_t vOff = b.get<uint32_t>(12, "vertex offset");
    if (vOff == 0) b.failAt(12, "no vertex positions (offset 0)");
    b.need(vOff, total * 16, cat(strands, " x ", vps, " float4 vertices"));
    for (uint32_t s = 0; s < strands; ++s) {
      strand.clear();
      for (uint32_t k = 0; k < vps; ++k) {
        uint64_t o = vOff + (uint64_t(s) * vps + k) * 16;
        float v[4];
        std::memcpy(v, b.ptr(o), 16);
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]) || !std::isfinite(v[3]))
          b.failAt(o, cat("vertex ", k, " of strand ", s, " is NaN or Inf"));
        // TressFX 4: w > 0 movable, w = 0 pinned; mapped to the SDK flags (-1 pinned, 0, +1 tip).
        strand.push_back(Vec4f(v[0], v[1], v[2], v[3] > 0 ? (k + 1 == vps ? kTip : kInterior) : kPinned));
      }
      asset->addStrand(strand);
    }
    what = cat("TressFX 4: ", path, ": pin flags from w (0 pinned -> -1)");
    if (strands % 64) what += cat("; ", strands, " strands kept unpadded (AMD's 4.x loader pads to ", (strands + 63) / 64 * 64, ")");
  } else {
    b.failAt(0, cat("TressFX version ", version, " is not supported (3.x or 4.x)"));
  }
  asset->notes.push_back(what);
  asset->source += (asset->source.empty() ? "" : ", ") + path;
}

// ---------------------------------------------------------------- OBJ
TriMesh loadObj(const std::string& path) {
  LineReader r = LineReader::open(path, "a Wavefront OBJ mesh ('v x y z', 'f a b c' lines)");
  TriMesh m;
  m.name = path;
  std::string_view line;
  auto index = [&](std::string_view tok, size_t count) -> uint32_t {
    auto slash = tok.find('/');
    int64_t i = parseInt(r, tok.substr(0, slash), "a face vertex index");
    if (i < 0) i = int64_t(count) + i;
    else i -= 1;
    if (i < 0 || i >= int64_t(count)) r.fail(cat("face index ", tok, " is outside the ", count, " vertices read so far"));
    return uint32_t(i);
  };
  while (r.next(&line)) {
    auto tok = splitWs(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    if (tok[0] == "v") {
      if (tok.size() < 4) r.fail("a 'v' line needs x y z");
      m.positions.push_back({float(parseFinite(r, tok[1], "x")), float(parseFinite(r, tok[2], "y")), float(parseFinite(r, tok[3], "z"))});
    } else if (tok[0] == "f") {
      if (tok.size() < 4) r.fail("a face needs at least three vertices");
      uint32_t a = index(tok[1], m.positions.size());
      for (size_t k = 2; k + 1 < tok.size(); ++k)
        m.triangles.push_back({a, index(tok[k], m.positions.size()), index(tok[k + 1], m.positions.size())});
    }
  }
  if (m.triangles.empty()) fail(path, "", "no faces found");
  return m;
}

void writeObj(const std::string& path, const std::vector<TriMesh>& meshes) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) fail(path, "", "cannot open for writing");
  std::fprintf(f, "# written by hairref\n");
  size_t base = 1;  // OBJ indices count from 1 across the whole file
  for (const TriMesh& m : meshes) {
    std::fprintf(f, "o %s\n", m.name.empty() ? "mesh" : m.name.c_str());
    for (const Vec3f& v : m.positions) std::fprintf(f, "v %.9g %.9g %.9g\n", double(v.x), double(v.y), double(v.z));
    for (const auto& t : m.triangles) std::fprintf(f, "f %zu %zu %zu\n", base + t[0], base + t[1], base + t[2]);
    base += m.positions.size();
  }
  const bool ok = !std::ferror(f);
  if (std::fclose(f) != 0 || !ok) fail(path, "", "write failed (disk full?)");
}

}  // namespace hairref
