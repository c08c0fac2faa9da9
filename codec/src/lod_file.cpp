#include "lodglobe/lod_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#ifndef __EMSCRIPTEN__
#include <sys/mman.h>
#endif

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "lodglobe/mesh.hpp"
#include "lodglobe/stream.hpp"

namespace lodglobe {

uint32_t crc32c(const void* data, size_t size, uint32_t crc) {
  // Castagnoli polynomial (reflected 0x82F63B78), slicing by 4 for speed on large files.
  static const auto table = [] {
    std::array<std::array<uint32_t, 256>, 4> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0x82F63B78u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 4; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
    return t;
  }();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  while (size >= 4) {
    crc ^= uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
    crc = table[3][crc & 0xFF] ^ table[2][(crc >> 8) & 0xFF] ^ table[1][(crc >> 16) & 0xFF] ^ table[0][crc >> 24];
    p += 4;
    size -= 4;
  }
  while (size--) crc = table[0][(crc ^ *p++) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

namespace {

constexpr char kMagic[8] = {'L', 'O', 'D', 'G', 'L', 'O', 'B', 'E'};
constexpr size_t kHeaderBytes = 56;
constexpr size_t kIndexEntryBytes = 24;
constexpr uint32_t kMaxMetadataBytes = 64u << 20;

void put32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = uint8_t(v >> (8 * i));
}
void put64(std::vector<uint8_t>& b, size_t at, uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = uint8_t(v >> (8 * i));
}
uint32_t get32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
uint64_t get64(const uint8_t* p) { return uint64_t(get32(p)) | uint64_t(get32(p + 4)) << 32; }

uint32_t header_crc(const uint8_t* data, size_t metadata_bytes, size_t index_bytes) {
  uint32_t c = crc32c(data, 52);
  return crc32c(data + kHeaderBytes, metadata_bytes + index_bytes, c);
}

}  // namespace

std::vector<uint8_t> assemble_lod(const nlohmann::json& metadata, std::span<const uint8_t> base,
                                  const std::vector<std::vector<uint8_t>>& chunks) {
  const std::string json = metadata.dump();
  const StreamParams params = StreamParams::from_json(metadata.at("stream"));
  if (chunks.size() != params.chunk_count()) throw std::logic_error("assemble_lod: chunk count does not match the stream");
  const size_t index_bytes = chunks.size() * kIndexEntryBytes;
  const uint64_t base_offset = kHeaderBytes + json.size() + index_bytes;
  uint64_t total = base_offset + base.size();
  for (const auto& c : chunks) total += c.size();
  std::vector<uint8_t> b(size_t(total), 0);
  std::memcpy(b.data(), kMagic, 8);
  put32(b, 8, kLodFormatVersion);
  put32(b, 12, 0);
  put64(b, 16, total);
  put32(b, 24, uint32_t(json.size()));
  put32(b, 28, uint32_t(chunks.size()));
  put64(b, 32, base_offset);
  put64(b, 40, base.size());
  put32(b, 48, crc32c(base.data(), base.size()));
  std::memcpy(b.data() + kHeaderBytes, json.data(), json.size());
  uint64_t offset = base_offset + base.size();
  std::memcpy(b.data() + base_offset, base.data(), base.size());
  const uint64_t records = params.record_count();
  for (size_t i = 0; i < chunks.size(); ++i) {
    const size_t at = kHeaderBytes + json.size() + i * kIndexEntryBytes;
    const bool final_chunk = i + 1 == chunks.size();
    const uint64_t first = final_chunk ? records : uint64_t(i) * params.chunk_records;
    const uint64_t count = final_chunk ? 0 : std::min<uint64_t>(params.chunk_records, records - first);
    put64(b, at, offset);
    put32(b, at + 8, uint32_t(chunks[i].size()));
    put32(b, at + 12, uint32_t(first));
    put32(b, at + 16, uint32_t(count));
    put32(b, at + 20, crc32c(chunks[i].data(), chunks[i].size()));
    if (!chunks[i].empty()) std::memcpy(b.data() + offset, chunks[i].data(), chunks[i].size());
    offset += chunks[i].size();
  }
  put32(b, 52, header_crc(b.data(), json.size(), index_bytes));
  return b;
}

void write_file_atomically(const std::string& path, std::span<const uint8_t> bytes) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write " + path + ": " + std::strerror(errno));
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError("cannot write " + path + ": " + std::strerror(err));
    }
    done += size_t(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError("cannot write " + path + ": " + std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError("cannot write " + path + ": " + std::strerror(err));
  }
}

LodFile LodFile::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open (" + std::strerror(errno) + ")");
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path + ": not a regular file");
  }
  const size_t size = size_t(st.st_size);
  if (size < kHeaderBytes) {
    ::close(fd);
    throw InputError(path + ": " + std::to_string(size) + " bytes is too short for a lodglobe file (truncated?)");
  }
#ifndef __EMSCRIPTEN__
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED) throw InputError(path + ": cannot map (" + std::strerror(errno) + ")");
  LodFile f;
  f.storage_ = std::shared_ptr<const void>(map, [size](const void* p) { ::munmap(const_cast<void*>(p), size); });
  f.data_ = static_cast<const uint8_t*>(map);
  f.size_ = size;
  f.name_ = path;
#else
  std::vector<uint8_t> bytes(size);
  size_t got = 0;
  while (got < size) {
    const ssize_t r = ::read(fd, bytes.data() + got, size - got);
    if (r <= 0) break;
    got += size_t(r);
  }
  ::close(fd);
  if (got != size) throw InputError(path + ": read failed");
  return from_bytes(path, std::move(bytes));
#endif
#ifndef __EMSCRIPTEN__
  f.validate();
  return f;
#endif
}

LodFile LodFile::from_bytes(const std::string& name, std::vector<uint8_t> bytes) {
  auto owned = std::make_shared<std::vector<uint8_t>>(std::move(bytes));
  LodFile f;
  f.data_ = owned->data();
  f.size_ = owned->size();
  f.storage_ = owned;
  f.name_ = name;
  if (f.size_ < kHeaderBytes)
    throw InputError(name + ": " + std::to_string(f.size_) + " bytes is too short for a lodglobe file (truncated?)");
  f.validate();
  return f;
}

void LodFile::validate() {
  const uint8_t* d = data_;
  auto fail = [&](const std::string& what) {
    throw InputError(name_ + ": " + what + " — the file is corrupt, truncated or not a lodglobe stream; rebuild it with `lodglobe build`");
  };
  if (std::memcmp(d, kMagic, 8) != 0) fail("wrong magic (not a .lod file)");
  const uint32_t version = get32(d + 8);
  if (version != kLodFormatVersion)
    fail("format version " + std::to_string(version) + ", this lodglobe reads version " + std::to_string(kLodFormatVersion));
  const uint64_t declared = get64(d + 16);
  if (declared != size_)
    fail("the header says " + std::to_string(declared) + " bytes, the file has " + std::to_string(size_) +
         (declared > size_ ? " (truncated)" : ""));
  const uint32_t json_bytes = get32(d + 24);
  const uint32_t chunk_count = get32(d + 28);
  if (json_bytes > kMaxMetadataBytes || json_bytes > size_ - kHeaderBytes) fail("metadata size " + std::to_string(json_bytes) + " is out of range");
  if (uint64_t(chunk_count) * kIndexEntryBytes > size_ - kHeaderBytes - json_bytes) fail("chunk count " + std::to_string(chunk_count) + " exceeds the file");
  const size_t index_bytes = size_t(chunk_count) * kIndexEntryBytes;
  if (header_crc(d, json_bytes, index_bytes) != get32(d + 52)) fail("header CRC mismatch");
  try {
    metadata_ = nlohmann::json::parse(d + kHeaderBytes, d + kHeaderBytes + json_bytes);
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("metadata is not JSON (") + e.what() + ")");
  }
  StreamParams params;
  try {
    if (!metadata_.is_object() || !metadata_.contains("stream")) fail("metadata has no \"stream\" object");
    params = StreamParams::from_json(metadata_["stream"]);
  } catch (const InputError& e) {
    fail(e.what());
  }
  n_ = params.n;
  m_ = params.m;
  chunk_records_ = params.chunk_records;
  if (params.chunk_count() != chunk_count)
    fail("the index has " + std::to_string(chunk_count) + " chunks, the stream needs " + std::to_string(params.chunk_count()));
  base_offset_ = get64(d + 32);
  base_size_ = get64(d + 40);
  if (base_offset_ != kHeaderBytes + json_bytes + index_bytes || base_size_ > size_ - base_offset_) fail("base mesh offset or size is out of range");
  if (crc32c(d + base_offset_, size_t(base_size_)) != get32(d + 48)) fail("base mesh CRC mismatch");
  chunks_.resize(chunk_count);
  uint64_t expected_offset = base_offset_ + base_size_;
  for (uint32_t i = 0; i < chunk_count; ++i) {
    const uint8_t* e = d + kHeaderBytes + json_bytes + size_t(i) * kIndexEntryBytes;
    ChunkInfo& c = chunks_[i];
    c.offset = get64(e);
    c.size = get32(e + 8);
    c.first_record = get32(e + 12);
    c.record_count = get32(e + 16);
    c.crc32c = get32(e + 20);
    const bool final_chunk = i + 1 == chunk_count;
    const uint64_t first = final_chunk ? params.record_count() : uint64_t(i) * params.chunk_records;
    const uint64_t count = final_chunk ? 0 : std::min<uint64_t>(params.chunk_records, params.record_count() - first);
    if (c.offset != expected_offset || c.size > size_ - c.offset) fail("chunk " + std::to_string(i) + ": offset or size out of range");
    if (c.first_record != first || c.record_count != count) fail("chunk " + std::to_string(i) + ": record range does not match the stream");
    if (crc32c(d + c.offset, c.size) != c.crc32c) fail("chunk " + std::to_string(i) + ": CRC mismatch");
    // Counts bounded by bytes, so that a small file cannot declare a huge mesh (a decoder allocates
    // for n vertices): every record spends at least one raw bit on its seed face (8 per byte; 64 is
    // the margin), and a final correction at least ~1/100 bit (a saturated adaptive bit).
    if (c.size < 4) fail("chunk " + std::to_string(i) + ": " + std::to_string(c.size) + " bytes is shorter than any coded chunk");
    if (!final_chunk && uint64_t(c.record_count) > 64 * uint64_t(c.size))
      fail("chunk " + std::to_string(i) + ": " + std::to_string(c.record_count) + " records cannot fit in " + std::to_string(c.size) + " bytes");
    if (final_chunk && params.n > 1024 * uint64_t(c.size) + 4096)
      fail("final chunk: corrections for " + std::to_string(params.n) + " vertices cannot fit in " + std::to_string(c.size) + " bytes");
    expected_offset = c.offset + c.size;
  }
  if (expected_offset != size_) fail("trailing bytes after the last chunk");
}

size_t LodFile::chunk_of_record(uint64_t r) const {
  return size_t(std::min<uint64_t>(r / chunk_records_, chunks_.size() - 1));
}

}  // namespace lodglobe
