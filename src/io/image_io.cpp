#include "io/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/error.h"
#include "io/text.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>

namespace hairref {

uint8_t linearToSrgb8(float v) {
  if (!(v > 0.0f)) return 0;  // also maps NaN to 0 (the float image keeps the NaN)
  if (v >= 1.0f) return 255;
  double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(double(v), 1.0 / 2.4) - 0.055;
  return uint8_t(std::lround(s * 255.0));
}

float srgb8ToLinear(uint8_t v) {
  double s = v / 255.0;
  return float(s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
}

namespace {

uint32_t bigEndian32(const std::string& b, size_t at) {
  return uint32_t(uint8_t(b[at])) << 24 | uint32_t(uint8_t(b[at + 1])) << 16 | uint32_t(uint8_t(b[at + 2])) << 8 |
         uint32_t(uint8_t(b[at + 3]));
}

// Walks a PNG's chunks before stb decodes it: every chunk must fit in the file and the last
// be IEND, so a cut file is named with the byte where it breaks. Empty IDAT chunks (legal,
// and carrying nothing) are dropped, because stb hands memcpy a null buffer for them (found
// by the png fuzz target).
std::string checkedPngChunks(const std::string& path, const std::string& b) {
  const std::string signature = "\x89PNG\r\n\x1a\n";
  if (b.compare(0, signature.size(), signature) != 0)
    fail(path, "byte 0", "is not a PNG image; it looks like " + looksLike(b));
  if (b.size() > size_t(INT32_MAX)) fail(path, "", "is larger than 2 GiB; not read");
  std::string out = signature;
  size_t at = signature.size();
  uint64_t idat = 0;
  while (true) {
    if (b.size() - at < 12) fail(path, cat("byte ", at), "the file ends inside a chunk header (cut short?)");
    const uint32_t length = bigEndian32(b, at);
    const std::string type = b.substr(at + 4, 4);
    if (length > b.size() - at - 12)
      fail(path, cat("byte ", at), cat("chunk ", quoteText(type), " of ", length, " bytes runs past the end of the file (cut short?)"));
    if (at == signature.size() && (type != "IHDR" || length != 13))
      fail(path, cat("byte ", at), cat("the first chunk is ", quoteText(type), ", not a 13-byte IHDR"));
    if (type == "IDAT") idat += length;
    if (!(type == "IDAT" && length == 0)) out.append(b, at, 12 + length);
    at += 12 + length;
    if (type == "IEND") break;
  }
  // The image the header describes must fit in the data: deflate compresses at most about
  // 1032:1, so IDAT bytes x 1032 bound the filtered scanlines. Without this check an
  // IHDR of 4,390,918 x 65 in a 159-byte file (the long fuzz run) had stb allocate 856 MB.
  const uint64_t w = bigEndian32(b, 16), h = bigEndian32(b, 20);
  const uint8_t depth = uint8_t(b[24]), colour = uint8_t(b[25]);
  const uint64_t channels = colour == 2 ? 3 : colour == 4 ? 2 : colour == 6 ? 4 : 1;
  const uint64_t raw = h * (1 + (w * channels * depth + 7) / 8);
  if (w == 0 || h == 0 || w > 65536 || h > 65536 || w * h > (uint64_t(1) << 26))
    fail(path, "IHDR", cat("image size ", w, " x ", h, " is out of range (at most 2^26 pixels)"));
  if (idat * 1032 < raw)
    fail(path, "IDAT", cat(idat, " bytes of image data cannot inflate to the ", w, " x ", h, " image the header describes (cut short?)"));
  return out;
}

}  // namespace

std::vector<float> readPngLinear(const std::string& path, int* w, int* h) {
  const std::string bytes = checkedPngChunks(path, readWholeFile(path));
  int comps = 0;
  unsigned char* px = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()), int(bytes.size()), w, h,
                                            &comps, 3);
  if (!px) fail(path, "", std::string("cannot read PNG: ") + stbi_failure_reason());
  std::vector<float> rgb(size_t(*w) * size_t(*h) * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = srgb8ToLinear(px[i]);
  stbi_image_free(px);
  return rgb;
}

void writePngLinear(const std::string& path, int w, int h, const std::vector<float>& rgb) {
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = linearToSrgb8(rgb[i]);
  if (!stbi_write_png(path.c_str(), w, h, 3, px.data(), w * 3)) fail(path, "", "cannot write PNG");
}

}  // namespace hairref
