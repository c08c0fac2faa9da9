// Writing a .lod file from a built hierarchy: the stream encoder with the Draco base mesh, the
// metadata (with the error curve a viewer sees), atomically.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "lodglobe/hierarchy.hpp"
#include "lodglobe/position_grid.hpp"
#include "lodglobe/stream.hpp"

namespace lodglobe {

struct LodWriteOptions {
  StreamEncodeOptions stream;
  int curve_points = 30;  // log-spaced vertex counts of the error curve (0: none)
};

struct LodWriteResult {
  uint64_t bytes = 0;
  uint64_t base_bytes = 0;
  EncodedStream stream;  // the chunks' bytes are released; params, stats and error bounds remain
};

// The grid positions are snapped to before the build (sphere: [-1, 1]^3; plane: the bounding
// square of `positions`), with `bits` per axis.
PositionGrid stream_grid(Domain domain, std::span<const Vec3> positions, int bits);

// `input` is the mesh the hierarchy was built from (for the error curve); `metadata` is completed
// with "format", "version", "stream", "error_curve", "quantization" and "values".
LodWriteResult write_lod(const std::string& path, const Hierarchy& h, const ScalarMesh& input,
                         const PositionGrid& grid, nlohmann::json metadata, const LodWriteOptions& options);

// The Draco base encoder used by write_lod (positions on `grid`, values as INT32).
EncodedBase draco_base_encoder(const ScalarMesh& base, const std::vector<int32_t>& values, const PositionGrid& grid);

}  // namespace lodglobe
