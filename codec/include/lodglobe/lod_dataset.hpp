// A .lod file opened for use: the container plus the decoded base mesh, and the mesh at any vertex
// count made with the refiner. This is what `lodglobe extract`, `lodglobe serve` and the tests use.
// (Needs Draco for the base mesh, so it lives in lodglobe_codec, not in the WebAssembly core.)
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "lodglobe/lod_file.hpp"
#include "lodglobe/mesh.hpp"
#include "lodglobe/stream.hpp"
#include "lodglobe/validity_mask.hpp"

namespace lodglobe {

class LodDataset {
 public:
  // Opens and validates the container and decodes the base mesh; throws InputError.
  static LodDataset open(const std::string& path);
  explicit LodDataset(LodFile file);

  const LodFile& file() const { return file_; }
  const nlohmann::json& metadata() const { return file_.metadata(); }
  uint64_t n() const { return file_.n(); }
  uint64_t m() const { return file_.m(); }
  // The metadata's "stream" object, parsed once at open.
  const StreamParams& params() const { return params_; }
  // Where the source grid had no data (its cells were filled for the hierarchy), when it had any;
  // parsed and checked at open.
  const std::optional<ValidityMask>& mask() const { return mask_; }

  // The base mesh as decoded (vertex i is stream vertex i; values are the coarse coefficients).
  const ScalarMesh& base() const { return base_; }
  // The base values as stored: integers, value = integer * stream value_step.
  const std::vector<int32_t>& base_integers() const { return base_ints_; }

  // The approximation with `vertices` vertices (m <= vertices <= n; InputError otherwise): the base
  // refined by the first (vertices - m) records. Vertex i of the result is stream vertex i (the
  // base in Draco's decoded order, then the records' vertices in stream order). Throws InputError
  // naming the chunk and record when the stream is corrupt.
  // `two_threads`: decode with StreamDecoder::set_pipelined (the same values, sooner on an idle
  // machine).
  ScalarMesh mesh_at(uint64_t vertices, bool two_threads = false) const;
  // The same vertex set and triangles with the final (full-resolution) values at the vertices:
  // plain sub-sampling, for comparison.
  ScalarMesh subsample_at(uint64_t vertices, bool two_threads = false) const;
  // The smallest vertex count whose relative L2 error (from the metadata's error curve) is <= e;
  // n when no point of the curve meets it.
  uint64_t vertices_for_error(double relative_l2) const;

  // A decoder holding the base mesh, ready for chunk 0 (to stream or refine step by step).
  StreamDecoder decoder() const;

 private:
  LodFile file_;
  StreamParams params_;
  std::optional<ValidityMask> mask_;
  ScalarMesh base_;
  std::vector<int32_t> base_ints_;
};

}  // namespace lodglobe
