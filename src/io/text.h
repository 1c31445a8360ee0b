#pragma once
// Line-oriented text reading with positions, for the SDK 11 and OBJ text formats.
// Numbers are parsed strictly (std::from_chars): garbage, NaN and Inf are errors that
// name the file and line.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hairref {

std::string readWholeFile(const std::string& path);  // throws Error naming the file

class LineReader {
 public:
  LineReader(std::string path, std::string text);
  static LineReader open(const std::string& path) { return LineReader(path, readWholeFile(path)); }
  // Next line without its terminator (CR LF or LF); false at end.
  bool next(std::string_view* line);
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string path_, text_;
  size_t pos_ = 0;
  int line_ = 0;
};

std::vector<std::string_view> splitWs(std::string_view s);
std::string_view trim(std::string_view s);
// Parse a finite number; on failure throws naming reader's file:line and the token.
double parseFinite(const LineReader& r, std::string_view tok, const char* what);
int64_t parseInt(const LineReader& r, std::string_view tok, const char* what);
bool startsWith(std::string_view s, std::string_view p);

}  // namespace hairref
