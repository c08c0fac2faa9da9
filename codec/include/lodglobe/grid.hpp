// Regular latitude/longitude grids read from netCDF (CF conventions) or GTX (geoid models), and their
// sampling onto meshes.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

// "FILE[:VAR[:I[,J...]]]": the file, the variable (empty = the only candidate) and the indices of the
// variable's non-lat/lon dimensions in their order in the file (missing ones default to 0).
struct GridSpec {
  std::string path;
  std::string variable;
  std::vector<long> index;
};

// Splits a spec string. A ':' inside the file name is kept when that longer prefix names an existing
// file. Throws InputError for an empty path or a malformed index list.
GridSpec parse_grid_spec(const std::string& spec);

struct MissingPolicy {
  double max_missing_fraction = 0.5;  // refuse a slice whose missing cells exceed this fraction
};

struct LatLonGrid {
  std::string path, variable, units, long_name;
  std::vector<double> lat;  // ascending, within [-90, 90]
  std::vector<double> lon;  // ascending, lon[0] in [0, 360), span < 360
  std::vector<float> data;  // row-major [lat][lon], never NaN
  bool global_lon = false;  // the columns cover the full circle: longitude wraps
  size_t filled_missing = 0;  // cells that were missing and were filled from their neighbours
  std::vector<uint8_t> missing;  // rows x cols like data, 1 where a cell was missing (filled); empty when none was
  double min_value = 0.0, max_value = 0.0;
  // Values used at the poles: the mean of the row nearest to each pole (NaN = compute on demand).
  double south_pole_value = std::numeric_limits<double>::quiet_NaN();
  double north_pole_value = std::numeric_limits<double>::quiet_NaN();

  size_t rows() const { return lat.size(); }
  size_t cols() const { return lon.size(); }
  float at(size_t row, size_t col) const { return data[row * lon.size() + col]; }

  // Recomputes min/max and the pole values from data (call after filling a grid by hand).
  void update_stats();

  // Bilinear interpolation at a geographic position (degrees). Longitude wraps when global_lon and is
  // clamped to the nearest edge otherwise. Latitude is bilinear between rows; between the outermost row
  // and the pole it is interpolated toward the pole value when that row is within one row spacing of
  // the pole (a global grid), and clamped to the outermost row otherwise (a regional grid). A row lying
  // on a pole counts as its mean everywhere, so the field is continuous at the pole.
  double sample(double lat_deg, double lon_deg) const;
  // The value of the nearest grid point (no interpolation: integer data stay integers).
  double sample_nearest(double lat_deg, double lon_deg) const;
};

// Reads one 2-D slice of a netCDF variable as a LatLonGrid: orientation normalised (lat ascending, lon
// ascending from [0, 360), a duplicated wrap column dropped), scale_factor/add_offset applied, and
// missing cells (_FillValue, missing_value, valid_min/valid_max/valid_range, NaN) filled from their
// neighbours unless their fraction exceeds policy.max_missing_fraction. Throws InputError for any
// problem with the file, the variable or the indices.
LatLonGrid read_netcdf_grid(const GridSpec& spec, const MissingPolicy& policy = {});

// Reads a GTX grid (NOAA VDatum's big-endian binary grid; PROJ's geoid models, e.g. proj-data's
// /usr/share/proj/egm96_15.gtx; layout in grid_gtx.cpp) into the same layout: variable "height",
// units "m"; -88.8888 (GTX's no-data value) is missing, handled as in read_netcdf_grid. The spec
// must name the file alone (a GTX grid has one field). Throws InputError for a header that does not
// describe the file (checked before anything is allocated), a truncated file or too many cells.
LatLonGrid read_gtx_grid(const GridSpec& spec, const MissingPolicy& policy = {});
// Whether a grid file is read as GTX: its name ends in .gtx (any case; the format has no magic).
bool is_gtx_path(const std::string& path);
// read_gtx_grid for a .gtx file, read_netcdf_grid for anything else.
LatLonGrid read_grid(const GridSpec& spec, const MissingPolicy& policy = {});

// Latitude and longitude in degrees of the ray through p (any length): atan2 of z against the
// equatorial radius equals asin(z / |p|) and tolerates rounding.
struct LatLon {
  double lat, lon;
};
inline LatLon lat_lon_degrees(const Vec3& p) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  return {std::atan2(p[2], std::hypot(p[0], p[1])) * kDeg, std::atan2(p[1], p[0]) * kDeg};
}

// Samples the grid at unit vectors: lat = asin(z), lon = atan2(y, x).
std::vector<double> sample_grid(const LatLonGrid& grid, const std::vector<Vec3>& unit_positions, bool nearest = false);

// The variables of a file that could be grids: non-coordinate variables with two or more dimensions,
// in file order. Throws InputError when the file cannot be opened.
std::vector<std::string> list_variables(const std::string& path);

}  // namespace lodglobe
