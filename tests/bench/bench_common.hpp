// What more than one benchmark needs: the median of timed rounds, and a whole-stream decode.
#pragma once
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include "lodglobe/lod_dataset.hpp"

namespace lodglobe::bench {

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct DecodeRun {
  double seconds = 0;          // the records and the final corrections (the decoder holds the base)
  std::vector<double> values;  // every vertex's final value, by stream id
  uint64_t helper_records = 0;  // synthesised on the helper thread (two_threads; 0 without a thread)
};

// Every record of `d` and its final corrections, on one thread or on two
// (StreamDecoder::set_pipelined). The timing leaves out the file and the base, which the decoder
// already holds, and includes the lattice's set-up at the first chunk.
inline DecodeRun decode_whole_stream(const LodDataset& d, bool two_threads) {
  StreamDecoder dec = d.decoder();
  dec.set_pipelined(two_threads);
  const auto t0 = std::chrono::steady_clock::now();
  dec.refine_to(d.n(), [&](size_t i) { return d.file().chunk_bytes(i); });
  DecodeRun r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.values.resize(d.n());
  for (uint32_t v = 0; v < d.n(); ++v) r.values[v] = dec.refiner().value(v);
  r.helper_records = dec.helper_records();
  return r;
}

}  // namespace lodglobe::bench
