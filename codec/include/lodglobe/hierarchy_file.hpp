// The provisional hierarchy file (format "lodglobe-hierarchy", version 0): the Hierarchy as plain
// little-endian arrays behind a JSON metadata block, guarded by a CRC-32. It exists so that
// `lodglobe build` and `lodglobe extract` work end to end; the compact streaming format (Draco base
// mesh, entropy-coded vertex splits in chunks) replaces it (codec/FORMAT.md, issue 3).
//
// Layout: "LODGLOBE" | u32 version (0) | u32 flags (0) | u64 json_bytes | json | arrays... | u32 crc
// Each array: u64 element count | raw elements. Arrays in order: positions (f64 x3), original
// values (f64), locked (u8), base vertices (u32), base values (f64), base triangles (u32 x3),
// removed (u32), detail (f64), ring offsets (u32), ring (u32), coarse offsets (u32), coarse (u8 x3).
// The CRC-32 (IEEE) covers every byte before it.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "lodglobe/hierarchy.hpp"

namespace lodglobe {

constexpr uint32_t kHierarchyFileVersion = 0;

struct HierarchyFile {
  Hierarchy hierarchy;
  nlohmann::json metadata;  // name, source, variable, units, build command, version, ...
};

// Writes atomically: a temporary file beside `path`, flushed and fsync'ed, then renamed.
void write_hierarchy_file(const std::string& path, const Hierarchy& h, const nlohmann::json& metadata);

// Validates everything (magic, version, sizes against the file size, CRC, ids, offsets) and throws
// InputError naming the file and the part that is wrong.
HierarchyFile read_hierarchy_file(const std::string& path);
// The same from bytes in memory (`name` is used in messages).
HierarchyFile parse_hierarchy_file(const std::string& name, const std::vector<char>& bytes);

uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

}  // namespace lodglobe
