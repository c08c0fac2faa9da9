// Structural validation of a ScalarMesh: used by tests after every removal, by readers of meshes
// and by the refiner's callers to reject corrupt input with a precise message.
#pragma once
#include <string>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

// Empty when valid; otherwise what is wrong and where. Checks: indices in range, no repeated corner,
// every edge used at most once per direction and by at most two triangles (manifold, consistently
// oriented), every vertex's triangles form one fan, every triangle positively oriented (exact
// predicates: no fold-over, no degenerate triangle), finite values, and the Euler characteristic
// (2 for a closed sphere; 1 for a planar disk). Unreferenced vertices are allowed only when
// `allow_unused` is set.
std::string validate_mesh(const ScalarMesh& mesh, bool allow_unused = false);

}  // namespace lodglobe
