// Native side of the wasm comparison: refines a .lod to each vertex count given and writes the
// values (n doubles per count, little-endian) to stdout, through the same C ABI as the browser.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" {
int lg_open(const char*, size_t);
const char* lg_error();
size_t lg_full_vertices();
int lg_refine_to(size_t);
const double* lg_values();
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: refine_probe FILE.lod N [N...] > values.bin\n");
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (lg_open(bytes.data(), bytes.size()) != 0) {
    std::fprintf(stderr, "refine_probe: %s\n", lg_error());
    return 2;
  }
  for (int i = 2; i < argc; ++i) {
    if (lg_refine_to(std::strtoull(argv[i], nullptr, 10)) != 0) {
      std::fprintf(stderr, "refine_probe: %s\n", lg_error());
      return 2;
    }
    std::fwrite(lg_values(), sizeof(double), lg_full_vertices(), stdout);
  }
  return 0;
}
