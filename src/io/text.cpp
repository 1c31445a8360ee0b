#include "io/text.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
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

std::string quoteText(std::string_view s, size_t shown) {
  std::string q = "'";
  size_t i = 0;
  for (; i < s.size() && q.size() <= shown; ++i) {  // the quote's characters, escapes included
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7F) {
      q += char(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      q += hex;
    }
  }
  q += "'";
  if (i < s.size()) q += cat("... (", s.size(), " bytes)");
  return q;
}

std::string looksLike(std::string_view h) {
  auto starts = [&](std::string_view p) { return h.substr(0, p.size()) == p; };
  if (h.empty()) return "an empty file";
  if (starts("\x89PNG")) return "a PNG image";
  if (starts("DDS ")) return "a DDS texture";
  if (starts("\x93NUMPY")) return "a .npy array";
  if (starts("v/1\x01")) return "an OpenEXR image";
  if (starts("HAIR")) return "a cyHair .hair file";
  if (starts("{")) return "JSON";
  size_t nul = 0, n = std::min<size_t>(h.size(), 512);
  for (size_t i = 0; i < n; ++i) nul += h[i] == '\0';
  if (nul > 0) {
    // TressFX .tfx files open with a float version (3.x or 4.x) and a strand count.
    if (h.size() >= 8) {
      float version;
      std::memcpy(&version, h.data(), 4);
      if (version >= 2.0f && version < 5.0f) return "a TressFX .tfx file (binary)";
    }
    return "binary data";
  }
  const size_t eol = h.find('\n');
  return "text starting " + quoteText(h.substr(0, eol == std::string_view::npos ? h.size() : eol), 30);
}

LineReader::LineReader(std::string path, std::string text, std::string format)
    : path_(std::move(path)), text_(std::move(text)), format_(std::move(format)) {}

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

void LineReader::fail(const std::string& what) const {
  // On the first lines a wrong file is likelier than a wrong line: say what was expected
  // and what the file looks like.
  const std::string hint = !format_.empty() && line_ <= 2 ? cat("; this reads ", format_, ", and the file looks like ", looksLike(text_)) : "";
  hairref::fail(path_, "line " + std::to_string(line_), what + hint);
}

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
    r.fail(cat("expected a number for ", what, ", found ", quoteText(tok)));
  if (!std::isfinite(v)) r.fail(cat(what, " is not finite (", quoteText(tok), "): NaN and Inf are not accepted"));
  return v;
}

int64_t parseInt(const LineReader& r, std::string_view tok, const char* what) {
  int64_t v = 0;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    r.fail(cat("expected an integer for ", what, ", found ", quoteText(tok)));
  return v;
}

}  // namespace hairref
