// A minimal streaming JSON writer for the output formats (private to codec/). Here rather than
// nlohmann's json because the documents are fixed in shape and nlohmann costs ~10 s of compile time
// per translation unit; the tests parse the output with nlohmann, independently.
#pragma once
#include <charconv>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace lodglobe::detail {

class JsonWriter {
 public:
  JsonWriter& begin_object() { return open('{'); }
  JsonWriter& end_object() { return close('}'); }
  JsonWriter& begin_array() { return open('['); }
  JsonWriter& end_array() { return close(']'); }
  JsonWriter& key(std::string_view k) {
    separate();
    put_string(k);
    s_ += ':';
    after_key_ = true;
    return *this;
  }
  // Shortest text that reads back as the same double (so a float's value is kept exactly, too).
  JsonWriter& value(double v) {
    if (!std::isfinite(v)) throw std::invalid_argument("JSON has no NaN or infinity");
    separate();
    char buf[32];
    append_chars(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
    return *this;
  }
  JsonWriter& value(uint64_t v) { return integer(v); }
  JsonWriter& value(int64_t v) { return integer(v); }
  JsonWriter& value(int v) { return integer(v); }
  JsonWriter& value(bool v) {
    separate();
    s_ += v ? "true" : "false";
    return *this;
  }
  JsonWriter& value(std::string_view v) {
    separate();
    put_string(v);
    return *this;
  }
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  template <class T>
  JsonWriter& field(std::string_view k, const T& v) { return key(k).value(v); }
  std::string& text() { return s_; }  // appendable: bulk arrays are written straight into it
  // Call before appending an array element to text() directly.
  void separate() {
    if (after_key_) after_key_ = false;
    else if (!first_.empty() && !first_.back()) s_ += ',';
    if (!first_.empty()) first_.back() = false;
  }

 private:
  // Character by character: GCC 12 at -O3 reports a false -Wrestrict overlap for string::append of
  // a local buffer once it is inlined this deep.
  void append_chars(const char* b, const char* e) {
    for (; b != e; ++b) s_.push_back(*b);
  }
  template <class I>
  JsonWriter& integer(I v) {
    separate();
    char buf[24];
    append_chars(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
    return *this;
  }
  JsonWriter& open(char c) {
    separate();
    s_ += c;
    first_.push_back(true);
    return *this;
  }
  JsonWriter& close(char c) {
    first_.pop_back();
    s_ += c;
    return *this;
  }
  // Escapes what JSON requires and replaces bytes that are not valid UTF-8 by U+FFFD, so a name
  // from the user can never make the document unreadable.
  void put_string(std::string_view v) {
    s_ += '"';
    for (size_t i = 0; i < v.size();) {
      const auto c = static_cast<unsigned char>(v[i]);
      if (c < 0x80) {
        if (c == '"' || c == '\\') s_ += '\\', s_ += char(c);
        else if (c < 0x20) {
          static const char hex[] = "0123456789abcdef";
          s_ += "\\u00";
          s_ += hex[c >> 4];
          s_ += hex[c & 15];
        } else {
          s_ += char(c);
        }
        ++i;
        continue;
      }
      const size_t n = utf8_length(v, i);
      if (n == 0) s_ += "\xEF\xBF\xBD", ++i;
      else s_.append(v.substr(i, n)), i += n;
    }
    s_ += '"';
  }
  // Length of the valid UTF-8 sequence at v[i] (a lead byte >= 0x80), 0 when invalid.
  static size_t utf8_length(std::string_view v, size_t i) {
    const auto c = static_cast<unsigned char>(v[i]);
    const size_t n = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
    if (n == 0 || i + n > v.size()) return 0;
    uint32_t cp = c & (0x7F >> n);
    for (size_t k = 1; k < n; ++k) {
      const auto d = static_cast<unsigned char>(v[i + k]);
      if ((d & 0xC0) != 0x80) return 0;
      cp = cp << 6 | (d & 0x3F);
    }
    const uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < min[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;  // overlong, too big, surrogate
    return n;
  }

  std::string s_;
  std::vector<bool> first_;  // per open container: nothing written in it yet
  bool after_key_ = false;
};

}  // namespace lodglobe::detail
