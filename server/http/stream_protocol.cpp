#include "stream_protocol.hpp"

#include <algorithm>

namespace lodglobe::serve {

using nlohmann::json;

namespace {

void put_le32(uint8_t* at, uint32_t v) {
  for (int i = 0; i < 4; ++i) at[i] = uint8_t(v >> (8 * i));
}

// The first kFrameHeaderBytes of every binary message's header; `header_bytes`: the whole header's.
void write_frame_header(uint8_t* h, uint8_t type, uint32_t chunk, uint32_t first_record, uint32_t record_count,
                        size_t header_bytes) {
  h[0] = type;
  h[1] = kFrameVersion;
  h[2] = uint8_t(header_bytes);
  h[3] = uint8_t(header_bytes >> 8);
  put_le32(h + 4, chunk);
  put_le32(h + 8, first_record);
  put_le32(h + 12, record_count);
}

}  // namespace

size_t websocket_frame_header(uint8_t* out, bool binary, uint64_t length) {
  out[0] = uint8_t(0x80 | (binary ? 0x2 : 0x1));
  if (length < 126) {
    out[1] = uint8_t(length);
    return 2;
  }
  if (length < 65536) {
    out[1] = 126;
    out[2] = uint8_t(length >> 8);
    out[3] = uint8_t(length);
    return 4;
  }
  out[1] = 127;
  for (int i = 0; i < 8; ++i) out[2 + i] = uint8_t(length >> (56 - 8 * i));
  return 10;
}

StreamStart parse_stream_query(const Dataset& d, const std::vector<std::pair<std::string, std::string>>& query) {
  StreamStart s;
  s.target_vertices = d.n();
  bool have_target = false, have_base = false;
  for (const auto& [k, v] : query) {
    if (k == "vertices" || k == "error" || k == "fraction") {
      if (have_target) throw BadParameter{"give only one of vertices, error, fraction"};
      have_target = true;
      s.target_vertices = resolve_vertices(d, k, v);
    } else if (k == "from") {
      const bool digits = !v.empty() && v.size() < 20 && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
      if (!digits || std::stoull(v) > d.records())
        throw BadParameter{"from must be a record index from 0 to " + std::to_string(d.records()) + "; got '" + v + "'"};
      s.from_record = std::stoull(v);
    } else if (k == "base") {
      if (v != "0" && v != "1") throw BadParameter{"base must be 0 or 1"};
      have_base = true;
      s.send_base = v == "1";
    } else {
      throw BadParameter{"unknown parameter '" + k + "'; valid: vertices, error, fraction, from, base"};
    }
  }
  if (!have_base) s.send_base = s.from_record == 0;
  return s;
}

StreamCursor::StreamCursor(const Dataset& d, StreamStart start) : d_(d), base_pending_(start.send_base) {
  set_target(start.target_vertices);
  set_from(start.from_record);
}

void StreamCursor::set_target(uint64_t vertices) {
  target_ = vertices;
  const LodFile& f = d_.lod->file();
  // The chunk holding record target - m - 1 is the last one needed; none when the base suffices.
  // The full resolution also takes the chunks after the last record (v1: the final corrections).
  if (vertices >= d_.n()) stop_chunk_ = f.chunk_count();
  else if (vertices <= d_.m()) stop_chunk_ = 0;
  else stop_chunk_ = f.chunk_of_record(vertices - d_.m() - 1) + 1;
  done_sent_ = false;
}

void StreamCursor::set_from(uint64_t record) {
  const LodFile& f = d_.lod->file();
  batch_index_ = 0;  // a jump: small batches first again
  if (record < f.record_count()) {
    next_chunk_ = f.chunk_of_record(record);
  } else {  // every record is there: what follows them (v1: the final corrections chunk)
    next_chunk_ = f.chunk_count();
    while (next_chunk_ > 0 && f.chunk(next_chunk_ - 1).first_record >= f.record_count() &&
           f.chunk(next_chunk_ - 1).record_count == 0)
      --next_chunk_;
  }
  done_sent_ = false;
}

std::optional<StreamCursor::Message> StreamCursor::next() {
  const LodFile& f = d_.lod->file();
  Message msg;
  if (!hello_sent_) {
    hello_sent_ = true;
    msg.text = d_.hello_head + ",\"target_vertices\":" + std::to_string(target_) + ",\"first_chunk\":" +
               std::to_string(next_chunk_) + ",\"base\":" + (base_pending_ ? "true" : "false") + "}";
    return msg;
  }
  if (base_pending_) {
    base_pending_ = false;
    msg.binary = msg.base = true;
    msg.header_size = kFrameHeaderBytes;
    write_frame_header(msg.header.data(), kFrameBase, kNoChunk, 0, 0, msg.header_size);
    msg.payload = f.base_bytes();
    return msg;
  }
  if (paused_) return std::nullopt;
  if (next_chunk_ < stop_chunk_) {
    // The chunks from next_chunk_ on that fit the batch and lie back to back in the file (they do
    // in a .lod; the check keeps the payload one span of the mapping whatever the file says).
    const size_t first = next_chunk_;
    const ChunkInfo& c0 = f.chunk(first);
    uint64_t bytes = c0.size, records = c0.record_count;
    size_t end = first + 1;
    while (end < stop_chunk_ && end - first < kBatchMaxChunks) {
      const ChunkInfo& prev = f.chunk(end - 1);
      const ChunkInfo& c = f.chunk(end);
      if (c.offset != prev.offset + prev.size || bytes + c.size > batch_byte_limit(batch_index_)) break;
      bytes += c.size;
      records += c.record_count;
      ++end;
    }
    msg.binary = true;
    const size_t k = end - first;
    msg.header_size = kFrameHeaderBytes + 4 + 8 * k;
    uint8_t* h = msg.header.data();
    write_frame_header(h, kFrameRecords, uint32_t(first), c0.first_record, uint32_t(records), msg.header_size);
    put_le32(h + kFrameHeaderBytes, uint32_t(k));
    for (size_t i = 0; i < k; ++i) {
      put_le32(h + kFrameHeaderBytes + 4 + 8 * i, f.chunk(first + i).size);
      put_le32(h + kFrameHeaderBytes + 8 + 8 * i, f.chunk(first + i).record_count);
    }
    msg.payload = {f.chunk_bytes(first).data(), size_t(bytes)};
    msg.records = records;
    msg.chunks = k;
    records_sent_ += records;
    chunks_sent_ += k;
    next_chunk_ = end;
    ++batch_index_;
    return msg;
  }
  if (done_sent_) return std::nullopt;
  done_sent_ = true;
  const uint64_t next_record = next_chunk_ < f.chunk_count() ? f.chunk(next_chunk_).first_record : f.record_count();
  msg.done = true;
  msg.text = json{{"type", "done"},
                  {"target_vertices", target_},
                  {"next_chunk", next_chunk_},
                  {"next_record", next_record},
                  {"vertices", d_.m() + next_record},
                  {"records_sent", records_sent_}}
                 .dump();
  return msg;
}

std::optional<std::string> StreamCursor::on_message(std::string_view text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "messages must be JSON objects";
  if (j.contains("type")) {
    const json& t = j["type"];
    if (t == "pause") paused_ = true;
    else if (t == "resume") paused_ = false;
    else return "unknown message type " + t.dump() + "; valid: pause, resume (or a target or from message)";
    return std::nullopt;
  }
  if (j.contains("target")) {
    const json& t = j["target"];
    if (!t.is_object() || t.size() != 1) return R"(target must be {"vertices": N}, {"error": E} or {"fraction": F})";
    const std::string kind = t.begin().key();
    const json& value = t.begin().value();
    if (!value.is_number()) return "target." + kind + " must be a number";
    try {
      set_target(resolve_vertices(d_, kind, value.get<double>()));
    } catch (const BadParameter& e) {
      return e.detail;
    }
    return std::nullopt;
  }
  if (j.contains("from")) {
    const json& k = j["from"];
    if (!k.is_number_integer() || k.get<int64_t>() < 0 || k.get<uint64_t>() > d_.records())
      return "from must be a record index from 0 to " + std::to_string(d_.records());
    set_from(k.get<uint64_t>());
    return std::nullopt;
  }
  return R"(unknown message; valid: {"target": {...}}, {"from": K}, {"type": "pause"}, {"type": "resume"})";
}

}  // namespace lodglobe::serve
