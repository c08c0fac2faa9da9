// Internal to the grid readers (grid.cpp defines these; grid_netcdf.cpp, grid_gtx.cpp and the
// no-data mask, validity_mask.cpp, use them):
// one layout for every source, so that LatLonGrid's sampling and the no-data mask see one kind of
// grid whatever the file format.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "lodglobe/grid.hpp"

namespace lodglobe::grid_detail {

// The most cells a reader takes: beyond, the float grid alone would pass 8 GB; such data should be
// coarsened first.
constexpr size_t kMaxCells = size_t{1} << 31;

std::string fmt(double v);  // %.10g, for messages
double mod360(double a);    // in [0, 360)
// The index of the value of `axis` (ascending, not empty) nearest to x; the lower one on a tie.
size_t nearest_index(const std::vector<double>& axis, double x);

// The source order that makes v ascending (v may be descending); throws InputError naming `where`
// when the values are not strictly monotonic.
std::vector<size_t> ascending_order(const std::vector<double>& v, const std::string& where);

struct LonLayout {
  std::vector<double> lon;  // normalised values
  std::vector<size_t> src;  // source column of each output column
  bool global = false;
};
// Longitudes in [0, 360) ascending: a global set rotated to start at its smallest, a regional one
// kept contiguous; a last column repeating the first a full turn later is dropped.
LonLayout arrange_lon(const std::vector<double>& raw, const std::string& where);

// Fills NaN cells from their valid neighbours, ring by ring; returns how many were filled.
size_t fill_missing(std::vector<float>& d, size_t rows, size_t cols, bool wrap);

// The end of every reader, once g.lat, g.lon, g.global_lon and g.data (NaN where missing) are set:
// the missing-cell policy (all missing, or more than policy allows: InputError naming `where`, with
// `all_missing_hint` appended in the first case), g.missing, the fill and the statistics.
void finish_grid(LatLonGrid& g, size_t missing, const MissingPolicy& policy, const std::string& where,
                 const std::string& all_missing_hint);

}  // namespace lodglobe::grid_detail
