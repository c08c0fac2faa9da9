// Native side of the wasm comparison. Opens a .lod natively (Draco for the base mesh), writes the
// decoded base mesh for the wasm side (base.bin: u64 m, u64 t, m*3 f64 positions, m i32 values,
// t*3 u32 indices), then refines through the same C ABI as the browser and writes the values at
// each vertex count given (N doubles per count, little-endian) to values.bin.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include "lodglobe/lod_dataset.hpp"

extern "C" {
int lg_open(const uint8_t*, size_t);
int lg_set_base(const double*, const int32_t*, size_t, const uint32_t*, size_t);
const char* lg_error();
int lg_refine_to(size_t);
size_t lg_snapshot();
const double* lg_values();
}

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: refine_probe FILE.lod base.bin values.bin N [N...]\n");
    return 2;
  }
  try {
    const lodglobe::LodDataset d = lodglobe::LodDataset::open(argv[1]);
    const lodglobe::ScalarMesh& b = d.base();
    const std::vector<int32_t>& ints = d.base_integers();
    std::ofstream base(argv[2], std::ios::binary);
    const uint64_t m = b.vertex_count(), t = b.triangle_count();
    base.write(reinterpret_cast<const char*>(&m), 8);
    base.write(reinterpret_cast<const char*>(&t), 8);
    base.write(reinterpret_cast<const char*>(b.positions.data()), std::streamsize(m * 24));
    base.write(reinterpret_cast<const char*>(ints.data()), std::streamsize(m * 4));
    base.write(reinterpret_cast<const char*>(b.triangles.data()), std::streamsize(t * 12));
    const auto bytes = d.file().bytes();
    if (lg_open(bytes.data(), bytes.size()) != 0 ||
        lg_set_base(b.positions[0].data(), ints.data(), m, b.triangles[0].data(), t) != 0) {
      std::fprintf(stderr, "refine_probe: %s\n", lg_error());
      return 2;
    }
    std::ofstream out(argv[3], std::ios::binary);
    for (int i = 4; i < argc; ++i) {
      if (lg_refine_to(std::strtoull(argv[i], nullptr, 10)) != 0) {
        std::fprintf(stderr, "refine_probe: %s\n", lg_error());
        return 2;
      }
      const size_t nv = lg_snapshot();
      out.write(reinterpret_cast<const char*>(lg_values()), std::streamsize(nv * 8));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "refine_probe: %s\n", e.what());
    return 2;
  }
  return 0;
}
