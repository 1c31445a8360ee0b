#pragma once
// SHA-256 (FIPS 180-4), used to fingerprint buffers and scenes in manifests.
#include <cstddef>
#include <cstdint>
#include <string>

namespace hairref {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t n);
  std::string hexDigest();  // finalizes

 private:
  void block(const uint8_t* p);
  uint32_t h_[8];
  uint8_t buf_[64];
  size_t bufLen_ = 0;
  uint64_t totalBytes_ = 0;
};

std::string sha256Hex(const void* data, size_t n);

}  // namespace hairref
