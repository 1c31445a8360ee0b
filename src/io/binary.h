#pragma once
// Bounds-checked little-endian reads from a whole file in memory. Every read names the
// file and byte offset when it would run past the end.
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.h"

namespace hairref {

class ByteReader {
 public:
  ByteReader(std::string path, std::string data) : path_(std::move(path)), data_(std::move(data)) {}
  size_t size() const { return data_.size(); }
  const std::string& path() const { return path_; }
  const char* ptr(uint64_t off) const { return data_.data() + off; }
  void need(uint64_t off, uint64_t bytes, const std::string& what) const {
    if (off > data_.size() || bytes > data_.size() - off)
      fail(path_, cat("byte ", off), cat(what, " needs ", bytes, " bytes but the file has ", data_.size(),
                                         " (truncated file or a wrong count/offset)"));
  }
  template <class T> T get(uint64_t off, const char* what) const {
    need(off, sizeof(T), what);
    T v;
    std::memcpy(&v, data_.data() + off, sizeof(T));
    return v;
  }
  [[noreturn]] void failAt(uint64_t off, const std::string& what) const { fail(path_, cat("byte ", off), what); }

 private:
  std::string path_, data_;
};

}  // namespace hairref
