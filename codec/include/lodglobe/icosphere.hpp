// The subdivided icosahedron: the sphere mesh that netCDF grids are sampled onto.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

inline constexpr int kMaxIcosphereLevel = 11;  // 41,943,042 vertices; beyond that uint32 ids and RAM run out
inline constexpr double kEarthRadius = 6371000.0;  // mean Earth radius in metres (IUGG)

// 10 * 4^level + 2; throws InputError for a level outside 0..kMaxIcosphereLevel.
size_t icosphere_vertex_count(int level);

// The icosahedron split 4-to-1 `level` times with each new midpoint pushed onto the unit sphere.
// Vertex order is deterministic: the 12 icosahedron vertices, then the midpoints of each level in the
// order they are first met (faces in order, edges ab, bc, ca). Triangles are counter-clockwise seen
// from outside. values are all 0 and radius is kEarthRadius. Throws InputError unless 0 <= level <= 11.
ScalarMesh make_icosphere(int level);

// The same vertices (same order, same positions) and, for each, its neighbours in ascending order
// (5 or 6; an unused sixth slot holds UINT32_MAX), without the triangles: what the stream decoder's
// lattice needs. The last split's children are never stored, only their edges are collected —
// at level 8 that spares 1.3 M triangles (16 MB) and a third of the time, in the browser at the
// first chunk of every stream.
struct IcosphereGraph {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 6>> neighbours;
};
IcosphereGraph make_icosphere_graph(int level);

}  // namespace lodglobe
