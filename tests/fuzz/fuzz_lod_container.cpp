// libFuzzer target: the .lod v1 container (LodFile::from_bytes) on arbitrary bytes.
//
// Contract under test: for any input, from_bytes either returns a LodFile whose every accessor is
// safe to call, or throws InputError. Any other exception escaping, a sanitizer report, a leak or
// an inconsistent accessor (the trap checks below) is a bug.
//
// Every part of the file is guarded by a CRC-32C, which a mutating fuzzer almost never gets right
// by chance: without help it would spend its whole budget on the header CRC check. So each input
// is parsed twice: once as given (the CRC checks themselves), and once with the CRCs recomputed in
// place, so that mutations of the metadata, the index and the offsets reach the checks behind the
// CRCs. The recomputation follows the layout in lod_file.hpp / codec/README.md and is deliberately
// forgiving: it patches whatever fields fit in the input and never rejects anything itself.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "lodglobe/lod_file.hpp"
#include "lodglobe/stream.hpp"
#include "lodglobe/validity_mask.hpp"

namespace {

constexpr size_t kHeader = 56;      // magic 8, version 4, flags 4, size 8, json 4, chunks 4, base off 8, size 8, base crc 4, header crc 4
constexpr size_t kIndexEntry = 24;  // offset 8, size 4, first 4, count 4, crc 4

uint32_t rd32(const std::vector<uint8_t>& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 | uint32_t(b[at + 3]) << 24;
}
uint64_t rd64(const std::vector<uint8_t>& b, size_t at) { return uint64_t(rd32(b, at)) | uint64_t(rd32(b, at + 4)) << 32; }
void wr32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = uint8_t(v >> (8 * i));
}

// Recomputes the chunk, base and header CRCs where the fields they depend on lie inside the input.
// Chunk CRCs go first because the header CRC covers the index that holds them.
void fix_crcs(std::vector<uint8_t>& b) {
  if (b.size() < kHeader) return;
  const uint64_t json = rd32(b, 24), chunks = rd32(b, 28);
  const uint64_t index_at = kHeader + json;
  if (index_at > b.size()) return;
  const uint64_t index_room = (b.size() - index_at) / kIndexEntry;
  const uint64_t entries = chunks < index_room ? chunks : index_room;
  for (uint64_t i = 0; i < entries; ++i) {
    const size_t e = size_t(index_at + i * kIndexEntry);
    const uint64_t off = rd64(b, e), size = rd32(b, e + 8);
    if (off <= b.size() && size <= b.size() - off) wr32(b, e + 20, lodglobe::crc32c(b.data() + off, size_t(size)));
  }
  const uint64_t base_off = rd64(b, 32), base_size = rd64(b, 40);
  if (base_off <= b.size() && base_size <= b.size() - base_off)
    wr32(b, 48, lodglobe::crc32c(b.data() + base_off, size_t(base_size)));
  const uint64_t covered = json + entries * kIndexEntry;  // what the header CRC covers after byte 56
  if (chunks == entries) wr32(b, 52, lodglobe::crc32c(b.data() + kHeader, size_t(covered), lodglobe::crc32c(b.data(), 52)));
}

// Touches everything a reader of a valid LodFile may touch; traps on an inconsistency that
// validate() should have refused.
void exercise(const lodglobe::LodFile& f) {
  // The metadata's "stream" must parse again (validate() parsed it once) and agree with the file.
  const lodglobe::StreamParams p = lodglobe::StreamParams::from_json(f.metadata().at("stream"));
  if (p.n != f.n() || p.m != f.m() || p.chunk_count() != f.chunk_count()) __builtin_trap();
  // Metadata access as a careful reader does it (typed lookups guarded by contains / is_*): the
  // metadata besides "stream" is free-form, so only the guarded form is part of the contract.
  const nlohmann::json& md = f.metadata();
  volatile size_t sink = md.dump().size();
  for (const char* key : {"name", "source", "variable", "units", "domain", "cost"})
    if (md.contains(key) && md[key].is_string()) sink = sink + md[key].get<std::string>().size();
  if (md.contains("radius") && md["radius"].is_number()) sink = sink + size_t(md["radius"].get<double>() != 0);
  if (md.contains("k") && md["k"].is_number_integer()) sink = sink + size_t(md["k"].get<int>());
  if (md.contains("error_curve") && md["error_curve"].is_array())
    for (const auto& e : md["error_curve"]) sink = sink + size_t(e.is_object());
  // The no-data mask as LodDataset::open reads it: parsed and checked, or InputError; once parsed,
  // its cells are all there and the rule answers anywhere.
  if (md.contains("mask")) {
    try {
      const lodglobe::ValidityMask mask = lodglobe::ValidityMask::from_json(md["mask"]);
      if (mask.valid.size() != size_t(mask.rows) * mask.cols) __builtin_trap();
      for (double lat = -90; lat <= 90; lat += 22.5)
        for (double lon = -180; lon <= 540; lon += 45) {
          const double c = mask.coverage(lat, lon);
          if (!(c >= 0 && c <= 1)) __builtin_trap();
          sink = sink + size_t(mask.valid_at(lat, lon));
        }
    } catch (const lodglobe::InputError&) {
    }
  }
  // Every chunk: its bytes lie inside the file (ASan checks the reads) and match the index.
  const auto all = f.bytes();
  uint64_t records = 0;
  for (size_t i = 0; i < f.chunk_count(); ++i) {
    const lodglobe::ChunkInfo& c = f.chunk(i);
    const auto bytes = f.chunk_bytes(i);
    if (bytes.size() != c.size || bytes.data() < all.data() || bytes.data() + bytes.size() > all.data() + all.size())
      __builtin_trap();
    if (lodglobe::crc32c(bytes.data(), bytes.size()) != c.crc32c) __builtin_trap();
    if (c.first_record != records) __builtin_trap();
    records += c.record_count;
    if (c.record_count > 0 && f.chunk_of_record(c.first_record) != i) __builtin_trap();
  }
  if (records != f.record_count()) __builtin_trap();
  const auto base = f.base_bytes();
  sink = sink + lodglobe::crc32c(base.data(), base.size());
  (void)sink;
}

void parse(const uint8_t* data, size_t size) {
  try {
    const lodglobe::LodFile f = lodglobe::LodFile::from_bytes("fuzz", std::vector<uint8_t>(data, data + size));
    exercise(f);
  } catch (const lodglobe::InputError&) {
    // The expected outcome for a bad file.
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  parse(data, size);
  std::vector<uint8_t> fixed(data, data + size);
  fix_crcs(fixed);
  if (fixed.size() >= kHeader && std::memcmp(fixed.data(), data, size) != 0) parse(fixed.data(), fixed.size());
  return 0;
}
