// Static files from --web: URL path → file under the root, refusing every way out of it.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace lodglobe::serve {

// Decodes %XX escapes; nullopt for a malformed escape or an encoded NUL (never a valid file name).
std::optional<std::string> percent_decode(std::string_view s);

// The MIME type for a file name's extension (application/octet-stream when unknown).
std::string_view mime_type(std::string_view filename);

struct StaticLookup {
  enum Kind { found, not_found, forbidden } kind = not_found;
  std::filesystem::path path;  // when found: a regular file inside the root
  std::string detail;          // when not: why, for the error body
};

// `url_path` is the request path without the query, still percent-encoded. "/" and directories
// map to index.html. Refused (forbidden): any ".." segment, backslashes, NULs, bad escapes, and a
// path that — once symlinks are resolved — lands outside the canonical root.
StaticLookup resolve_static(const std::filesystem::path& root, std::string_view url_path);

}  // namespace lodglobe::serve
