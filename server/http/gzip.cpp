#include "gzip.hpp"

#include <zlib.h>

#include <cctype>
#include <stdexcept>

namespace lodglobe::serve {

std::string gzip_compress(std::string_view data, int level) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer rather than a zlib one (what browsers expect).
  if (deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw std::runtime_error("deflateInit2 failed");
  std::string out(deflateBound(&z, uLong(data.size())) + 32, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = uInt(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  const int rc = deflate(&z, Z_FINISH);
  const size_t produced = z.total_out;
  deflateEnd(&z);
  if (rc != Z_STREAM_END) throw std::runtime_error("gzip: deflate did not finish");
  out.resize(produced);
  return out;
}

bool accepts_gzip(std::string_view h) {
  size_t i = 0;
  while (i < h.size()) {
    size_t end = h.find(',', i);
    if (end == std::string_view::npos) end = h.size();
    std::string_view item = h.substr(i, end - i);
    i = end + 1;
    std::string_view coding = item.substr(0, item.find(';'));
    while (!coding.empty() && std::isspace((unsigned char)coding.front())) coding.remove_prefix(1);
    while (!coding.empty() && std::isspace((unsigned char)coding.back())) coding.remove_suffix(1);
    std::string c(coding);
    for (char& ch : c) ch = char(std::tolower((unsigned char)ch));
    if (c != "gzip" && c != "*") continue;
    const size_t q = item.find("q=");
    if (q != std::string_view::npos) {
      const std::string qv(item.substr(q + 2));
      if (std::strtod(qv.c_str(), nullptr) <= 0) continue;
    }
    return true;
  }
  return false;
}

}  // namespace lodglobe::serve
