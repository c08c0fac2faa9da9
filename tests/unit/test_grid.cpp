#include <catch2/catch.hpp>

#include <netcdf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "lodglobe/grid.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/validity_mask.hpp"

using namespace lodglobe;
namespace fs = std::filesystem;

namespace {

const std::string kData = "/usr/share/ferret-vis/data/";

// A fresh directory per test case, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    std::random_device rd;
    path = fs::temp_directory_path() / ("lodglobe-test-grid-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

struct Att {
  std::string name;
  nc_type type;
  std::vector<double> values;
};

// A small netCDF-3 file: one data variable over [extra dims...,] lat, lon (or lon, lat).
struct TestFile {
  std::vector<double> lat, lon;
  std::string lat_name = "lat", lon_name = "lon";
  std::string lat_units = "degrees_north", lon_units = "degrees_east";
  std::vector<size_t> extra;  // sizes of leading dimensions (time, depth)
  bool lon_first = false;
  int mode = NC_CLOBBER;  // netCDF-3 classic unless told otherwise
  bool bounds = false;    // add a CF bounds variable lat_bnds(lat, nv)
  nc_type type = NC_FLOAT;
  std::vector<Att> atts;
  // Raw stored value at extra index e (flattened), lat index i, lon index j (file order).
  std::function<double(size_t e, size_t i, size_t j)> raw = [](size_t, size_t i, size_t j) { return double(i * 100 + j); };

  void write(const std::string& path) const {
    int nc = -1;
    REQUIRE(nc_create(path.c_str(), mode, &nc) == NC_NOERR);
    std::vector<int> dims;
    for (size_t k = 0; k < extra.size(); ++k) {
      int d = -1;
      REQUIRE(nc_def_dim(nc, ("extra" + std::to_string(k)).c_str(), extra[k], &d) == NC_NOERR);
      dims.push_back(d);
    }
    int dlat = -1, dlon = -1, vlat = -1, vlon = -1, var = -1;
    REQUIRE(nc_def_dim(nc, lat_name.c_str(), lat.size(), &dlat) == NC_NOERR);
    REQUIRE(nc_def_dim(nc, lon_name.c_str(), lon.size(), &dlon) == NC_NOERR);
    REQUIRE(nc_def_var(nc, lat_name.c_str(), NC_DOUBLE, 1, &dlat, &vlat) == NC_NOERR);
    REQUIRE(nc_def_var(nc, lon_name.c_str(), NC_DOUBLE, 1, &dlon, &vlon) == NC_NOERR);
    if (!lat_units.empty()) nc_put_att_text(nc, vlat, "units", lat_units.size(), lat_units.c_str());
    if (!lon_units.empty()) nc_put_att_text(nc, vlon, "units", lon_units.size(), lon_units.c_str());
    dims.push_back(lon_first ? dlon : dlat);
    dims.push_back(lon_first ? dlat : dlon);
    REQUIRE(nc_def_var(nc, "field", type, static_cast<int>(dims.size()), dims.data(), &var) == NC_NOERR);
    int vb = -1;
    if (bounds) {
      int dnv = -1;
      REQUIRE(nc_def_dim(nc, "nv", 2, &dnv) == NC_NOERR);
      const int bd[2] = {dlat, dnv};
      REQUIRE(nc_def_var(nc, "lat_bnds", NC_DOUBLE, 2, bd, &vb) == NC_NOERR);
    }
    nc_put_att_text(nc, var, "units", 1, "K");
    nc_put_att_text(nc, var, "long_name", 10, "test field");
    for (const Att& a : atts) REQUIRE(nc_put_att_double(nc, var, a.name.c_str(), a.type, a.values.size(), a.values.data()) == NC_NOERR);
    REQUIRE(nc_enddef(nc) == NC_NOERR);
    REQUIRE(nc_put_var_double(nc, vlat, lat.data()) == NC_NOERR);
    REQUIRE(nc_put_var_double(nc, vlon, lon.data()) == NC_NOERR);
    size_t ne = 1;
    for (size_t e : extra) ne *= e;
    std::vector<double> buf;
    for (size_t e = 0; e < ne; ++e)
      for (size_t a = 0; a < (lon_first ? lon.size() : lat.size()); ++a)
        for (size_t b = 0; b < (lon_first ? lat.size() : lon.size()); ++b)
          buf.push_back(lon_first ? raw(e, b, a) : raw(e, a, b));
    REQUIRE(nc_put_var_double(nc, var, buf.data()) == NC_NOERR);
    if (bounds) {
      std::vector<double> b;
      for (double l : lat) b.push_back(l - 1), b.push_back(l + 1);
      REQUIRE(nc_put_var_double(nc, vb, b.data()) == NC_NOERR);
    }
    REQUIRE(nc_close(nc) == NC_NOERR);
  }
};

std::vector<double> range(double first, double step, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(first + step * i);
  return v;
}

}  // namespace

TEST_CASE("grid spec strings split into file, variable and indices", "[grid]") {
  GridSpec g = parse_grid_spec("/data/x.nc");
  CHECK(g.path == "/data/x.nc");
  CHECK(g.variable.empty());
  CHECK(g.index.empty());
  g = parse_grid_spec("/data/x.nc:SST");
  CHECK(g.path == "/data/x.nc");
  CHECK(g.variable == "SST");
  g = parse_grid_spec("/data/x.nc:SST:3,0,12");
  CHECK(g.index == std::vector<long>{3, 0, 12});
  g = parse_grid_spec("x.nc::2");
  CHECK(g.variable.empty());
  CHECK(g.index == std::vector<long>{2});
  CHECK_THROWS_AS(parse_grid_spec(""), InputError);
  CHECK_THROWS_WITH(parse_grid_spec("x.nc:SST:a"), Catch::Contains("'a' is not a non-negative integer"));
  CHECK_THROWS_AS(parse_grid_spec("x.nc:SST:-1"), InputError);
  CHECK_THROWS_AS(parse_grid_spec("x.nc:SST:1,,2"), InputError);
  CHECK_THROWS_WITH(parse_grid_spec("x.nc:A:1:2"), Catch::Contains("too many"));
  CHECK_THROWS_AS(parse_grid_spec(":SST"), InputError);

  TempDir dir;
  const std::string odd = dir.file("a:b.nc");
  std::ofstream(odd) << "x";
  g = parse_grid_spec(odd + ":V:1");
  CHECK(g.path == odd);
  CHECK(g.variable == "V");
  CHECK(g.index == std::vector<long>{1});
}

TEST_CASE("etopo20 is read right side up with its wrap column dropped", "[grid][data]") {
  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(kData + "etopo20.cdf"));
  CHECK(g.variable == "ROSE");
  CHECK(g.units == "METERS");
  REQUIRE(g.rows() == 540);
  REQUIRE(g.cols() == 1080);  // 1081 in the file: the last column repeats the first at +360
  CHECK(g.data.size() == 540u * 1080u);
  CHECK(g.global_lon);
  CHECK(g.filled_missing == 0);
  CHECK(g.lat.front() == Approx(-89.8333).margin(1e-3));
  CHECK(g.lat.back() == Approx(89.8333).margin(1e-3));
  CHECK(g.lon.front() >= 0.0);
  CHECK(g.lon.front() < 0.34);
  CHECK(g.lon.back() < 360.0);
  CHECK(std::is_sorted(g.lat.begin(), g.lat.end()));
  CHECK(std::adjacent_find(g.lon.begin(), g.lon.end(), std::greater_equal<>()) == g.lon.end());
  CHECK(std::none_of(g.data.begin(), g.data.end(), [](float v) { return std::isnan(v); }));
  CHECK(g.min_value < -8000);
  CHECK(g.max_value > 5000);

  // Orientation: Himalaya high, mid-Pacific deep, Antarctica high at the south pole, Arctic Ocean deep.
  CHECK(g.sample(27.99, 86.93) > 4000);
  CHECK(g.sample(0.0, 180.0) < -3000);
  CHECK(g.sample(0.0, -180.0) == Approx(g.sample(0.0, 180.0)));
  CHECK(g.sample(-90.0, 0.0) > 2000);
  CHECK(g.sample(-90.0, 0.0) == Approx(g.sample(-90.0, 123.0)));  // one value at the pole
  CHECK(g.sample(90.0, 0.0) < -2000);
  CHECK(g.sample(46.5, 8.0) > 1000);       // the Alps
  CHECK(g.sample(40.0, -100.0) > 300);     // the Great Plains: western longitudes resolve
  CHECK(g.sample(-20.0, -120.0) < -3000);  // the south-east Pacific

  // Wrap: continuous across the seam, periodic in longitude.
  CHECK(g.sample(0.0, 359.99) == Approx(g.sample(0.0, 0.01)).margin(20.0));
  CHECK(g.sample(10.0, -170.0) == Approx(g.sample(10.0, 190.0)));
  CHECK(g.sample(10.0, 725.0) == Approx(g.sample(10.0, 5.0)));
  // Grid nodes reproduce the stored values.
  CHECK(g.sample(g.lat[300], g.lon[700]) == Approx(g.at(300, 700)));
  CHECK(g.sample(g.lat[10], g.lon[0]) == Approx(g.at(10, 0)));
}

TEST_CASE("etopo60 sampled on an icosphere: land covers about 30 percent", "[grid][data]") {
  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(kData + "etopo60.cdf:ROSE"));
  CHECK(g.rows() == 180);
  CHECK(g.cols() == 360);
  const ScalarMesh m = make_icosphere(5);
  const std::vector<double> v = sample_grid(g, m.positions);
  REQUIRE(v.size() == m.vertex_count());
  CHECK(std::none_of(v.begin(), v.end(), [](double x) { return std::isnan(x); }));
  const double land = static_cast<double>(std::count_if(v.begin(), v.end(), [](double x) { return x > 0; })) / v.size();
  CHECK(land > 0.25);
  CHECK(land < 0.35);
  for (double x : v) {
    REQUIRE(x >= g.min_value - 1e-6);
    REQUIRE(x <= g.max_value + 1e-6);
  }
  // The icosphere's north pole is vertex-free; check the helper's own geometry instead.
  CHECK(sample_grid(g, {{0.0, 0.0, 1.0}})[0] == Approx(g.sample(90.0, 0.0)));
  CHECK(sample_grid(g, {{-1.0, 0.0, 0.0}})[0] == Approx(g.sample(0.0, 180.0)));
}

TEST_CASE("etopo5 lists its variable without reading the data", "[grid][data]") {
  CHECK(list_variables(kData + "etopo5.cdf") == std::vector<std::string>{"ROSE"});
  const std::vector<std::string> coads = list_variables(kData + "coads_climatology.cdf");
  CHECK(coads.size() == 7);
  CHECK(coads.front() == "SST");
}

TEST_CASE("COADS SST: time index, land filled, helpful errors", "[grid][data]") {
  const std::string f = kData + "coads_climatology.cdf";
  const LatLonGrid jan = read_netcdf_grid(parse_grid_spec(f + ":SST"));
  const LatLonGrid jul = read_netcdf_grid(parse_grid_spec(f + ":SST:6"));
  CHECK(jan.rows() == 90);
  CHECK(jan.cols() == 180);
  CHECK(jan.filled_missing > 1000);  // land and unobserved ocean
  CHECK(std::none_of(jan.data.begin(), jan.data.end(), [](float v) { return std::isnan(v); }));
  CHECK(jan.min_value > -3.0);
  CHECK(jan.max_value < 35.0);
  CHECK(jan.sample(0.0, 180.0) > 25.0);  // the warm pool
  // Northern summer is warmer in the North Atlantic than northern winter.
  CHECK(jul.sample(40.0, -40.0) > jan.sample(40.0, -40.0) + 2.0);
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f + ":SST:12")), Catch::Contains("valid: 0..11"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f + ":SST:0,0")), Catch::Contains("2 indices"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f)), Catch::Contains("available: SST, AIRT"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f + ":FOO")),
                    Catch::Contains("unknown variable 'FOO'") && Catch::Contains("available: SST"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f + ":COADSX")), Catch::Contains("1 dimension"));
  // A strict policy refuses the slice.
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(f + ":SST"), MissingPolicy{0.1}), Catch::Contains("missing"));
}

TEST_CASE("descending latitudes, -180..180 longitudes, packed shorts and a fill value", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {60, 30, 0, -30, -60};
  t.lon = range(-180, 30, 12);
  t.type = NC_SHORT;
  t.atts = {{"scale_factor", NC_DOUBLE, {0.5}}, {"add_offset", NC_DOUBLE, {100.0}}, {"_FillValue", NC_SHORT, {-32768}}};
  // raw = 10*lat_index + lon_index, with a hole at lat 0, lon 0.
  t.raw = [&](size_t, size_t i, size_t j) { return (i == 2 && t.lon[j] == 0.0) ? -32768.0 : double(10 * i + j); };
  const std::string path = dir.file("packed.nc");
  t.write(path);

  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(path));
  CHECK(g.variable == "field");
  CHECK(g.units == "K");
  CHECK(g.long_name == "test field");
  CHECK(g.lat == std::vector<double>{-60, -30, 0, 30, 60});
  CHECK(g.lon == range(0, 30, 12));
  CHECK(g.global_lon);
  CHECK(g.filled_missing == 1);
  auto expect = [&](double lat, double lon) {
    const size_t i = static_cast<size_t>(std::find(t.lat.begin(), t.lat.end(), lat) - t.lat.begin());
    const double l = lon >= 180 ? lon - 360 : lon;
    const size_t j = static_cast<size_t>(std::find(t.lon.begin(), t.lon.end(), l) - t.lon.begin());
    return 100.0 + 0.5 * double(10 * i + j);
  };
  for (size_t r = 0; r < g.rows(); ++r)
    for (size_t c = 0; c < g.cols(); ++c) {
      if (g.lat[r] == 0.0 && g.lon[c] == 0.0) continue;
      REQUIRE(g.at(r, c) == Approx(expect(g.lat[r], g.lon[c])));
    }
  // The hole is the mean of its four neighbours (the left one across the seam at lon 330).
  const double hole = (expect(30, 0) + expect(-30, 0) + expect(0, 30) + expect(0, 330)) / 4;
  CHECK(g.at(2, 0) == Approx(hole));
  CHECK(g.sample(0.0, 0.0) == Approx(hole));
  // Between nodes the sample is bilinear, also across the seam.
  CHECK(g.sample(-45.0, 15.0) == Approx((expect(-60, 0) + expect(-60, 30) + expect(-30, 0) + expect(-30, 30)) / 4));
  CHECK(g.sample(15.0, 345.0) == Approx((expect(0, 330) + g.at(2, 0) + expect(30, 330) + expect(30, 0)) / 4));
  CHECK(g.sample(15.0, -15.0) == Approx(g.sample(15.0, 345.0)));
}

TEST_CASE("poles: cell-centred rows interpolate to the row mean, a pole row is its mean", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {-60, -20, 20, 60};  // cell-centred, 40 degrees apart: 30 degrees short of each pole
  t.lon = range(0, 90, 4);
  t.raw = [](size_t, size_t i, size_t j) { return double(i * 10 + j); };
  t.write(dir.file("cells.nc"));
  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(dir.file("cells.nc")));
  CHECK(g.south_pole_value == Approx(1.5));
  CHECK(g.north_pole_value == Approx(31.5));
  CHECK(g.sample(-90.0, 0.0) == Approx(1.5));
  CHECK(g.sample(90.0, 270.0) == Approx(31.5));
  CHECK(g.sample(75.0, 0.0) == Approx((31.5 + 30.0) / 2));  // halfway between the last row and the pole
  CHECK(g.sample(-60.0, 90.0) == Approx(1.0));

  TestFile p = t;
  p.lat = {-90, -30, 30, 90};
  p.write(dir.file("poles.nc"));
  const LatLonGrid q = read_netcdf_grid(parse_grid_spec(dir.file("poles.nc")));
  CHECK(q.sample(-90.0, 0.0) == Approx(1.5));
  CHECK(q.sample(-90.0, 200.0) == Approx(1.5));
  CHECK(q.sample(90.0, 90.0) == Approx(31.5));
  CHECK(q.sample(-60.0, 90.0) == Approx((1.5 + 11.0) / 2));  // the pole row counts as its mean
}

TEST_CASE("3-D variables take an index, and lon-major layouts are transposed", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {-45, 0, 45};
  t.lon = range(0, 90, 4);
  t.extra = {3};
  t.raw = [](size_t e, size_t i, size_t j) { return double(1000 * e + 10 * i + j); };
  t.write(dir.file("time.nc"));
  const LatLonGrid g0 = read_netcdf_grid(parse_grid_spec(dir.file("time.nc")));
  const LatLonGrid g2 = read_netcdf_grid(parse_grid_spec(dir.file("time.nc") + ":field:2"));
  CHECK(g0.at(1, 2) == 12.0f);
  CHECK(g2.at(1, 2) == 2012.0f);
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("time.nc") + ":field:3")),
                    Catch::Contains("extra0") && Catch::Contains("valid: 0..2"));

  TestFile u = t;
  u.lon_first = true;
  u.extra = {};
  u.write(dir.file("lonlat.nc"));
  const LatLonGrid h = read_netcdf_grid(parse_grid_spec(dir.file("lonlat.nc")));
  REQUIRE(h.rows() == 3);
  REQUIRE(h.cols() == 4);
  for (size_t r = 0; r < 3; ++r)
    for (size_t c = 0; c < 4; ++c) CHECK(h.at(r, c) == float(10 * r + c));
}

TEST_CASE("missing_value, valid_range and NaN are missing, and the policy limits them", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = range(-75, 30, 6);
  t.lon = range(0, 30, 12);
  t.type = NC_FLOAT;
  t.atts = {{"missing_value", NC_FLOAT, {-999.0f}}, {"valid_range", NC_FLOAT, {0.0, 1000.0}}};
  // Row 0: missing_value; row 1: out of the valid range; row 2 col 0: NaN; the rest valid.
  t.raw = [](size_t, size_t i, size_t j) {
    if (i == 0) return -999.0;
    if (i == 1) return 5000.0;
    if (i == 2 && j == 0) return double(NAN);
    return double(10 * i + j);
  };
  t.write(dir.file("m.nc"));
  const size_t missing = 12 + 12 + 1;
  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(dir.file("m.nc")));
  CHECK(g.filled_missing == missing);
  CHECK(std::none_of(g.data.begin(), g.data.end(), [](float v) { return std::isnan(v); }));
  CHECK(g.min_value >= 21.0);
  CHECK(g.max_value <= 61.0);
  // Row 1 sits next to row 2, row 0 is filled from row 1 one ring later: both equal row 2 here.
  CHECK(g.at(1, 5) == Approx(25.0));
  CHECK(g.at(0, 5) == Approx(25.0));
  CHECK(g.at(2, 0) == Approx((30.0 + 21.0 + 31.0) / 3));  // up, right and across the seam (row 2 col 11)
  const double frac = double(missing) / 72;
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("m.nc")), MissingPolicy{frac - 0.01}),
                    Catch::Contains("34.7% of the 72 cells are missing"));
  CHECK_NOTHROW(read_netcdf_grid(parse_grid_spec(dir.file("m.nc")), MissingPolicy{frac}));

  // valid_min in unpacked units (type of scale_factor, not of the packed shorts).
  TestFile s;
  s.lat = {-30, 30};
  s.lon = range(0, 120, 3);
  s.type = NC_SHORT;
  s.atts = {{"scale_factor", NC_FLOAT, {2.0}}, {"valid_min", NC_FLOAT, {10.0}}};
  s.raw = [](size_t, size_t i, size_t j) { return double(3 * i + j + 4); };  // unpacked 8, 10, 12, 14, 16, 18
  s.write(dir.file("vmin.nc"));
  const LatLonGrid v = read_netcdf_grid(parse_grid_spec(dir.file("vmin.nc")));
  CHECK(v.filled_missing == 1);
  CHECK(v.at(0, 0) == Approx((10.0 + 12.0 + 14.0) / 3));

  TestFile all = t;
  all.raw = [](size_t, size_t, size_t) { return -999.0; };
  all.write(dir.file("all.nc"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("all.nc")), MissingPolicy{1.0}), Catch::Contains("all 72 cells"));
}

TEST_CASE("duplicated wrap column, shifted and regional longitudes", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {-45, 45};
  t.lon = range(0, 30, 13);  // 0 .. 360 inclusive
  t.raw = [](size_t, size_t i, size_t j) { return double(100 * i + (j % 12)); };
  t.write(dir.file("wrap.nc"));
  const LatLonGrid g = read_netcdf_grid(parse_grid_spec(dir.file("wrap.nc")));
  CHECK(g.cols() == 12);
  CHECK(g.global_lon);
  CHECK(g.sample(-45.0, 345.0) == Approx(5.5));

  TestFile r = t;
  r.lon = range(-20, 10, 5);  // -20 .. 20: regional, contiguous across Greenwich
  r.lat = {40, 50, 60};
  r.raw = [](size_t, size_t i, size_t j) { return double(10 * i + j); };
  r.write(dir.file("regional.nc"));
  const LatLonGrid h = read_netcdf_grid(parse_grid_spec(dir.file("regional.nc")));
  CHECK_FALSE(h.global_lon);
  CHECK(h.lon == std::vector<double>{340, 350, 360, 370, 380});
  CHECK(h.sample(50.0, -15.0) == Approx(10.5));
  CHECK(h.sample(50.0, 5.0) == Approx(12.5));
  CHECK(h.sample(50.0, 60.0) == Approx(14.0));    // east of the window: clamp to the east edge
  CHECK(h.sample(50.0, -100.0) == Approx(10.0));  // west of it: the west edge
  CHECK(h.sample(80.0, -20.0) == Approx(20.0));   // regional in latitude: clamp, no pole value
  CHECK(h.sample(-10.0, 0.0) == Approx(2.0));
  // What the clamping makes up outside the region is not data: the mask says so (validity_mask.hpp).
  const auto outside = ValidityMask::from_grid(h);
  REQUIRE(outside);
  CHECK(outside->missing_cells() == 0);
  CHECK(outside->valid_at(50.0, 5.0));
  CHECK(outside->valid_at(50.0, -20.0));
  CHECK_FALSE(outside->valid_at(50.0, 60.0));
  CHECK_FALSE(outside->valid_at(50.0, -100.0));
  CHECK_FALSE(outside->valid_at(80.0, -20.0));
  CHECK_FALSE(ValidityMask::from_grid(g));  // the wrapping grid reaches both poles' rows: nothing to mask

  TestFile d = t;
  d.lon = range(350, -30, 12);  // descending 350 .. 20
  d.raw = [](size_t, size_t, size_t j) { return double(j); };
  d.write(dir.file("desc.nc"));
  const LatLonGrid k = read_netcdf_grid(parse_grid_spec(dir.file("desc.nc")));
  CHECK(k.lon.front() == Approx(20.0));
  CHECK(k.at(0, 0) == 11.0f);
  CHECK(k.at(0, 11) == 0.0f);
}

TEST_CASE("CF detection by standard_name, axis and names, and failures name what is missing", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {-45, 45};
  t.lon = range(0, 90, 4);
  t.lat_name = "Latitude";
  t.lon_name = "LONGITUDE";
  t.lat_units = "";
  t.lon_units = "";
  t.write(dir.file("names.nc"));
  CHECK(read_netcdf_grid(parse_grid_spec(dir.file("names.nc"))).cols() == 4);

  // A bounds variable does not make the choice ambiguous, but is listed.
  TestFile b = t;
  b.bounds = true;
  b.write(dir.file("bounds.nc"));
  CHECK(read_netcdf_grid(parse_grid_spec(dir.file("bounds.nc"))).variable == "field");
  CHECK(list_variables(dir.file("bounds.nc")) == std::vector<std::string>{"field", "lat_bnds"});
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("bounds.nc") + ":lat_bnds")), Catch::Contains("no longitude dimension"));

  TestFile x = t;
  x.lat_name.assign(1, 'y');  // assign(): GCC 12 warns falsely (-Wrestrict) on = "y"
  x.lon_name.assign(1, 'x');
  x.write(dir.file("xy.nc"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("xy.nc"))),
                    Catch::Contains("no latitude dimension") && Catch::Contains("y(2)"));

  TestFile bad = t;
  bad.lat = {-95, 45};
  bad.write(dir.file("lat95.nc"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("lat95.nc"))), Catch::Contains("outside [-90, 90]"));

  TestFile twice = t;
  twice.lon = {0, 90, 90, 180};
  twice.write(dir.file("mono.nc"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("mono.nc"))), Catch::Contains("not strictly monotonic"));

  // standard_name and axis attributes identify coordinates with unusual names.
  const std::string path = dir.file("attrs.nc");
  int nc = -1, dy = -1, dx = -1, vy = -1, vx = -1, v = -1;
  REQUIRE(nc_create(path.c_str(), NC_CLOBBER, &nc) == NC_NOERR);
  nc_def_dim(nc, "northing", 2, &dy);
  nc_def_dim(nc, "easting", 3, &dx);
  nc_def_var(nc, "northing", NC_FLOAT, 1, &dy, &vy);
  nc_def_var(nc, "easting", NC_FLOAT, 1, &dx, &vx);
  nc_put_att_text(nc, vy, "standard_name", 8, "latitude");
  nc_put_att_text(nc, vx, "axis", 1, "X");
  const int dims[2] = {dy, dx};
  nc_def_var(nc, "h", NC_DOUBLE, 2, dims, &v);
  nc_enddef(nc);
  const float ys[2] = {-10, 10}, xs[3] = {0, 120, 240};
  const double hs[6] = {1, 2, 3, 4, 5, 6};
  nc_put_var_float(nc, vy, ys);
  nc_put_var_float(nc, vx, xs);
  nc_put_var_double(nc, v, hs);
  REQUIRE(nc_close(nc) == NC_NOERR);
  const LatLonGrid a = read_netcdf_grid(parse_grid_spec(path + ":h"));
  CHECK(a.global_lon);
  CHECK(a.at(1, 2) == 6.0f);
}

TEST_CASE("64-bit offset, CDF-5 and netCDF-4 files read alike", "[grid]") {
  TempDir dir;
  TestFile t;
  t.lat = {-45, 0, 45};
  t.lon = range(-90, 90, 4);
  t.extra = {2};
  t.type = NC_DOUBLE;
  t.raw = [](size_t e, size_t i, size_t j) { return double(100 * e + 10 * i + j); };
  for (int mode : {NC_CLOBBER | NC_64BIT_OFFSET, NC_CLOBBER | NC_64BIT_DATA, NC_CLOBBER | NC_NETCDF4}) {
    t.mode = mode;
    const std::string p = dir.file(std::to_string(mode) + ".nc");
    t.write(p);
    const LatLonGrid g = read_netcdf_grid(parse_grid_spec(p + "::1"));
    CHECK(g.lon == std::vector<double>{0, 90, 180, 270});
    CHECK(g.at(2, 0) == 121.0f);  // lat 45, lon 0 = source column 1
    CHECK(g.units == "K");
  }
}

TEST_CASE("unreadable files give InputError, never a crash", "[grid]") {
  TempDir dir;
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("nope.nc"))), Catch::Contains("no such file"));
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.path.string())), Catch::Contains("directory"));
  CHECK_THROWS_AS(list_variables(dir.file("nope.nc")), InputError);

  std::mt19937 rng(7);
  std::string junk(4096, '\0');
  for (char& c : junk) c = static_cast<char>(rng());
  std::ofstream(dir.file("junk.nc"), std::ios::binary) << junk;
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("junk.nc"))), Catch::Contains("cannot open"));

  // Truncated copies of a real file: inside the header, and inside the data.
  std::ifstream in(kData + "etopo60.cdf", std::ios::binary);
  const std::string whole((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(whole.size() > 200000);
  for (size_t cut : {size_t{100}, whole.size() / 2, whole.size() - 10}) {
    const std::string p = dir.file("cut" + std::to_string(cut) + ".cdf");
    std::ofstream(p, std::ios::binary) << whole.substr(0, cut);
    CHECK_THROWS_AS(read_netcdf_grid(parse_grid_spec(p)), InputError);
  }
  // A corrupt variable count: libnetcdf 4.9 would allocate gigabytes and crash; the header check refuses it.
  std::string bad = whole;
  const size_t vars = bad.find(std::string("\0\0\0\x0b", 4));
  REQUIRE(vars != std::string::npos);
  bad[vars + 4] = 0x57;
  std::ofstream(dir.file("vars.cdf"), std::ios::binary) << bad;
  CHECK_THROWS_WITH(read_netcdf_grid(parse_grid_spec(dir.file("vars.cdf"))), Catch::Contains("exceeds the file size"));
}
