// The no-data mask (validity_mask.hpp): which cells a grid was missing, the run-length form in the
// metadata and its checks, and the rule a viewer applies between cell centres. The expected values
// below are worked out by hand from the rule's definition (bilinear validity >= 1/2), not by
// calling the code under test a second way; tests/unit/web_no_data.mjs checks the browser's copy
// of the rule against the same cases.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/lod_dataset.hpp"
#include "lodglobe/lod_writer.hpp"
#include "lodglobe/mesh_formats.hpp"
#include "lodglobe/ply.hpp"
#include "lodglobe/validity_mask.hpp"

using namespace lodglobe;

namespace {

const std::string kData = "/usr/share/ferret-vis/data/";

// A global 4 x 8 grid (cell centres at latitudes -67.5, -22.5, 22.5, 67.5 and longitudes 22.5 +
// 45 c) with the given cells missing.
LatLonGrid small_grid(std::initializer_list<std::pair<int, int>> missing) {
  LatLonGrid g;
  for (int r = 0; r < 4; ++r) g.lat.push_back(-67.5 + 45.0 * r);
  for (int c = 0; c < 8; ++c) g.lon.push_back(22.5 + 45.0 * c);
  g.global_lon = true;
  g.data.assign(32, 1.0f);
  g.missing.assign(32, 0);
  for (auto [r, c] : missing) g.missing[size_t(r) * 8 + size_t(c)] = 1;
  g.filled_missing = missing.size();
  return g;
}

std::string error_of(const nlohmann::json& j) {
  try {
    (void)ValidityMask::from_json(j);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("mask: from a grid's missing cells, run-length coded, and back", "[mask]") {
  const LatLonGrid g = small_grid({{1, 2}, {1, 3}, {2, 3}, {3, 7}});
  const auto mask = ValidityMask::from_grid(g);
  REQUIRE(mask);
  CHECK(mask->rows == 4);
  CHECK(mask->cols == 8);
  CHECK(mask->lat0 == -67.5);
  CHECK(mask->dlat == 45.0);
  CHECK(mask->lon0 == 22.5);
  CHECK(mask->dlon == 45.0);
  CHECK(mask->wrap_lon);
  CHECK(mask->missing_cells() == 4);
  // Row-major: cells 10, 11 missing, 12..18 valid, 19 missing, 20..30 valid, 31 missing.
  CHECK(mask->runs() == std::vector<uint64_t>{10, 2, 7, 1, 11, 1});
  const ValidityMask back = ValidityMask::from_json(mask->to_json());
  CHECK(back.valid == mask->valid);
  CHECK(back.to_json() == mask->to_json());

  // Nothing missing, nothing stored.
  LatLonGrid full = small_grid({});
  full.missing.clear();
  CHECK_FALSE(ValidityMask::from_grid(full));
  // A mask starting with a missing cell starts with an empty run of valid cells.
  CHECK(ValidityMask::from_grid(small_grid({{0, 0}}))->runs() == std::vector<uint64_t>{0, 1, 31});
}

TEST_CASE("mask: the rule between cell centres, at the poles and across the date line", "[mask]") {
  const auto mask = ValidityMask::from_grid(small_grid({{1, 2}}));  // the cell at (-22.5, 112.5)
  REQUIRE(mask);
  // At cell centres: the cell itself.
  CHECK_FALSE(mask->valid_at(-22.5, 112.5));
  CHECK(mask->valid_at(-22.5, 67.5));
  CHECK(mask->valid_at(22.5, 112.5));
  // Halfway to a valid neighbour in one direction: coverage 1/2, which counts as data.
  CHECK(mask->coverage(-22.5, 90.0) == Approx(0.5));
  CHECK(mask->valid_at(-22.5, 90.0));
  // A quarter of the way: 1/4 valid.
  CHECK(mask->coverage(-22.5, 101.25) == Approx(0.25));
  CHECK_FALSE(mask->valid_at(-22.5, 101.25));
  // Diagonally between four centres, one of them missing: 3/4.
  CHECK(mask->coverage(0.0, 90.0) == Approx(0.75));
  // Beyond the outermost rows of a global grid (within a row spacing of the pole): clamped.
  CHECK(mask->coverage(-89.0, 112.5) == Approx(1.0));
  CHECK(mask->valid_at(90.0, 0.0));
  // Longitude wraps: between the last column (337.5) and the first (22.5), at 0 = 360 = -360.
  const auto east = ValidityMask::from_grid(small_grid({{2, 7}}));  // (22.5, 337.5)
  CHECK(east->coverage(22.5, 0.0) == Approx(0.5));
  CHECK(east->coverage(22.5, 360.0) == Approx(0.5));
  CHECK(east->coverage(22.5, -360.0) == Approx(0.5));
  CHECK(east->coverage(22.5, -11.25) == Approx(0.25));  // 3/4 of the way from 22.5 back to 337.5
  CHECK(east->coverage(22.5, 180.0) == Approx(1.0));
  CHECK(mask->coverage(NAN, 0.0) == 0.0);
}

TEST_CASE("mask: a regional grid has no data outside its cells", "[mask]") {
  LatLonGrid g;
  g.lat = {10.0, 11.0, 12.0};
  g.lon = {350.0, 351.0, 352.0, 353.0};  // starts in [0, 360), does not wrap
  g.data.assign(12, 0.0f);
  g.missing.assign(12, 0);
  g.missing[0] = 1;  // (10, 350)
  g.filled_missing = 1;
  const auto mask = ValidityMask::from_grid(g);
  REQUIRE(mask);
  CHECK_FALSE(mask->wrap_lon);
  CHECK(mask->dlon == 1.0);
  CHECK(mask->valid_at(11.0, 351.0));
  CHECK(mask->valid_at(11.0, -9.0));      // the same place
  CHECK(mask->valid_at(12.4, 353.4));     // within half a cell of the corner
  CHECK_FALSE(mask->valid_at(12.6, 352.0));  // north of the last row by more than half a cell
  CHECK_FALSE(mask->valid_at(9.4, 352.0));
  CHECK_FALSE(mask->valid_at(11.0, 353.6));  // east of the last column
  CHECK_FALSE(mask->valid_at(11.0, 349.4));  // west of the first
  CHECK(mask->valid_at(11.0, 349.6));
  CHECK_FALSE(mask->valid_at(11.0, 170.0));  // the far side of the globe
  CHECK_FALSE(mask->valid_at(10.0, 350.0));  // the missing cell itself

  // With no cell missing a regional grid still has a mask: no data outside its region.
  g.missing.clear();
  g.filled_missing = 0;
  CHECK_FALSE(ValidityMask::covers_sphere(g));
  const auto outside = ValidityMask::from_grid(g);
  REQUIRE(outside);
  CHECK(outside->missing_cells() == 0);
  CHECK_FALSE(outside->covers_sphere());
  CHECK(outside->valid_at(10.0, 350.0));
  CHECK_FALSE(outside->valid_at(11.0, 170.0));
  CHECK_FALSE(outside->valid_at(-60.0, 351.0));
  // A global grid's mask covers the sphere.
  CHECK(ValidityMask::covers_sphere(small_grid({})));
  CHECK(ValidityMask::from_grid(small_grid({{1, 2}}))->covers_sphere());
}

TEST_CASE("mask: an unevenly spaced axis takes the nearest grid row", "[mask]") {
  LatLonGrid g;
  g.lat = {-80.0, -10.0, 0.0, 80.0};  // uniform rows at -80, -26.7, 26.7, 80
  g.lon = {0.0, 90.0, 180.0, 270.0};
  g.global_lon = true;
  g.data.assign(16, 0.0f);
  g.missing.assign(16, 0);
  for (int c = 0; c < 4; ++c) g.missing[size_t(2 * 4 + c)] = 1;  // the row at 0 degrees
  g.filled_missing = 4;
  const auto mask = ValidityMask::from_grid(g);
  REQUIRE(mask);
  CHECK(mask->dlat == Approx(160.0 / 3));
  // Uniform row 1 (-26.7) is nearest to -10, valid; row 2 (26.7) nearest to 0, missing.
  CHECK(mask->runs() == std::vector<uint64_t>{8, 4, 4});
}

TEST_CASE("mask: damaged metadata is refused with the field named", "[mask]") {
  const nlohmann::json good = ValidityMask::from_grid(small_grid({{1, 2}}))->to_json();
  REQUIRE(error_of(good).empty());
  auto with = [&](const char* key, nlohmann::json v) {
    nlohmann::json j = good;
    j[key] = std::move(v);
    return error_of(j);
  };
  CHECK(with("rows", 1).find("mask.rows") != std::string::npos);
  CHECK(with("cols", 100000).find("mask.cols") != std::string::npos);
  CHECK(with("cols", "8").find("mask.cols") != std::string::npos);
  CHECK(with("dlat", -45.0).find("mask.dlat") != std::string::npos);
  CHECK(with("lat0", 80.0).find("outside -90..90") != std::string::npos);
  CHECK(with("dlon", 40.0).find("cover 360") != std::string::npos);
  CHECK(with("runs", nlohmann::json::array({10, 1, 20})).find("cover 31 cells") != std::string::npos);
  CHECK(with("runs", nlohmann::json::array({10, 1, 22})).find("more than rows x cols") != std::string::npos);
  CHECK(with("runs", nlohmann::json::array({10, 0, 1, 21})).find("entry 1 is 0") != std::string::npos);
  CHECK(with("runs", nlohmann::json::array({10, -1, 23})).find("entry 1") != std::string::npos);
  CHECK(with("missing_cells", 3).find("mask.missing_cells") != std::string::npos);
  CHECK(with("wrap_lon", 1).find("mask.wrap_lon") != std::string::npos);
  CHECK(error_of(nlohmann::json::array()).find("not a JSON object") != std::string::npos);
  // A count that would need a huge allocation is refused before any.
  nlohmann::json huge = good;
  huge["rows"] = 8192;
  huge["cols"] = 8192;
  huge["dlat"] = 0.01;
  huge["dlon"] = 360.0 / 8192;
  huge["runs"] = nlohmann::json::array({uint64_t(1) << 40});
  CHECK(error_of(huge).find("more than rows x cols") != std::string::npos);
}

TEST_CASE("mask: COADS SST's land, read from the file", "[mask][data]") {
  const LatLonGrid jul = read_netcdf_grid(parse_grid_spec(kData + "coads_climatology.cdf:SST:6"));
  REQUIRE(jul.missing.size() == jul.data.size());
  const auto mask = ValidityMask::from_grid(jul);
  REQUIRE(mask);
  CHECK(mask->missing_cells() == jul.filled_missing);
  CHECK(mask->rows == 90);
  CHECK(mask->cols == 180);
  CHECK(mask->wrap_lon);
  CHECK(mask->dlon == 2.0);
  // Land: the Sahara, central Asia, the Amazon; sea: the equatorial Pacific, the North Atlantic.
  CHECK_FALSE(mask->valid_at(23.0, 13.0));
  CHECK_FALSE(mask->valid_at(45.0, 90.0));
  CHECK_FALSE(mask->valid_at(-5.0, -60.0));
  CHECK(mask->valid_at(0.0, -140.0));
  CHECK(mask->valid_at(40.0, -40.0));
  // ETOPO has no missing cells: no mask.
  const LatLonGrid etopo = read_netcdf_grid(parse_grid_spec(kData + "etopo20.cdf"));
  CHECK(etopo.missing.empty());
  CHECK_FALSE(ValidityMask::from_grid(etopo));
}

TEST_CASE("mask: a .lod carries it, and a damaged one is refused at open naming the file and field", "[mask]") {
  ScalarMesh input = make_icosphere(2);
  for (size_t i = 0; i < input.positions.size(); ++i) input.values[i] = 10.0 * input.positions[i][2];
  const PositionGrid pg = stream_grid(Domain::sphere, input.positions, 16);
  snap_positions(input.positions, pg);
  BuildOptions o;
  o.base_vertices = 40;
  const Hierarchy h = build_hierarchy(input, o);
  const auto dir = std::filesystem::temp_directory_path() / ("lodglobe-mask-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  LodWriteOptions wo;
  wo.curve_points = 0;
  const nlohmann::json mask = ValidityMask::from_grid(small_grid({{1, 2}}))->to_json();
  const std::string good = (dir / "good.lod").string(), bad = (dir / "bad.lod").string();
  write_lod(good, h, input, pg, {{"name", "good"}, {"mask", mask}}, wo);
  const LodDataset d = LodDataset::open(good);
  REQUIRE(d.mask());
  CHECK(d.mask()->missing_cells() == 1);
  CHECK_FALSE(d.mask()->valid_at(-22.5, 112.5));
  nlohmann::json broken = mask;
  broken["runs"] = nlohmann::json::array({5, 5});
  write_lod(bad, h, input, pg, {{"name", "bad"}, {"mask", broken}}, wo);
  CHECK_THROWS_WITH(LodDataset::open(bad), Catch::Contains("bad.lod") && Catch::Contains("mask.runs"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("mask: the JSON mesh lists the vertices where the source had no data", "[mask]") {
  // The southern half missing: rows 0 and 1 (latitudes -67.5, -22.5), so the rule's boundary is the
  // equator (coverage 1/2 at 0 degrees).
  const auto mask = ValidityMask::from_grid(small_grid({{0, 0}, {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {0, 6}, {0, 7},
                                                        {1, 0}, {1, 1}, {1, 2}, {1, 3}, {1, 4}, {1, 5}, {1, 6}, {1, 7}}));
  REQUIRE(mask);
  ScalarMesh m = make_icosphere(2);
  MeshFormatOptions o;
  o.no_data = &*mask;
  const std::vector<uint8_t> bytes = encode_mesh(m, MeshFormat::json, o);
  const nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end());
  REQUIRE(j.contains("no_data"));
  std::vector<uint8_t> listed(m.vertex_count(), 0);
  for (const auto& v : j["no_data"]) listed.at(v.get<size_t>()) = 1;
  size_t south = 0;
  for (size_t i = 0; i < m.vertex_count(); ++i) {
    const double z = m.positions[i][2];
    if (z < -0.05) {
      CHECK(listed[i] == 1);
      ++south;
    }
    if (z > 0.05) CHECK(listed[i] == 0);
  }
  CHECK(south > 50);
  // PLY carries the same vertices as a uchar property, read back here as PLY's keep mask.
  const std::vector<uint8_t> ply = encode_mesh(m, MeshFormat::ply, o);
  const auto path = std::filesystem::temp_directory_path() / ("lodglobe-mask-ply-" + std::to_string(::getpid()) + ".ply");
  {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(ply.data()), std::streamsize(ply.size()));
  }
  PlyReadOptions ro;
  ro.keep_property = "no_data";
  const ScalarMesh back = read_ply(path.string(), ro);
  std::filesystem::remove(path);
  REQUIRE(back.keep.size() == m.vertex_count());
  CHECK(back.keep == listed);
  // Without a mask (or off the sphere) there is no such list.
  const std::vector<uint8_t> plain = encode_mesh(m, MeshFormat::json);
  CHECK_FALSE(nlohmann::json::parse(plain.begin(), plain.end()).contains("no_data"));
}

TEST_CASE("mask: a planar set's window maps its plane onto the grid", "[mask]") {
  auto mask = ValidityMask::from_grid(small_grid({{1, 2}}));  // the cell at (-22.5, 112.5)
  REQUIRE(mask);
  mask->plane = ValidityMask::PlaneWindow{90.0, 135.0, -45.0, 0.0};  // x: 90..135 E, y: 45 S..0
  const ValidityMask back = ValidityMask::from_json(mask->to_json());
  REQUIRE(back.plane);
  CHECK(back.plane->lon1 == 135.0);
  // (x, y) = (0.5, 0.5) is (-22.5, 112.5), the missing centre; (0, 1) is (0, 90): 3/4 valid.
  CHECK_FALSE(back.valid_at_point(Vec3{0.5, 0.5, 0}));
  CHECK(back.valid_at_point(Vec3{0.0, 1.0, 0}));
  CHECK(back.coverage(0.0, 90.0) == Approx(0.75));
  nlohmann::json j = mask->to_json();
  j["plane"]["lat1"] = -60.0;
  CHECK(error_of(j).find("mask.plane") != std::string::npos);
  j["plane"] = {{"lon0", 0}};
  CHECK(error_of(j).find("mask.plane.lon1") != std::string::npos);
  // The builder's flags: a vertex has data when it or a neighbour in the mesh does.
  ScalarMesh m;
  m.domain = Domain::plane;
  m.positions = {{0.5, 0.5, 0}, {0.45, 0.55, 0}, {0.5, 0.45, 0}, {0.0, 1.0, 0}, {0.1, 1.0, 0}};
  m.triangles = {{0, 2, 1}, {3, 1, 4}};
  m.values.assign(5, 0.0);
  const std::vector<uint8_t> flags = vertex_has_data(m, back);
  CHECK(flags == std::vector<uint8_t>{0, 1, 0, 1, 1});  // 1 is next to 3 (data); 0 and 2 only to each other and 1
}
