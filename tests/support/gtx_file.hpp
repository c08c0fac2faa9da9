// GTX files byte by byte, as NOAA VDatum's description lays them out (big-endian: four doubles,
// two 32-bit integers, then rows x columns float32 from the south-west node), written here
// independently of codec/src/grid_gtx.cpp: for its unit tests and its fuzz target's seeds.
#pragma once
#include <bit>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace lodglobe::testing {

struct GtxGrid {
  double lat0, lon0, dlat, dlon;
  int32_t rows, cols;
  std::vector<float> values;  // row-major from the south-west node (any count: a test may lie)
};

// Big-endian bytes of a value, most significant first.
template <class T>
void put_big_endian(std::string& out, T value) {
  using U = std::conditional_t<sizeof(T) == 8, uint64_t, uint32_t>;
  const U u = std::bit_cast<U>(value);
  for (int shift = int(8 * sizeof(T)) - 8; shift >= 0; shift -= 8) out.push_back(char((u >> shift) & 0xFF));
}

// The file's bytes.
inline std::string gtx_bytes(const GtxGrid& g) {
  std::string b;
  for (double x : {g.lat0, g.lon0, g.dlat, g.dlon}) put_big_endian(b, x);
  put_big_endian(b, g.rows);
  put_big_endian(b, g.cols);
  for (float v : g.values) put_big_endian(b, v);
  return b;
}

}  // namespace lodglobe::testing
