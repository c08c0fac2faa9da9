// The .lod file (format version 1, codec/FORMAT.md): the progressive stream of one data set.
//
//   header | metadata (JSON) | chunk index | base mesh (Draco) | chunk 0 | chunk 1 | ...
//
// A chunk holds `chunk_records` consecutive vertex-split records, entropy-coded with its own coder
// state and guarded by its own CRC-32C, so a server can send chunk i alone and a cache can keep it
// as an immutable object. LodFile validates the container (magic, version, sizes, every CRC) and
// hands out the pieces as byte spans; it does not decode them (stream_decoder.hpp does).
// Depends on the standard library and nlohmann-json only (it is also compiled to WebAssembly).
#pragma once
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace lodglobe {

constexpr uint32_t kLodFormatVersion = 2;  // 2: records on a lattice

struct ChunkInfo {
  uint64_t offset = 0;        // absolute byte offset of the chunk in the file
  uint32_t size = 0;          // bytes
  uint32_t first_record = 0;  // index of its first record (0 = the first vertex after the base)
  uint32_t record_count = 0;
  uint32_t crc32c = 0;        // of the chunk's bytes
};

class LodFile {
 public:
  // Reads (memory-maps) and validates `path`; throws InputError naming the file and the part that
  // is wrong (truncated, wrong magic or version, CRC mismatch of the header, base or chunk i, ...).
  static LodFile open(const std::string& path);
  // The same from bytes in memory; `name` is used in messages.
  static LodFile from_bytes(const std::string& name, std::vector<uint8_t> bytes);

  const std::string& name() const { return name_; }
  const nlohmann::json& metadata() const { return metadata_; }
  uint64_t n() const { return n_; }             // vertices at full resolution
  uint64_t m() const { return m_; }             // vertices of the base mesh
  uint64_t record_count() const { return n_ - m_; }
  size_t chunk_count() const { return chunks_.size(); }
  const ChunkInfo& chunk(size_t i) const { return chunks_.at(i); }
  // The chunk that holds record r.
  size_t chunk_of_record(uint64_t r) const;

  std::span<const uint8_t> bytes() const { return {data_, size_}; }
  std::span<const uint8_t> base_bytes() const { return {data_ + base_offset_, size_t(base_size_)}; }  // Draco
  std::span<const uint8_t> chunk_bytes(size_t i) const {
    const ChunkInfo& c = chunk(i);
    return {data_ + c.offset, c.size};
  }

 private:
  void validate();
  std::string name_;
  std::shared_ptr<const void> storage_;  // mapping or vector that owns the bytes
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  nlohmann::json metadata_;
  uint64_t n_ = 0, m_ = 0;
  uint32_t chunk_records_ = 1;
  uint64_t base_offset_ = 0, base_size_ = 0;
  std::vector<ChunkInfo> chunks_;
};

uint32_t crc32c(const void* data, size_t size, uint32_t crc = 0);

// The file's bytes from its parts (metadata must hold "stream" with n and m).
std::vector<uint8_t> assemble_lod(const nlohmann::json& metadata, std::span<const uint8_t> base,
                                  const std::vector<std::vector<uint8_t>>& chunks);
// Writes atomically: a temporary file beside `path`, fsync'ed, then renamed over it, so an
// interrupted build never leaves a file that looks complete.
void write_file_atomically(const std::string& path, std::span<const uint8_t> bytes);

}  // namespace lodglobe
