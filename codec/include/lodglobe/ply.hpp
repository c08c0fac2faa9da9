// PLY mesh files with one scalar per vertex: a self-contained reader (ascii, binary little- and
// big-endian) and writer.
#pragma once
#include <optional>
#include <cstdint>
#include <string>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

struct PlyReadOptions {
  std::string property = "value";  // the vertex scalar property to read (any PLY scalar type)
  std::optional<Domain> domain;    // unset: detect; sphere: project radially; plane: drop z
  std::string keep_property;       // optional vertex property; non-zero marks a locked feature vertex
};

// Reads a triangle mesh with a per-vertex scalar. Requirements: a 'vertex' element with scalar x, y, z
// and the chosen property; a 'face' element with a list 'vertex_indices' (or 'vertex_index') of exactly
// 3 in-range, distinct indices per face (polygons are refused, not fan-triangulated, because a fan
// silently folds a non-convex polygon); other elements and properties are skipped.
// Domain detection when options.domain is unset: plane when every z is equal (z is then set to 0),
// else sphere when every |p| is within 1e-3 of the mean |p| (positions are normalised and radius is
// that mean, or the 'comment lodglobe ... radius R' written by write_ply when it agrees), else an
// InputError. Faces must be consistently oriented: an all-clockwise mesh is flipped, a mixed or
// zero-area one is refused. Throws InputError with the file, element, index and byte offset or line.
ScalarMesh read_ply(const std::string& path, const PlyReadOptions& options = {});

struct PlyWriteOptions {
  bool binary = true;              // binary_little_endian; false: ascii
  std::string property = "value";  // name of the scalar property
  bool double_precision = false;   // float (viewer-friendly) or double for x, y, z and the scalar
  std::string keep_property = "keep";  // written as uchar when mesh.keep is not empty
  // When not empty (one per vertex): written as the uchar property no_data_property, 1 where the
  // vertex lies where the source grid had no data (ValidityMask; its value was filled in).
  std::vector<uint8_t> no_data;
  std::string no_data_property = "no_data";
};

// Writes vertices (x, y, z, the scalar, optionally the keep mask) and faces as
// 'list uchar uint vertex_indices'. Sphere positions are written in physical units (unit vector times
// radius) and the radius is recorded in a 'comment lodglobe domain sphere radius R' header line, so
// viewers show a globe and read_ply restores the radius exactly. Throws InputError when the file cannot
// be written or a value does not fit the chosen precision, std::invalid_argument for an inconsistent mesh.
void write_ply(const std::string& path, const ScalarMesh& mesh, const PlyWriteOptions& options);
void write_ply(const std::string& path, const ScalarMesh& mesh, bool binary = true, const std::string& property = "value");
// The same bytes as write_ply writes, in memory (for responses and other containers). Throws as
// write_ply does, except that there is no file to fail on.
std::vector<uint8_t> write_ply_bytes(const ScalarMesh& mesh, const PlyWriteOptions& options = {});

}  // namespace lodglobe
