// Where the source grid had no data. A grid with missing cells (sea-surface temperature over land,
// a regional grid's outside) is filled from its valid neighbours before sampling (grid.hpp), because
// the hierarchy needs a value at every vertex; the filled values are an artefact, not data. The
// mask remembers which cells were filled so that a viewer can show them as "no data" instead of as
// made-up values. It travels in the .lod metadata ("mask", codec/FORMAT.md), run-length coded, and
// is evaluated per pixel by the browser (web/src/view/no_data.js, the same rule as valid_at), so the
// missing region keeps the grid's own outline at every level of detail.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lodglobe/grid.hpp"

namespace lodglobe {

struct ValidityMask {
  // Uniform cell centres: row r at latitude lat0 + r * dlat (south to north), column c at longitude
  // lon0 + c * dlon (degrees). A grid with uneven spacing is resampled to its own counts (each
  // uniform cell takes the validity of the nearest grid cell).
  uint32_t rows = 0, cols = 0;
  double lat0 = 0, dlat = 1, lon0 = 0, dlon = 1;
  bool wrap_lon = false;       // the columns cover the full circle
  std::vector<uint8_t> valid;  // rows * cols, row-major: 1 = data, 0 = missing (filled)
  // A planar data set sampled from a lon/lat window of the grid (lodglobe build --planar-random
  // --window): the plane's (x, y) in [0, 1]^2 is (lon0 + x (lon1 - lon0), lat0 + y (lat1 - lat0)).
  struct PlaneWindow {
    double lon0 = -180, lon1 = 180, lat0 = -90, lat1 = 90;
  };
  std::optional<PlaneWindow> plane;

  // Runs longer than this are not stored (the metadata would outweigh the base mesh a client loads
  // first): `from_grid` then returns nothing and the build says so.
  static constexpr size_t kMaxRuns = 200000;
  // At most this many rows or columns: a view samples the mask as one texture, and WebGL
  // implementations guarantee 4096-16384 texels a side (so a finer grid's mask is not stored).
  static constexpr uint32_t kMaxSide = 8192;

  // The mask of a grid's missing cells, and of the outside of a regional grid (values sampled
  // there are the edge's, clamped: no data either). Nothing when the grid covers the sphere with
  // no cell missing, or when it has more than kMaxSide rows or columns or its mask more than
  // kMaxRuns runs.
  static std::optional<ValidityMask> from_grid(const LatLonGrid& grid);
  // Whether the grid has anything to mask: a missing cell, or an outside (it does not cover the
  // sphere). When it has, and from_grid gives nothing, the mask was too large to store.
  static bool needed_for(const LatLonGrid& grid);
  // Whether the grid's cells cover the whole sphere: its columns wrap and its rows reach within a
  // row spacing of both poles (as LatLonGrid::sample decides).
  static bool covers_sphere(const LatLonGrid& grid);
  bool covers_sphere() const;
  // Whether the mask fits a data set on domain d: a plane's has the window, a sphere's has none.
  bool applies_to(Domain d) const { return (d == Domain::plane) == plane.has_value(); }

  size_t missing_cells() const;
  // Alternating run lengths over `valid` in row-major order, starting with a run of valid cells
  // (0 when the first cell is missing).
  std::vector<uint64_t> runs() const;

  // The metadata object: {rows, cols, lat0, dlat, lon0, dlon, wrap_lon, missing_cells, runs}.
  nlohmann::json to_json() const;
  // Parses and checks that object; throws InputError naming the field ("mask.runs: ...").
  static ValidityMask from_json(const nlohmann::json& j);

  // Whether (lat, lon) in degrees shows data: the validity (1 or 0) interpolated bilinearly between
  // cell centres is at least 1/2. Beyond the outermost rows it is clamped when they reach within a
  // row spacing of the pole (a global grid, as LatLonGrid::sample treats them) and missing farther
  // than half a cell out otherwise; likewise in longitude for a grid that does not wrap.
  bool valid_at(double lat_deg, double lon_deg) const;
  // The interpolated validity itself (0..1; 0 outside a regional grid).
  double coverage(double lat_deg, double lon_deg) const;
  // valid_at for a point of the data set's mesh: latitude and longitude of the ray through p on the
  // sphere, or of the plane's (x, y) through `plane`.
  bool valid_at_point(const Vec3& p) const;
};

// Per vertex of `mesh`: 1 where it lies where the source had no data (not valid_at_point); empty
// when the mask does not apply to the mesh's domain. What the JSON and PLY outputs flag.
std::vector<uint8_t> no_data_flags(const ScalarMesh& mesh, const ValidityMask& mask);

// Per vertex of `mesh` (the input of a build): 1 where it has data by valid_at_point, or where a
// vertex it shares a triangle with does (its triangles cover data up to the coast); for
// BuildOptions::has_data.
std::vector<uint8_t> vertex_has_data(const ScalarMesh& mesh, const ValidityMask& mask);

}  // namespace lodglobe
