// gzip (RFC 1952) in memory, with zlib: lighter than Boost.Iostreams, which would add a compiled
// Boost library for one call.
#pragma once
#include <string>
#include <string_view>

namespace lodglobe::serve {

std::string gzip_compress(std::string_view data, int level = 6);
// True when an Accept-Encoding header value accepts gzip (a token "gzip" or "*" without q=0).
bool accepts_gzip(std::string_view accept_encoding);

}  // namespace lodglobe::serve
