#include "io/sdk11.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "core/error.h"
#include "io/text.h"

namespace hairref {

void loadSdk11Hair(const std::string& path, const Sdk11HairOptions& opt, HairAsset* asset) {
  LineReader r = LineReader::open(path, "the SDK 11 hair text (hair_vertices.txt: 'N //', 't u v', then N lines 'x y z' per guide)");
  std::string_view line;
  auto nextNonBlank = [&](std::string_view* l) {
    while (r.next(l))
      if (!trim(*l).empty()) return true;
    return false;
  };
  uint32_t guides = 0, truncated = 0;
  std::vector<Vec4f> strand;
  while (nextNonBlank(&line)) {
    // Header "N //"
    auto tok = splitWs(line);
    int64_t n = parseInt(r, tok[0], "the vertex count of a guide");
    if (tok.size() > 1 && !startsWith(tok[1], "//")) r.fail(cat("expected 'N //' to start a guide, found ", quoteText(line)));
    if (n < 2 || n > kMaxVerticesPerStrand)
      r.fail(cat("guide ", guides, " claims ", n, " vertices; a guide has 2 to ", kMaxVerticesPerStrand));
    if (guides >= kMaxStrands) r.fail(cat("more than ", kMaxStrands, " guides"));
    // Root uv "t u v"
    if (!nextNonBlank(&line)) r.fail(cat("file ends before the 't u v' line of guide ", guides));
    tok = splitWs(line);
    if (tok.size() != 3 || tok[0] != "t") r.fail(cat("expected 't u v' (root scalp uv) for guide ", guides, ", found ", quoteText(line)));
    Vec2f uv{float(parseFinite(r, tok[1], "root u")), float(parseFinite(r, tok[2], "root v"))};
    strand.clear();
    for (int64_t i = 0; i < n; ++i) {
      if (!nextNonBlank(&line))
        r.fail(cat("file ends inside guide ", guides, ": ", i, " of ", n, " vertices read (truncated file or wrong count)"));
      tok = splitWs(line);
      if (tok.size() != 3) r.fail(cat("expected 'x y z' for vertex ", i, " of guide ", guides, ", found ", quoteText(line)));
      double x = parseFinite(r, tok[0], "x"), y = parseFinite(r, tok[1], "y"), z = parseFinite(r, tok[2], "z");
      strand.push_back(Vec4f(float(x), float(y), float(opt.flipZ ? -z : z), 0.0f));
      if (!opt.shortHair || i < opt.shortVertices) asset->sourcePositions.push_back(Vec3d(x, y, opt.flipZ ? -z : z));
    }
    if (opt.shortHair && int(strand.size()) > opt.shortVertices) {
      strand.resize(size_t(opt.shortVertices));
      ++truncated;
    }
    setSdkPinFlags(strand);
    asset->addStrand(strand);
    asset->rootUv.push_back(uv);
    ++guides;
  }
  if (guides == 0) r.fail("no guides found");
  asset->source += (asset->source.empty() ? "" : ", ") + path;
  if (opt.flipZ) asset->notes.push_back("hair_vertices: z negated (SDK 11 Maya -> D3D convention)");
  if (opt.shortHair)
    asset->notes.push_back(cat("short hair: ", truncated, " strands cut to their first ", opt.shortVertices, " vertices"));
  asset->notes.push_back("pin flags set by the SDK 11 rule: w = -1 for the first two vertices, 0 interior, +1 tip");
}

namespace {

std::vector<std::string> quotedLabels(std::string_view l) {
  std::vector<std::string> out;
  size_t i = 0;
  while ((i = l.find('\'', i)) != std::string_view::npos) {
    size_t j = l.find('\'', i + 1);
    if (j == std::string_view::npos) break;
    out.emplace_back(l.substr(i + 1, j - i - 1));
    i = j + 1;
  }
  return out;
}

// asFloat: the same numbers parsed straight to float (as the SDK's stream reads them,
// without rounding through double first).
std::vector<double> numbersOnLine(const LineReader& r, std::string_view l, size_t want, const char* what,
                                  std::vector<float>* asFloat = nullptr) {
  auto tok = splitWs(l);
  // A trailing '//' comment is allowed (the file has one after InitialTotalTransform).
  std::vector<double> v;
  for (auto t : tok) {
    if (startsWith(t, "//")) break;
    v.push_back(parseFinite(r, t, what));
    if (asFloat) asFloat->push_back(std::strtof(std::string(t).c_str(), nullptr));
  }
  if (v.size() != want) r.fail(cat("expected ", want, " numbers for ", what, ", found ", v.size()));
  return v;
}

}  // namespace

void loadSdk11Collisions(const std::string& path, HairAsset* asset) {
  LineReader r = LineReader::open(path, "the SDK 11 collision objects (collision_objects.txt: 'sphere' / 'cylinder' and a transform)");
  std::string_view line;
  auto nextData = [&](std::string_view* l) {
    while (r.next(l)) {
      auto t = trim(*l);
      if (!t.empty() && t[0] != '#' && !startsWith(t, "//")) return true;
    }
    return false;
  };
  std::vector<std::string> pending;  // labels gathered from '//' lines before a block
  std::string pendingName;
  bool haveItt = false;
  std::vector<Obstacle> parsed;
  while (r.next(&line)) {
    auto t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (startsWith(t, "//")) {
      auto labels = quotedLabels(t);
      if (t.find("this is the") != std::string_view::npos && !labels.empty()) pendingName = labels.back();
      pending.insert(pending.end(), labels.begin(), labels.end());
      bool isMatrixBlock = false;
      for (auto& lb : labels) {
        if (lb == "scalpToMesh" || lb == "InitialTotalTransform") {
          if (!nextData(&line)) r.fail(cat("file ends before the '", lb, "' matrix"));
          auto v = numbersOnLine(r, line, 16, lb.c_str());
          Mat4 m = Mat4::fromRowMajor(v.data());
          if (lb == "scalpToMesh") asset->scalpToMesh = m;
          else { asset->initialTotalTransform = m; haveItt = true; }
          isMatrixBlock = true;
        }
      }
      if (isMatrixBlock) { pending.clear(); pendingName.clear(); continue; }
      bool sphere = false, cyl = false, bind = false;
      for (auto& lb : pending) { sphere |= lb == "s"; cyl |= lb == "c"; bind |= lb == "basePoseToMeshBind"; }
      if (!bind || !(sphere || cyl)) continue;  // labels still arriving
      if (sphere && cyl) r.fail("an implicit is labelled both 's' and 'c'");
      // Block: 4x4 basePoseToMeshBind, scale, rotation (radians), translation.
      Obstacle o;
      o.kind = sphere ? Obstacle::Kind::kSphere : Obstacle::Kind::kCylinder;
      o.name = pendingName.empty() ? cat("implicit", parsed.size()) : pendingName;
      for (auto& lb : pending)
        if (lb != "s" && lb != "c") o.labels.insert(lb);
      if (!nextData(&line)) r.fail(cat("file ends before the basePoseToMeshBind matrix of ", quoteText(o.name)));
      auto bindV = numbersOnLine(r, line, 16, "basePoseToMeshBind");
      if (!nextData(&line)) r.fail(cat("file ends before the scale of ", quoteText(o.name)));
      std::vector<float> sf, rf, tf;
      auto s = numbersOnLine(r, line, 3, "scale", &sf);
      if (s[0] == 0 || s[1] == 0 || s[2] == 0) r.fail(cat("scale of ", quoteText(o.name), " has a zero component: the implicit would be degenerate"));
      if (!nextData(&line)) r.fail(cat("file ends before the rotation of ", quoteText(o.name)));
      auto rot = numbersOnLine(r, line, 3, "rotation (radians)", &rf);
      if (!nextData(&line)) r.fail(cat("file ends before the translation of ", quoteText(o.name)));
      auto tr = numbersOnLine(r, line, 3, "translation", &tf);
      o.hasSdkRecord = true;
      o.sdkScale = Vec3f(sf[0], sf[1], sf[2]);
      o.sdkRotation = Vec3f(rf[0], rf[1], rf[2]);
      o.sdkTranslation = Vec3f(tf[0], tf[1], tf[2]);
      o.toHair = Mat4::fromRowMajor(bindV.data()) * Mat4::scale(s[0], s[1], s[2]) * Mat4::rotationX(rot[0]) *
                 Mat4::rotationY(rot[1]) * Mat4::rotationZ(rot[2]) * Mat4::translation(tr[0], tr[1], tr[2]);
      parsed.push_back(o);
      pending.clear();
      pendingName.clear();
    }
  }
  bool ok = true;
  Mat4 inv = asset->initialTotalTransform.inverse(&ok);
  if (!ok) fail(path, "InitialTotalTransform", "matrix is singular");
  for (auto& o : parsed) {
    o.toHair = o.toHair * inv;
    o.toObject = o.toHair.inverse(&ok);
    if (!ok) fail(path, o.name, "implicit transform is singular");
    asset->obstacles.push_back(o);
  }
  if (parsed.empty()) r.fail("no implicits ('s' or 'c' blocks) found");
  if (!haveItt) asset->notes.push_back("collision objects: no 'InitialTotalTransform' found; identity used");
  asset->notes.push_back(cat("collision objects: ", parsed.size(),
                             " implicits built as bind * S * Rx * Ry * Rz * T * inverse(InitialTotalTransform)"));
  asset->source += (asset->source.empty() ? "" : ", ") + path;
}

HeadAnimation loadRecordedTransforms(const std::string& path, bool accumulate) {
  LineReader r = LineReader::open(path, "the SDK 11 recorded transforms (16 numbers per frame)");
  HeadAnimation a;
  a.source = path;
  std::string_view line;
  while (r.next(&line)) {
    if (trim(line).empty()) continue;
    std::vector<float> vf;
    auto v = numbersOnLine(r, line, 16, "a row-major 4x4 head transform", &vf);
    a.frames.push_back(Mat4::fromRowMajor(v.data()));
    if (accumulate) {
      std::array<float, 16> f{};
      std::copy(vf.begin(), vf.end(), f.begin());
      a.increments.push_back(f);
    }
  }
  if (a.frames.empty()) fail(path, "", "no transforms found");
  if (accumulate) {
    for (size_t f = 1; f < a.frames.size(); ++f) a.frames[f] = a.frames[f - 1] * a.frames[f];
    a.source += " (per-frame increments, accumulated)";
  }
  return a;
}

namespace {
uint32_t le32(const std::string& d, size_t off) {
  uint32_t v;
  std::memcpy(&v, d.data() + off, 4);
  return v;
}
int maskShift(uint32_t m) {
  if (m == 0) return -1;
  int s = 0;
  while (!(m & 1u)) { m >>= 1; ++s; }
  return s;
}
}  // namespace

std::vector<Image8> loadDdsLevels(const std::string& path) {
  std::string d = readWholeFile(path);
  if (d.size() < 128) fail(path, cat("byte ", d.size()), "file is shorter than the 128-byte DDS header");
  if (d.compare(0, 4, "DDS ") != 0) fail(path, "byte 0", "missing 'DDS ' magic: not a DDS file");
  if (le32(d, 4) != 124) fail(path, "byte 4", cat("DDS header size is ", le32(d, 4), ", expected 124"));
  uint32_t h = le32(d, 12), w = le32(d, 16);
  if (w == 0 || h == 0 || w > kMaxImageSide || h > kMaxImageSide)
    fail(path, "byte 12", cat("image size ", w, "x", h, " is outside 1..", kMaxImageSide));
  uint32_t pfFlags = le32(d, 80), fourcc = le32(d, 84), bits = le32(d, 88);
  if (pfFlags & 0x4) fail(path, "byte 84", "compressed (FourCC) DDS is not supported: save the map as uncompressed 32-bit RGBA");
  if (!(pfFlags & 0x40) || bits != 32 || fourcc != 0)
    fail(path, "byte 80", cat("unsupported pixel format (flags 0x", std::hex, pfFlags, std::dec, ", ", bits, " bits): expected uncompressed 32-bit"));
  uint32_t masks[4] = {le32(d, 92), le32(d, 96), le32(d, 100), (pfFlags & 0x1) ? le32(d, 104) : 0u};
  int shift[4];
  for (int c = 0; c < 4; ++c) shift[c] = maskShift(masks[c]);
  // DDSD_MIPMAPCOUNT (0x20000) says how many levels follow the first, each half the size.
  const uint32_t levels = (le32(d, 8) & 0x20000) ? std::max(1u, std::min(le32(d, 28), 32u)) : 1u;
  std::vector<Image8> out;
  uint64_t at = 128;
  for (uint32_t l = 0; l < levels; ++l) {
    const uint32_t lw = std::max(1u, w >> l), lh = std::max(1u, h >> l);
    const uint64_t need = at + uint64_t(lw) * lh * 4;
    if (d.size() < need) fail(path, cat("byte ", d.size()), cat("truncated: level ", l, " (", lw, "x", lh, ") needs ", need, " bytes"));
    Image8 img;
    img.source = l == 0 ? path : cat(path, " level ", l);
    img.width = int(lw);
    img.height = int(lh);
    img.channels = 4;
    img.texels.resize(size_t(lw) * lh * 4);
    for (size_t i = 0; i < size_t(lw) * lh; ++i) {
      uint32_t px = le32(d, size_t(at) + 4 * i);
      for (int c = 0; c < 4; ++c) img.texels[4 * i + c] = shift[c] < 0 ? 255 : uint8_t((px >> shift[c]) & 0xFF);
    }
    out.push_back(std::move(img));
    at = need;
  }
  return out;
}

Image8 loadDds(const std::string& path) { return std::move(loadDdsLevels(path).front()); }

Image8 loadRaw8(const std::string& path, int width, int height) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide)
    fail(path, "", cat("raw map size ", width, "x", height, " is outside 1..", kMaxImageSide));
  std::string d = readWholeFile(path);
  if (d.size() != size_t(width) * size_t(height))
    fail(path, cat("byte ", d.size()), cat("a ", width, "x", height, " 8-bit raw map has ", size_t(width) * height, " bytes, the file has ", d.size()));
  Image8 img;
  img.source = path;
  img.width = width;
  img.height = height;
  img.channels = 1;
  img.texels.assign(d.begin(), d.end());
  return img;
}

std::vector<std::array<uint32_t, 3>> loadTriangulation(const std::string& path, uint32_t guideCount) {
  LineReader r = LineReader::open(path, "the SDK 11 guide triangulation (three guide indices per line)");
  std::vector<std::array<uint32_t, 3>> tris;
  std::string_view line;
  while (r.next(&line)) {
    auto t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    auto tok = splitWs(t);
    if (tok.size() != 3) r.fail(cat("expected three guide indices, found ", quoteText(t)));
    std::array<uint32_t, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      int64_t v = parseInt(r, tok[k], "a guide index");
      if (v < 0 || v >= int64_t(guideCount)) r.fail(cat("guide index ", v, " is outside 0..", guideCount - 1));
      tri[k] = uint32_t(v);
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) r.fail("a triangle repeats a guide");
    tris.push_back(tri);
  }
  if (tris.empty()) fail(path, "", "no triangles found");
  return tris;
}

}  // namespace hairref
