// libFuzzer target: GTX grids (read_gtx_grid, codec/src/grid_gtx.cpp) on arbitrary bytes.
//
// Contract under test: for any file, read_gtx_grid either returns a grid in lodglobe's layout
// (latitudes ascending within [-90, 90], longitudes ascending from [0, 360), rows x cols finite
// values, `missing` empty or one flag per cell) whose sampling gives finite values everywhere, or
// throws InputError. A GTX header has no checksum and its counts decide the allocation, so a header
// that lies about the file must be refused before anything is allocated (the run's -malloc_limit_mb
// catches an allocation the file's size does not justify).
//
// The reader takes a path, so each input is written to a file of this process's own directory.
// LODGLOBE_FUZZ_WRITE_SEEDS=DIR writes the seed corpus (small valid grids of each kind, a
// truncated one) into DIR and exits.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "../support/gtx_file.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/validity_mask.hpp"

namespace {

// This process's own directory for the input file, removed at exit.
struct Scratch {
  std::string dir, path;
  Scratch() {
    const char* tmp = std::getenv("TMPDIR");
    dir = std::string(tmp && *tmp ? tmp : "/tmp") + "/lodglobe-fuzz-gtx-XXXXXX";
    if (!mkdtemp(dir.data())) __builtin_trap();
    path = dir + "/input.gtx";
  }
  ~Scratch() {
    unlink(path.c_str());
    rmdir(dir.c_str());
  }
};

// A grid of sin values, every `no_data_every`-th node (from the 4th) VDatum's no-data value.
std::string gtx(double lat0, double lon0, double dlat, double dlon, int32_t rows, int32_t cols, int no_data_every) {
  lodglobe::testing::GtxGrid g{lat0, lon0, dlat, dlon, rows, cols, {}};
  for (int32_t i = 0; i < rows * cols; ++i)
    g.values.push_back(no_data_every > 0 && i % no_data_every == 3 ? -88.8888f : float(std::sin(0.7 * i) * 50));
  return lodglobe::testing::gtx_bytes(g);
}

void write_file(const std::string& path, const uint8_t* data, size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
}

void write_seeds(const std::string& dir) {
  const std::string seeds[] = {
      gtx(-90, -180, 45, 45, 5, 8, 0),        // global from -180, pole rows
      gtx(-90, 0, 30, 30, 7, 12, 9),          // global from 0 with no-data nodes
      gtx(20, -130, 10, 10, 4, 8, 0),         // regional (VDatum-like)
      gtx(-89.5, 0.5, 1, 1, 3, 360, 0),       // cell-centred rows short of the poles
      gtx(-90, 0, 90, 90, 3, 5, 0),           // a wrap column repeating the first
  };
  int i = 0;
  for (const std::string& s : seeds) {
    const std::string path = dir + "/seed-" + std::to_string(i++) + ".gtx";
    write_file(path, reinterpret_cast<const uint8_t*>(s.data()), s.size());
  }
  const std::string cut = seeds[0].substr(0, seeds[0].size() - 7);
  write_file(dir + "/truncated.gtx", reinterpret_cast<const uint8_t*>(cut.data()), cut.size());
}

void check_grid(const lodglobe::LatLonGrid& g) {
  const size_t rows = g.rows(), cols = g.cols();
  if (rows < 2 || cols < 1 || g.data.size() != rows * cols) __builtin_trap();
  if (!g.missing.empty() && g.missing.size() != g.data.size()) __builtin_trap();
  for (size_t r = 0; r < rows; ++r)
    if (!(g.lat[r] >= -90 && g.lat[r] <= 90) || (r && !(g.lat[r] > g.lat[r - 1]))) __builtin_trap();
  if (!(g.lon[0] >= 0 && g.lon[0] < 360)) __builtin_trap();
  for (size_t c = 1; c < cols; ++c)
    if (!(g.lon[c] > g.lon[c - 1])) __builtin_trap();
  for (float v : g.data)
    if (!std::isfinite(v)) __builtin_trap();
  for (double lat = -90; lat <= 90; lat += 22.5)
    for (double lon = -180; lon < 540; lon += 37.5)
      if (!std::isfinite(g.sample(lat, lon)) || !std::isfinite(g.sample_nearest(lat, lon))) __builtin_trap();
  if (lodglobe::ValidityMask::needed_for(g)) {
    const std::optional<lodglobe::ValidityMask> mask = lodglobe::ValidityMask::from_grid(g);
    if (mask) (void)mask->valid_at(10.0, 20.0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("LODGLOBE_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Scratch scratch;
  const std::string& path = scratch.path;
  write_file(path, data, size);
  try {
    lodglobe::GridSpec spec;
    spec.path = path;
    check_grid(lodglobe::read_gtx_grid(spec));
  } catch (const lodglobe::InputError&) {
  }
  return 0;
}
