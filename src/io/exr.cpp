#include "io/exr.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>

#include "core/error.h"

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

std::vector<float> readExrRgb(const std::string& path, int* w, int* h) {
  try {
    Imf::InputFile file(path.c_str());
    Imath::Box2i dw = file.header().dataWindow();
    *w = dw.max.x - dw.min.x + 1;
    *h = dw.max.y - dw.min.y + 1;
    if (*w <= 0 || *h <= 0 || *w > 65536 || *h > 65536) fail(path, "header", "image size out of range");
    std::vector<float> rgb(size_t(*w) * size_t(*h) * 3, 0.0f);
    Imf::FrameBuffer fb;
    const size_t px = sizeof(float) * 3, row = px * size_t(*w);
    char* base = reinterpret_cast<char*>(rgb.data()) - (size_t(dw.min.x) * px + size_t(dw.min.y) * row);
    for (int c = 0; c < 3; ++c) fb.insert(c == 0 ? "R" : c == 1 ? "G" : "B", Imf::Slice(Imf::FLOAT, base + c * sizeof(float), px, row));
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
