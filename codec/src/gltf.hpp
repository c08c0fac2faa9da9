// The glb writer behind encode_mesh (private to codec/).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "lodglobe/mesh.hpp"
#include "lodglobe/mesh_formats.hpp"

namespace lodglobe::detail {

// glTF 2.0 binary of `mesh` as mesh_formats.hpp documents; `draco`: KHR_draco_mesh_compression;
// `no_data`: one flag per vertex for the _NO_DATA attribute, or empty for none.
std::vector<uint8_t> encode_glb(const ScalarMesh& mesh, const MeshFormatOptions& o, bool draco, std::span<const uint8_t> no_data);

// The colour map of the glb's texture: sRGB 0..255. value <= 0 is sea, scaled by vmin (< 0);
// value > 0 is land, scaled by vmax (> 0).
std::array<double, 3> topo_srgb(double value, double vmin, double vmax);

}  // namespace lodglobe::detail
