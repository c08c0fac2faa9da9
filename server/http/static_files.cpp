#include "static_files.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <utility>

namespace lodglobe::serve {

namespace fs = std::filesystem;

std::optional<std::string> percent_decode(std::string_view s) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') {
      out += s[i];
      continue;
    }
    if (i + 2 >= s.size()) return std::nullopt;
    const int hi = hex(s[i + 1]), lo = hex(s[i + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    const char c = char(hi * 16 + lo);
    if (c == '\0') return std::nullopt;
    out += c;
    i += 2;
  }
  return out;
}

std::string_view mime_type(std::string_view filename) {
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 22> kTypes = {{
      {".html", "text/html; charset=utf-8"},
      {".htm", "text/html; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".wasm", "application/wasm"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".gif", "image/gif"},
      {".webp", "image/webp"},
      {".ico", "image/x-icon"},
      {".txt", "text/plain; charset=utf-8"},
      {".glb", "model/gltf-binary"},
      {".gltf", "model/gltf+json"},
      {".drc", "application/octet-stream"},
      {".ply", "application/octet-stream"},
      {".woff2", "font/woff2"},
      {".lod", "application/octet-stream"},
  }};
  const size_t dot = filename.rfind('.');
  if (dot == std::string_view::npos) return "application/octet-stream";
  std::string ext(filename.substr(dot));
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  for (const auto& [e, t] : kTypes)
    if (e == ext) return t;
  return "application/octet-stream";
}

StaticLookup resolve_static(const fs::path& root, std::string_view url_path) {
  auto refuse = [](std::string why) { return StaticLookup{StaticLookup::forbidden, {}, std::move(why)}; };
  const std::optional<std::string> decoded = percent_decode(url_path);
  if (!decoded) return refuse("malformed percent-encoding in the path");
  if (decoded->empty() || decoded->front() != '/') return refuse("the path must start with /");
  if (decoded->find('\\') != std::string::npos) return refuse("backslashes are not allowed in paths");
  // Segment by segment: ".." is refused outright (not normalised away) so that no spelling of it,
  // encoded or not, can climb out of the root.
  fs::path rel;
  size_t start = 1;
  while (start <= decoded->size()) {
    size_t end = decoded->find('/', start);
    if (end == std::string::npos) end = decoded->size();
    const std::string seg = decoded->substr(start, end - start);
    if (seg == "..") return refuse("'..' is not allowed in paths");
    if (!seg.empty() && seg != ".") rel /= seg;
    start = end + 1;
  }
  std::error_code ec;
  const fs::path croot = fs::canonical(root, ec);
  if (ec) return {StaticLookup::not_found, {}, "the web root is not readable"};
  fs::path p = croot / rel;
  if (fs::is_directory(p, ec)) p /= "index.html";
  const fs::path cp = fs::canonical(p, ec);
  if (ec || !fs::is_regular_file(cp, ec)) return {StaticLookup::not_found, {}, "no such file"};
  // A symlink inside the root may point anywhere: compare the resolved path with the root.
  const auto [ri, pi] = std::mismatch(croot.begin(), croot.end(), cp.begin(), cp.end());
  if (ri != croot.end()) return refuse("the path resolves outside the web root");
  return {StaticLookup::found, cp, {}};
}

}  // namespace lodglobe::serve
