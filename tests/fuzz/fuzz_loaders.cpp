// libFuzzer targets for every loader and parser (issue 15; docs/testing.md, "Fuzzing"). One
// source, one executable per target: CMake compiles it with HAIRREF_FUZZ_TARGET naming the
// loader. Each input is written to a scratch file (the loaders read paths) and loaded; a
// hairref::Error is the expected answer to bad input. Anything else (another exception, a
// sanitizer report, a crash, an allocation past libFuzzer's limit) is a finding.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <string>

#include "core/error.h"
#include "io/exr.h"
#include "io/formats.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "io/sdk11.h"
#include "oracle/diff.h"
#include "pipeline/scene.h"

#ifndef HAIRREF_FUZZ_TARGET
#error "HAIRREF_FUZZ_TARGET names the loader (CMakeLists.txt, HAIRREF_FUZZ)"
#endif

using namespace hairref;

namespace {

const std::string& scratch(const char* ext) {
  static std::map<std::string, std::string> paths;
  std::string& p = paths[ext];
  if (p.empty()) p = "/tmp/hairref_fuzz_" + std::to_string(::getpid()) + "_" + HAIRREF_FUZZ_TARGET + ext;
  return p;
}

const std::string& write(const uint8_t* data, size_t size, const char* ext) {
  const std::string& p = scratch(ext);
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p;
}

// Each loader on the bytes as its file.
const std::map<std::string, std::function<void(const uint8_t*, size_t)>>& targets() {
  static const std::map<std::string, std::function<void(const uint8_t*, size_t)>> t = {
      {"sdk11_hair", [](const uint8_t* d, size_t n) { HairAsset a; loadSdk11Hair(write(d, n, ".txt"), {}, &a); }},
      {"sdk11_collisions", [](const uint8_t* d, size_t n) { HairAsset a; loadSdk11Collisions(write(d, n, ".txt"), &a); }},
      {"recorded_transforms", [](const uint8_t* d, size_t n) { loadRecordedTransforms(write(d, n, ".txt"), true); }},
      {"triangulation", [](const uint8_t* d, size_t n) { loadTriangulation(write(d, n, ".txt"), 200); }},
      {"dds", [](const uint8_t* d, size_t n) { loadDdsLevels(write(d, n, ".dds")); }},
      {"raw8", [](const uint8_t* d, size_t n) { loadRaw8(write(d, n, ".raw"), 16, 16); }},
      {"sdkmesh", [](const uint8_t* d, size_t n) { loadSdkMesh(write(d, n, ".sdkmesh")); }},
      {"cyhair", [](const uint8_t* d, size_t n) { HairAsset a; loadCyHair(write(d, n, ".hair"), &a); }},
      {"tfx", [](const uint8_t* d, size_t n) { HairAsset a; loadTfx(write(d, n, ".tfx"), &a); }},
      {"obj", [](const uint8_t* d, size_t n) { loadObj(write(d, n, ".obj")); }},
      {"scene_toml", [](const uint8_t* d, size_t n) { parseScene("fuzz.toml", std::string(reinterpret_cast<const char*>(d), n)); }},
      {"npy", [](const uint8_t* d, size_t n) { readNpy(write(d, n, ".npy")); }},
      {"layout_json",
       [](const uint8_t* d, size_t n) {
         static const uint8_t bin[64] = {};
         const std::string b = write(bin, sizeof bin, ".bin");
         readRawBuffer(b, write(d, n, ".json"));
       }},
      {"png", [](const uint8_t* d, size_t n) { int w, h; readPngLinear(write(d, n, ".png"), &w, &h); }},
      {"exr", [](const uint8_t* d, size_t n) { int w, h; readExrRgb(write(d, n, ".exr"), &w, &h); }},
  };
  return t;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto& run = targets().at(HAIRREF_FUZZ_TARGET);
  try {
    run(data, size);
  } catch (const Error&) {
    // The loader's answer to bad input: a message naming file and place.
  }
  return 0;
}
