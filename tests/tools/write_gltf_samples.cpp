// Writes the glb files that tests/tools/validate_gltf.sh hands to the Khronos glTF validator: a
// sphere (Earth radius, a field of both signs) and a plane, each compressed and uncompressed, and an
// icosphere of more than 65,535 vertices for 32-bit indices, uncompressed and compressed (in four
// parts, one primitive each); and spheres flagging where COADS sea-surface temperature has no data
// (the _NO_DATA attribute), small both ways and large compressed (four parts).
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include "../support/small_meshes.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/mesh_formats.hpp"
#include "lodglobe/validity_mask.hpp"

using namespace lodglobe;

namespace {

ScalarMesh globe(int level) {  // metres, land and sea
  return testing::icosphere_with(level, [](const Vec3& p) { return 5000 * std::sin(4 * p[0]) * std::cos(3 * p[1]) - 2000 * p[2]; });
}

void write(const std::string& dir, const std::string& name, const ScalarMesh& m, MeshFormat f,
           const ValidityMask* no_data = nullptr) {
  MeshFormatOptions o;
  o.no_data = no_data;
  o.value_name = "elevation";
  o.units = "m";
  const std::vector<uint8_t> bytes = encode_mesh(m, f, o);
  const std::string path = dir + "/" + name;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path);
  std::printf("%s: %zu vertices, %zu triangles, %zu bytes\n", path.c_str(), m.vertex_count(), m.triangle_count(), bytes.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_gltf_samples DIR\n");
    return 2;
  }
  try {
    const std::string dir = argv[1];
    const ScalarMesh sphere = globe(4);
    const ScalarMesh plane = testing::jittered_grid(24, 5);
    write(dir, "sphere.glb", sphere, MeshFormat::glb);
    write(dir, "sphere-raw.glb", sphere, MeshFormat::gltf_uncompressed);
    write(dir, "plane.glb", plane, MeshFormat::glb);
    write(dir, "plane-raw.glb", plane, MeshFormat::gltf_uncompressed);
    const ScalarMesh big = globe(7);
    write(dir, "sphere-l7-raw.glb", big, MeshFormat::gltf_uncompressed);
    write(dir, "sphere-l7.glb", big, MeshFormat::glb);
    const std::optional<ValidityMask> land =
        ValidityMask::from_grid(read_netcdf_grid(parse_grid_spec("/usr/share/ferret-vis/data/coads_climatology.cdf:SST:6")));
    if (!land) throw std::runtime_error("COADS SST has no no-data mask");
    write(dir, "sst-nodata-raw.glb", sphere, MeshFormat::gltf_uncompressed, &*land);
    write(dir, "sst-nodata.glb", sphere, MeshFormat::glb, &*land);
    write(dir, "sst-nodata-l7.glb", big, MeshFormat::glb, &*land);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_gltf_samples: %s\n", e.what());
    return 1;
  }
  return 0;
}
