#include "io/exr.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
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

}  // namespace hairref
