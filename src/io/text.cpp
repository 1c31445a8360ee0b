#include "io/text.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace hairref {

std::string readWholeFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "", "cannot open file (check the path, or --assets / HAIRREF_ASSETS)");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

LineReader::LineReader(std::string path, std::string text) : path_(std::move(path)), text_(std::move(text)) {}

bool LineReader::next(std::string_view* line) {
  if (pos_ >= text_.size()) return false;
  size_t end = text_.find('\n', pos_);
  if (end == std::string::npos) end = text_.size();
  std::string_view l(text_.data() + pos_, end - pos_);
  if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  pos_ = end + 1;
  ++line_;
  *line = l;
  return true;
}

void LineReader::fail(const std::string& what) const { hairref::fail(path_, "line " + std::to_string(line_), what); }

std::vector<std::string_view> splitWs(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    size_t j = i;
    while (j < s.size() && !(s[j] == ' ' || s[j] == '\t' || s[j] == '\r')) ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool startsWith(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

double parseFinite(const LineReader& r, std::string_view tok, const char* what) {
  double v = 0;
  const char* b = tok.data();
  if (!tok.empty() && tok[0] == '+') ++b;
  auto res = std::from_chars(b, tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    r.fail(cat("expected a number for ", what, ", found '", tok, "'"));
  if (!std::isfinite(v)) r.fail(cat(what, " is not finite ('", tok, "'): NaN and Inf are not accepted"));
  return v;
}

int64_t parseInt(const LineReader& r, std::string_view tok, const char* what) {
  int64_t v = 0;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    r.fail(cat("expected an integer for ", what, ", found '", tok, "'"));
  return v;
}

}  // namespace hairref
