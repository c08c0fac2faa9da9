#include "lodglobe/lod_dataset.hpp"

#include <algorithm>

#include "lodglobe/draco_io.hpp"
#include "lodglobe/stream.hpp"

namespace lodglobe {

LodDataset LodDataset::open(const std::string& path) { return LodDataset(LodFile::open(path)); }

LodDataset::LodDataset(LodFile file)
    : file_(std::move(file)), params_(StreamParams::from_json(file_.metadata().at("stream"))) {
  const StreamParams& params = params_;
  if (file_.metadata().contains("mask")) {
    try {
      mask_ = ValidityMask::from_json(file_.metadata()["mask"]);
    } catch (const InputError& e) {
      throw InputError(file_.name() + ": " + e.what());
    }
    // A planar set's mask says how its plane maps to the grid; a sphere's needs no such window.
    if (!mask_->applies_to(params.domain))
      throw InputError(file_.name() + (params.domain == Domain::plane ? ": the no-data mask of a planar data set has no \"plane\" window"
                                                                      : ": the no-data mask of a sphere data set has a \"plane\" window"));
  }
  const DracoDecoded d = decode_draco(file_.base_bytes(), file_.name() + ": base mesh");
  if (d.mesh.vertex_count() != params.m || d.int_values.size() != params.m)
    throw InputError(file_.name() + ": the base mesh has " + std::to_string(d.mesh.vertex_count()) +
                     " vertices with integer values, the metadata says m = " + std::to_string(params.m));
  base_ = d.mesh;
  base_.domain = params.domain;
  base_.values.resize(params.m);
  for (size_t i = 0; i < params.m; ++i) base_.values[i] = double(d.int_values[i]) * params.value_step;
  base_ints_ = d.int_values;
  if (file_.metadata().contains("radius") && file_.metadata()["radius"].is_number())
    base_.radius = file_.metadata()["radius"].get<double>();
  // Decode the base once into a decoder now, so that a file whose base does not fit the stream is
  // refused at open time rather than at the first request.
  StreamDecoder probe(params);
  probe.set_base(base_.positions, base_ints_, base_.triangles);
}

StreamDecoder LodDataset::decoder() const {
  StreamDecoder dec(params_);
  dec.set_base(base_.positions, base_ints_, base_.triangles);
  return dec;
}

ScalarMesh LodDataset::mesh_at(uint64_t vertices, bool two_threads) const {
  if (vertices < m() || vertices > n())
    throw InputError("vertex count " + std::to_string(vertices) + " is out of range for " + file_.name() +
                     ": valid is " + std::to_string(m()) + " (base) to " + std::to_string(n()) + " (full)");
  StreamDecoder dec = decoder();
  dec.set_pipelined(two_threads);
  dec.refine_to(vertices, [&](size_t i) { return file_.chunk_bytes(i); });
  ScalarMesh out = dec.mesh();
  out.radius = base_.radius;
  return out;
}

ScalarMesh LodDataset::subsample_at(uint64_t vertices, bool two_threads) const {
  if (vertices < m() || vertices > n()) return mesh_at(vertices);  // the same range error
  // One pass: the mesh at N on the way, then on to n for the final values of its vertices
  // (vertex i is stream vertex i in both).
  StreamDecoder dec = decoder();
  dec.set_pipelined(two_threads);
  auto chunk = [&](size_t i) { return file_.chunk_bytes(i); };
  dec.refine_to(vertices, chunk);
  ScalarMesh out = dec.mesh();
  out.radius = base_.radius;
  dec.refine_to(n(), chunk);
  for (size_t i = 0; i < out.vertex_count(); ++i) out.values[i] = dec.refiner().value(uint32_t(i));
  return out;
}

uint64_t LodDataset::vertices_for_error(double relative_l2) const {
  const auto& md = file_.metadata();
  uint64_t best = n();
  if (md.contains("error_curve") && md["error_curve"].is_array())
    for (const auto& p : md["error_curve"]) {
      if (!p.is_object() || !p.contains("vertices") || !p.contains("relative_l2") || !p["vertices"].is_number_unsigned() ||
          !p["relative_l2"].is_number())
        continue;
      const uint64_t v = p["vertices"].get<uint64_t>();
      if (p["relative_l2"].get<double>() <= relative_l2 && v < best && v >= m()) best = v;
    }
  return best;
}

}  // namespace lodglobe
