#include "io/exr.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStdIO.h>

#include <cstring>

#include "core/error.h"
#include "io/text.h"

namespace hairref {

void writeExr(const std::string& path, int w, int h, const std::vector<float>& rgb,
              const std::vector<std::pair<std::string, const std::vector<float>*>>& extra) {
  try {
    Imf::Header header(w, h);
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    for (auto& [name, data] : extra) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(path.c_str(), header);
    Imf::FrameBuffer fb;
    const size_t px = sizeof(float) * 3, row = px * size_t(w);
    for (int c = 0; c < 3; ++c)
      fb.insert(c == 0 ? "R" : c == 1 ? "G" : "B",
                Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(rgb.data() + c)), px, row));
    for (auto& [name, data] : extra)
      fb.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(data->data())), sizeof(float),
                                 sizeof(float) * size_t(w)));
    file.setFrameBuffer(fb);
    file.writePixels(h);
  } catch (const std::exception& e) {
    fail(path, "", std::string("cannot write EXR: ") + e.what());
  }
}

namespace {

// Sizes of the fixed-size attribute types of the OpenEXR file format (0: variable).
int exrFixedSize(const std::string& type) {
  static const std::pair<const char*, int> sizes[] = {
      {"box2i", 16}, {"box2f", 16}, {"compression", 1}, {"lineOrder", 1}, {"envmap", 1}, {"deepImageState", 1},
      {"float", 4}, {"int", 4}, {"double", 8}, {"rational", 8}, {"timecode", 8}, {"v2i", 8}, {"v2f", 8}, {"v2d", 16},
      {"v3i", 12}, {"v3f", 12}, {"v3d", 24}, {"m33f", 36}, {"m33d", 72}, {"m44f", 64}, {"m44d", 128},
      {"chromaticities", 32}, {"keycode", 28}, {"tiledesc", 9}};
  for (const auto& [name, bytes] : sizes)
    if (type == name) return bytes;
  return 0;
}

// Walks the header's attributes (name, type, 4-byte size, value) before OpenEXR does: it
// allocates each value at the size the file claims, so an 81-byte file claiming a 2 GB
// attribute kept it busy for seconds (the long fuzz run). Every size must fit in the file.
// At most 2^26 pixels (8192 x 8192): far past any frame hairref writes or reads, and a bound
// on what a header alone can make it allocate (the long fuzz run found an 81-byte file whose
// data window asked for gigabytes).
void checkExrWindow(const std::string& path, const std::string& place, int64_t w, int64_t h) {
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536 || w * h > (int64_t(1) << 26))
    fail(path, place, cat("data window ", w, " x ", h, " is out of range (at most 2^26 pixels)"));
}

void checkExrHeader(const std::string& path, const std::string& b) {
  if (b.compare(0, 4, "\x76\x2f\x31\x01") != 0)
    fail(path, "byte 0", "is not an OpenEXR image; it looks like " + looksLike(b));
  size_t at = 8;  // magic and version
  auto cstring = [&](const char* what) {
    const size_t end = b.find('\0', at);
    if (end == std::string::npos || end - at > 255) fail(path, cat("byte ", at), cat("the header's ", what, " is not a terminated name"));
    std::string s = b.substr(at, end - at);
    at = end + 1;
    return s;
  };
  while (true) {
    if (at >= b.size()) fail(path, cat("byte ", at), "the header ends before its terminating null (cut short?)");
    if (b[at] == '\0') return;
    const std::string name = cstring("attribute name"), type = cstring("attribute type");
    if (b.size() - at < 4) fail(path, cat("byte ", at), cat("attribute ", quoteText(name), " has no size (cut short?)"));
    int32_t size;
    std::memcpy(&size, b.data() + at, 4);
    at += 4;
    if (size < 0 || size_t(size) > b.size() - at)
      fail(path, cat("byte ", at - 4), cat("attribute ", quoteText(name), " (", quoteText(type), ") claims ", size, " bytes; the file has ",
                                           b.size() - at, " left"));
    // OpenEXR parses the types it knows from the stream, whatever the size says: a size
    // that disagrees with the type puts it out of step with the walk (and its next
    // "attribute" anywhere). Fixed-size types must have their size, a channel list must
    // end exactly at it, and a preview's pixels must be what its size holds.
    const std::string bad = cat("attribute ", quoteText(name), " of type ", quoteText(type), " has size ", size);
    const int fixed = exrFixedSize(type);
    if (fixed > 0 && size != fixed) fail(path, cat("byte ", at - 4), cat(bad, "; the type is ", fixed, " bytes"));
    if (name == "dataWindow" && type == "box2i") {
      // Bounded here, before OpenEXR: its reader allocates line buffers for the window's
      // width as it opens the file (found by fuzzing: a 574-byte file with a 458,753-pixel-wide
      // window timed out in those allocations).
      int32_t box[4];
      std::memcpy(box, b.data() + at, 16);
      checkExrWindow(path, cat("byte ", at), int64_t(box[2]) - box[0] + 1, int64_t(box[3]) - box[1] + 1);
    }
    if (type == "chlist") {
      size_t c = at;
      const size_t end = at + size_t(size);
      while (c < end && b[c] != '\0') {
        const size_t z = b.find('\0', c);
        if (z == std::string::npos || z + 1 + 16 > end) fail(path, cat("byte ", c), cat(bad, ", and its channels run past it"));
        c = z + 1 + 16;  // name, then pixel type, pLinear, 3 reserved, x and y sampling
      }
      if (c + 1 != end) fail(path, cat("byte ", at - 4), cat(bad, ", but its channels end at byte ", c + 1));
    }
    if (type == "preview") {
      uint32_t pw = 0, ph = 0;
      if (size >= 8) {
        std::memcpy(&pw, b.data() + at, 4);
        std::memcpy(&ph, b.data() + at + 4, 4);
      }
      if (size < 8 || uint64_t(pw) * ph * 4 + 8 != uint64_t(size))
        fail(path, cat("byte ", at - 4), cat(bad, ", not a ", pw, " x ", ph, " preview"));
    }
    at += size_t(size);
  }
}

}  // namespace

std::vector<float> readExrRgb(const std::string& path, int* w, int* h) {
  // Read once: the header walk and OpenEXR (from memory) see the same bytes.
  const std::string bytes = readWholeFile(path);
  checkExrHeader(path, bytes);
  try {
    Imf::StdISStream stream;
    stream.str(bytes);
    Imf::InputFile file(stream);
    Imath::Box2i dw = file.header().dataWindow();
    *w = dw.max.x - dw.min.x + 1;
    *h = dw.max.y - dw.min.y + 1;
    checkExrWindow(path, "header", *w, *h);  // the header walk checked the attribute; this is the window OpenEXR read
    std::vector<float> rgb(size_t(*w) * size_t(*h) * 3, 0.0f);
    Imf::FrameBuffer fb;
    const size_t px = sizeof(float) * 3, row = px * size_t(*w);
    // Slice::Make places the window's first pixel at the pointer: the window's origin may be
    // negative (an offset the unsigned arithmetic of a hand-made base would wrap).
    for (int c = 0; c < 3; ++c)
      fb.insert(c == 0 ? "R" : c == 1 ? "G" : "B", Imf::Slice::Make(Imf::FLOAT, rgb.data() + c, dw, px, row));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return rgb;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    fail(path, "", std::string("cannot read EXR: ") + e.what());
  }
}

}  // namespace hairref
