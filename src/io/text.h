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

// Text from a file as an error message quotes it: at most `shown` characters, bytes that are
// not printable as \xNN, and "... (N bytes)" when cut (a wrong file must not print a 6 KB line).
std::string quoteText(std::string_view s, size_t shown = 60);
// What a file's first bytes look like ("binary data", "a PNG image", "a TressFX .tfx file",
// "text starting 'x y z'", ...), for errors that say which format was expected.
std::string looksLike(std::string_view head);

class LineReader {
 public:
  // format: what this reader expects, named in an error on the first lines with what the
  // file looks like instead ("" names nothing).
  LineReader(std::string path, std::string text, std::string format = "");
  static LineReader open(const std::string& path, std::string format = "") {
    return LineReader(path, readWholeFile(path), std::move(format));
  }
  // Next line without its terminator (CR LF or LF); false at end.
  bool next(std::string_view* line);
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string path_, text_, format_;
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
