#pragma once
// One error type for every user-facing failure: it names the file, the place in it
// (line, byte offset or key) and what is wrong, so the CLI can print one line and exit
// non-zero.
#include <sstream>
#include <stdexcept>
#include <string>

namespace hairref {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// "file:place: what"
inline std::string where(const std::string& file, const std::string& place) {
  return place.empty() ? file : file + ":" + place;
}

[[noreturn]] inline void fail(const std::string& file, const std::string& place, const std::string& what) {
  throw Error(where(file, place) + ": " + what);
}

template <class... Args>
std::string cat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

}  // namespace hairref
