// The one entry point of lodglobe build's --grid: the file's format by its name (GTX has no magic
// number; everything else is netCDF, whose library tells its own formats apart). Apart from the
// readers so that each reader builds alone (the GTX fuzz target has no netCDF).
#include "lodglobe/grid.hpp"

namespace lodglobe {

LatLonGrid read_grid(const GridSpec& spec, const MissingPolicy& policy) {
  return is_gtx_path(spec.path) ? read_gtx_grid(spec, policy) : read_netcdf_grid(spec, policy);
}

}  // namespace lodglobe
