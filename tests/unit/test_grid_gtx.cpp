// GTX grids (codec/src/grid_gtx.cpp): files written here byte by byte, big-endian, as NOAA's
// description has them, and the real EGM96 model from Debian's proj-data checked against facts about
// the geoid that do not come from this code.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include "../support/gtx_file.hpp"
#include "../support/temp_dir.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/validity_mask.hpp"

using namespace lodglobe;

namespace {

const std::string kEgm96 = "/usr/share/proj/egm96_15.gtx";

using Gtx = testing::GtxGrid;
using testing::gtx_bytes;

std::string write(const testing::TempDir& dir, const std::string& name, const std::string& bytes) {
  return dir.write(name, std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
}

LatLonGrid read(const std::string& path) { return read_gtx_grid(parse_grid_spec(path)); }

// The value the file holds at (row, col), read straight from its bytes (not through the reader).
float file_value(const std::string& path, int cols, int row, int col) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(40 + 4 * (std::streamoff(row) * cols + col));
  unsigned char b[4];
  in.read(reinterpret_cast<char*>(b), 4);
  return std::bit_cast<float>(uint32_t(b[0]) << 24 | uint32_t(b[1]) << 16 | uint32_t(b[2]) << 8 | b[3]);
}

}  // namespace

TEST_CASE("a GTX grid from -180: rows from the south, columns rotated to start at 0", "[grid][gtx]") {
  const testing::TempDir dir("gtx");
  // 5 rows (-90..90 every 45), 8 columns from -180 every 45; value = 1000 row + column, in the file's order.
  Gtx g{-90, -180, 45, 45, 5, 8, {}};
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 8; ++c) g.values.push_back(float(1000 * r + c));
  const std::string path = write(dir, "world.gtx", gtx_bytes(g));
  CHECK(is_gtx_path(path));
  CHECK(is_gtx_path("/x/EGM.GTX"));
  CHECK_FALSE(is_gtx_path("/x/etopo5.cdf"));
  const LatLonGrid grid = read(path);
  REQUIRE(grid.rows() == 5);
  REQUIRE(grid.cols() == 8);
  CHECK(grid.global_lon);
  CHECK(grid.lat.front() == -90.0);
  CHECK(grid.lat.back() == 90.0);
  CHECK(grid.lon.front() == 0.0);  // the file's column 4 (-180 + 4 x 45)
  CHECK(grid.lon.back() == 315.0);
  CHECK(grid.units == "m");
  CHECK(grid.filled_missing == 0);
  CHECK(grid.missing.empty());
  // Longitude 0 is the file's column 4, longitude 315 (= -45) its column 7, 180 its column 0.
  CHECK(grid.at(2, 0) == 2004.0f);
  CHECK(grid.at(2, 7) == 2003.0f);
  CHECK(grid.at(1, 4) == 1000.0f);
  // Sampling between nodes is bilinear and wraps: halfway between -45 (col 3) and 0 (col 4) on row 2.
  CHECK(grid.sample(0.0, -22.5) == Approx(2003.5));
  CHECK(grid.sample(0.0, 337.5) == Approx(2003.5));
  // The pole rows are one point each: their mean.
  CHECK(grid.sample(90.0, 10.0) == Approx(4000 + 3.5));
  // The same grid through read_grid (by the name) and with its values sampled on an icosphere.
  const LatLonGrid same = read_grid(parse_grid_spec(path));
  CHECK(same.data == grid.data);
  CHECK_FALSE(ValidityMask::needed_for(grid));
}

TEST_CASE("GTX no-data nodes are missing and filled, and a regional GTX grid is masked outside", "[grid][gtx]") {
  const testing::TempDir dir("gtx");
  Gtx g{-90, 0, 30, 30, 7, 12, {}};
  for (int r = 0; r < 7; ++r)
    for (int c = 0; c < 12; ++c) g.values.push_back(float(r + c));
  g.values[3 * 12 + 5] = -88.8888f;  // NOAA's no-data value
  g.values[4 * 12 + 6] = NAN;
  const LatLonGrid grid = read(write(dir, "holes.gtx", gtx_bytes(g)));
  CHECK(grid.filled_missing == 2);
  REQUIRE(grid.missing.size() == grid.data.size());
  CHECK(grid.missing[3 * 12 + 5] == 1);
  CHECK(grid.missing[4 * 12 + 6] == 1);
  CHECK(grid.missing[3 * 12 + 6] == 0);
  // Filled from valid neighbours: within their range, never the marker.
  CHECK(grid.at(3, 5) > 6.0f);
  CHECK(grid.at(3, 5) < 10.0f);
  CHECK(grid.min_value == 0.0);
  CHECK(ValidityMask::needed_for(grid));

  // A VDatum-like regional grid: 20..50 N, -130..-60 E, every 10 degrees.
  Gtx r{20, -130, 10, 10, 4, 8, std::vector<float>(32, 1.5f)};
  const LatLonGrid reg = read(write(dir, "region.gtx", gtx_bytes(r)));
  CHECK_FALSE(reg.global_lon);
  CHECK(reg.lon.front() == 230.0);
  CHECK(reg.lon.back() == 300.0);
  CHECK(reg.lat.front() == 20.0);
  CHECK_FALSE(ValidityMask::from_grid(reg)->covers_sphere());
  // Starting a hair west of 0 it starts at 0, not at 360 (the shift by a turn rounds there).
  r.lon0 = -1e-229;
  const LatLonGrid hair = read(write(dir, "hair.gtx", gtx_bytes(r)));
  CHECK(hair.lon.front() == 0.0);
  CHECK(hair.lon[1] == 10.0);
  CHECK(hair.sample(30.0, 5.0) == Approx(1.5));
  r.lon0 = -2e-323;  // divided by 360 it is -0: no turn to shift by
  const LatLonGrid denormal = read(write(dir, "denormal.gtx", gtx_bytes(r)));
  CHECK(denormal.lon.front() == 0.0);
  CHECK(denormal.lon[1] == 10.0);

  // Too many no-data nodes: the policy refuses, as for netCDF.
  Gtx m = g;
  for (size_t i = 0; i < m.values.size(); i += 2) m.values[i] = -88.8888f;
  m.values[1] = -88.8888f;
  CHECK_THROWS_WITH(read(write(dir, "sparse.gtx", gtx_bytes(m))), Catch::Contains("are missing") && Catch::Contains("sparse.gtx"));
  for (float& v : m.values) v = -88.8888f;
  CHECK_THROWS_WITH(read(write(dir, "empty.gtx", gtx_bytes(m))), Catch::Contains("all 84 cells") && Catch::Contains("-88.8888"));
}

TEST_CASE("damaged GTX files give one clear InputError before anything is allocated", "[grid][gtx]") {
  const testing::TempDir dir("gtx");
  Gtx ok{-90, 0, 45, 90, 5, 4, std::vector<float>(20, 1.0f)};
  const std::string good = gtx_bytes(ok);
  auto fails = [&](const std::string& name, const std::string& bytes) {
    return read_gtx_grid(parse_grid_spec(write(dir, name, bytes)));
  };
  CHECK_NOTHROW(fails("good.gtx", good));
  CHECK_THROWS_WITH(fails("short.gtx", good.substr(0, 17)), Catch::Contains("17 bytes, fewer than a GTX header"));
  CHECK_THROWS_WITH(fails("cut.gtx", good.substr(0, good.size() - 6)), Catch::Contains("truncated") && Catch::Contains("cut.gtx"));
  CHECK_THROWS_WITH(fails("long.gtx", good + "xyz"), Catch::Contains("describes 120 bytes but the file has 123"));
  Gtx bad = ok;
  bad.rows = 1;
  bad.values.resize(4);
  CHECK_THROWS_WITH(fails("one-row.gtx", gtx_bytes(bad)), Catch::Contains("at least 2 rows"));
  bad = ok;
  bad.rows = -5;
  CHECK_THROWS_WITH(fails("negative.gtx", gtx_bytes(bad)), Catch::Contains("at least 2 rows"));
  // A header promising 10^10 cells in a 120-byte file: refused by the count, not by an allocation.
  bad = ok;
  bad.rows = 100000;
  bad.cols = 100000;
  CHECK_THROWS_WITH(fails("huge.gtx", gtx_bytes(bad)), Catch::Contains("too large"));
  bad = ok;
  bad.rows = 20000;
  bad.cols = 20000;
  bad.dlat = 0.001;
  CHECK_THROWS_WITH(fails("big.gtx", gtx_bytes(bad)), Catch::Contains("truncated"));
  bad = ok;
  bad.dlon = 0;
  CHECK_THROWS_WITH(fails("flat.gtx", gtx_bytes(bad)), Catch::Contains("steps must be positive"));
  bad = ok;
  bad.dlat = 1e-300;  // positive, but -90 + 1e-300 is -90: rows at one latitude
  CHECK_THROWS_WITH(fails("tiny.gtx", gtx_bytes(bad)), Catch::Contains("not strictly monotonic"));
  bad = ok;
  bad.lon0 = 100;
  bad.dlon = 1e-300;
  CHECK_THROWS_WITH(fails("tiny-lon.gtx", gtx_bytes(bad)), Catch::Contains("not strictly monotonic"));
  bad = ok;
  bad.lat0 = NAN;
  CHECK_THROWS_WITH(fails("nan.gtx", gtx_bytes(bad)), Catch::Contains("non-finite"));
  bad = ok;
  bad.lat0 = -60;  // 5 rows of 45 degrees from -60 end at 120
  CHECK_THROWS_WITH(fails("lat.gtx", gtx_bytes(bad)), Catch::Contains("outside [-90, 90]"));
  bad = ok;
  bad.cols = 6;  // 0 .. 450 degrees: more than a full circle
  bad.values.resize(30, 1.0f);
  CHECK_THROWS_WITH(fails("wide.gtx", gtx_bytes(bad)), Catch::Contains("more than a full circle"));
  CHECK_THROWS_WITH(read_gtx_grid(parse_grid_spec(dir.file("none.gtx"))), Catch::Contains("cannot open") && Catch::Contains("no such file"));
  const std::string path = write(dir, "named.gtx", good);
  CHECK_THROWS_WITH(read_gtx_grid(parse_grid_spec(path + ":ROSE")), Catch::Contains("holds one field") && Catch::Contains(":ROSE"));
  CHECK_THROWS_WITH(read_gtx_grid(parse_grid_spec(path + "::2")), Catch::Contains("holds one field"));
}

TEST_CASE("EGM96 from proj-data: the geoid's known low, high and the value at 0 N 0 E", "[grid][gtx][data]") {
  const LatLonGrid g = read(kEgm96);
  REQUIRE(g.rows() == 721);
  REQUIRE(g.cols() == 1440);
  CHECK(g.global_lon);
  CHECK(g.lon.front() == 0.0);
  CHECK(g.lat.front() == -90.0);
  CHECK(g.missing.empty());
  // EGM96's undulation at the origin is +17.16 m; its lowest point, -107 m, is the Indian Ocean
  // low south of Sri Lanka (about 4.7 N, 78.8 E) and its highest, +85 m, lies over New Guinea
  // (about 8 S, 147 E).
  CHECK(g.sample(0.0, 0.0) == Approx(17.16).margin(0.01));
  CHECK(g.min_value == Approx(-107.0).margin(0.1));
  CHECK(g.max_value == Approx(85.4).margin(0.1));
  CHECK(g.sample(4.75, 78.75) == Approx(g.min_value));
  CHECK(g.sample(-8.25, 147.25) == Approx(g.max_value));
  // Nodes against the file's own bytes: (lat, lon) is file row (lat + 90) / 0.25 and column
  // (lon + 180) / 0.25, the grid's columns start at longitude 0.
  for (const auto& [lat, lon] : {std::pair{0.0, 0.0}, {45.5, 7.25}, {-33.75, 151.0}, {60.0, -150.0}, {-89.75, 359.75}}) {
    const int row = int(std::lround((lat + 90) / 0.25));
    const int col = int(std::lround(std::fmod(lon + 180 + 360, 360.0) / 0.25));
    CAPTURE(lat, lon);
    CHECK(g.sample(lat, lon) == Approx(file_value(kEgm96, 1440, row, col)).epsilon(1e-6));
  }
  // On an icosphere the field has the geoid's spread: mean near 0 m, standard deviation ~30 m.
  const ScalarMesh sphere = make_icosphere(4);
  const std::vector<double> v = sample_grid(g, sphere.positions);
  double sum = 0, sq = 0;
  for (double x : v) sum += x, sq += x * x;
  const double mean = sum / double(v.size()), sd = std::sqrt(sq / double(v.size()) - mean * mean);
  CHECK(std::abs(mean) < 3.0);
  CHECK(sd == Approx(30).margin(5));
}
