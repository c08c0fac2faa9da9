// The .lod file end to end on real ETOPO data: build -> write (Draco base) -> open -> refine.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <unistd.h>

#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/lod_dataset.hpp"
#include "lodglobe/lod_writer.hpp"
#include "lodglobe/refiner.hpp"

using namespace lodglobe;

namespace {

const char* kEtopo5 = "/usr/share/ferret-vis/data/etopo5.cdf";
const char* kEtopo20 = "/usr/share/ferret-vis/data/etopo20.cdf";

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("lodglobe-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

struct Case {
  ScalarMesh input;
  Hierarchy h;
  std::string path;
};

Case build_case(const char* grid_file, int level, bool nearest, double max_error, size_t base, const std::string& name) {
  Case c;
  const LatLonGrid grid = read_netcdf_grid(parse_grid_spec(std::string(grid_file) + ":ROSE"));
  c.input = make_icosphere(level);
  c.input.values = sample_grid(grid, c.input.positions, nearest);
  const PositionGrid pg = stream_grid(Domain::sphere, c.input.positions, 16);
  snap_positions(c.input.positions, pg);
  BuildOptions o;
  o.keep_isovalues = {0};
  o.lock_mode = LockMode::tiered;
  o.base_vertices = base;
  c.h = build_hierarchy(c.input, o);
  c.path = temp_path(name);
  LodWriteOptions wo;
  wo.stream.max_error = max_error;
  wo.stream.chunk_records = 512;
  wo.curve_points = 8;
  write_lod(c.path, c.h, c.input, pg, {{"name", name}, {"radius", 6371000.0}}, wo);
  return c;
}

// Stream vertex -> input vertex, by position (positions are unique grid points).
std::vector<uint32_t> match_by_position(const ScalarMesh& stream_mesh, const ScalarMesh& input) {
  std::map<Vec3, uint32_t> index;
  for (uint32_t i = 0; i < input.vertex_count(); ++i) index[input.positions[i]] = i;
  std::vector<uint32_t> out;
  for (const Vec3& p : stream_mesh.positions) {
    const auto it = index.find(p);
    REQUIRE(it != index.end());
    out.push_back(it->second);
  }
  return out;
}

}  // namespace

TEST_CASE("lod: --lossless reproduces ETOPO5's integers exactly on a small sphere") {
  const Case c = build_case(kEtopo5, 4, /*nearest=*/true, -1, 200, "lossless.lod");
  REQUIRE(all_integers(c.input.values));
  const LodDataset d = LodDataset::open(c.path);
  REQUIRE(d.n() == c.input.vertex_count());
  const ScalarMesh full = d.mesh_at(d.n());
  const auto orig = match_by_position(full, c.input);
  size_t exact = 0;
  for (size_t s = 0; s < full.vertex_count(); ++s) exact += full.values[s] == c.input.values[orig[s]];
  CHECK(exact == full.vertex_count());
  CHECK(d.metadata()["quantization"]["measured_max_error"].get<double>() == 0);
}

TEST_CASE("lod: --max-error E keeps the final max error <= E") {
  for (double e : {0.5, 4.0}) {
    const Case c = build_case(kEtopo20, 4, false, e, 300, "maxerr.lod");
    const LodDataset d = LodDataset::open(c.path);
    const ScalarMesh full = d.mesh_at(d.n());
    const auto orig = match_by_position(full, c.input);
    double worst = 0;
    for (size_t s = 0; s < full.vertex_count(); ++s) worst = std::max(worst, std::abs(full.values[s] - c.input.values[orig[s]]));
    INFO("E = " << e << ", max error " << worst);
    CHECK(worst <= e);
    CHECK(worst > 0);
  }
}

TEST_CASE("lod: build -> file -> refine to N equals the builder's own reconstruction at every checkpoint") {
  const Case c = build_case(kEtopo20, 4, false, -1, 300, "checkpoints.lod");
  const LodDataset d = LodDataset::open(c.path);
  const double step = d.metadata()["stream"]["value_step"].get<double>();
  for (uint64_t N : {d.m(), d.m() + 1, d.m() + 511, d.m() + 512, d.m() + 1500, d.n() - 1}) {
    const ScalarMesh got = d.mesh_at(N);
    std::vector<uint32_t> ids;
    const ScalarMesh want = reconstruct(c.h, N, &ids);
    REQUIRE(got.vertex_count() == N);
    REQUIRE(got.triangle_count() == want.triangle_count());
    // The same vertex set at the same positions, the same triangles; values within the drift bound:
    // the encoder corrects any stencil value that strays more than 3 value steps from the exact
    // hierarchy's (FORMAT.md, "Drift control"), so every value is always within 3 steps.
    const auto orig = match_by_position(got, c.input);
    std::map<uint32_t, size_t> local;
    for (size_t i = 0; i < ids.size(); ++i) local[ids[i]] = i;
    double worst = 0;
    for (size_t s = 0; s < N; ++s) {
      REQUIRE(local.count(orig[s]) == 1);
      worst = std::max(worst, std::abs(got.values[s] - want.values[local[orig[s]]]));
    }
    std::set<std::array<uint32_t, 3>> a, b;
    auto canon = [](std::array<uint32_t, 3> t) {
      int r = 0;
      if (t[1] < t[r]) r = 1;
      if (t[2] < t[r]) r = 2;
      return std::array<uint32_t, 3>{t[r], t[(r + 1) % 3], t[(r + 2) % 3]};
    };
    for (const Triangle& t : got.triangles) a.insert(canon({orig[t[0]], orig[t[1]], orig[t[2]]}));
    for (const Triangle& t : want.triangles) b.insert(canon({ids[t[0]], ids[t[1]], ids[t[2]]}));
    REQUIRE(a == b);
    INFO("N = " << N << ": max |file - builder| = " << worst);
    CHECK(worst <= 3 * step * (1 + 1e-9));
  }
}

TEST_CASE("lod: Debian's draco_decoder reads the base mesh: m vertices at the positions the records expect") {
  const Case c = build_case(kEtopo20, 3, false, 0.5, 100, "drc.lod");
  const LodDataset d = LodDataset::open(c.path);
  const auto base = d.file().base_bytes();
  const std::string drc = temp_path("base.drc"), ply = temp_path("base.ply");
  std::ofstream(drc, std::ios::binary).write(reinterpret_cast<const char*>(base.data()), std::streamsize(base.size()));
  REQUIRE(std::system(("draco_decoder -i " + drc + " -o " + ply + " >/dev/null 2>&1").c_str()) == 0);
  std::ifstream in(ply, std::ios::binary);
  std::string line;
  size_t vertices = 0;
  while (std::getline(in, line) && line != "end_header")
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
  REQUIRE(vertices == d.m());
  // The stream decoder (which the records were encoded against) holds these positions.
  const ScalarMesh at_m = d.mesh_at(d.m());
  for (size_t i = 0; i < vertices; ++i) {
    float xyz[3];
    in.read(reinterpret_cast<char*>(xyz), 12);
    for (int k = 0; k < 3; ++k) REQUIRE(double(xyz[k]) == at_m.positions[i][k]);
  }
}

TEST_CASE("lod: a bad file is refused with the reason, never a crash") {
  const Case c = build_case(kEtopo20, 3, false, 0.5, 100, "bad.lod");
  std::ifstream in(c.path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const LodFile ok = LodFile::from_bytes("ok", bytes);
  // Damage inside the base mesh is caught by its CRC; with the CRC recomputed, by Draco's decoder.
  auto damaged = bytes;
  damaged[ok.chunk(0).offset - 10] ^= 0xFF;
  CHECK_THROWS_WITH(LodFile::from_bytes("d", damaged), Catch::Contains("base mesh CRC"));
  CHECK_THROWS_AS(LodDataset::open("/nonexistent.lod"), InputError);
}
