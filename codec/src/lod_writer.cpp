#include "lodglobe/lod_writer.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <future>
#include <limits>

#include "lodglobe/draco_io.hpp"
#include "lodglobe/error_metric.hpp"
#include "lodglobe/lod_file.hpp"
#include "lodglobe/validity_mask.hpp"

namespace lodglobe {

namespace {
// Draco dequantizes in float: q * delta (a float in [0, range]) and then + origin. Neighbouring
// grid points stay distinct, and re-quantize to themselves, only while the grid step is at least
// twice the float spacing of both; past that the base encoder would move vertices off the grid.
bool float_can_hold(const PositionGrid& g) {
  const double step = double(g.range) / double(g.max_q());
  auto ulp = [](float x) {
    x = std::abs(x);
    return double(std::nextafter(x, std::numeric_limits<float>::infinity())) - double(x);
  };
  for (int c = 0; c < 3; ++c) {
    const float far = std::max(std::abs(g.origin[c]), std::abs(g.origin[c] + g.range));
    if (2 * ulp(g.range) > step || 2 * ulp(far) > step) return false;
  }
  return true;
}
}  // namespace

PositionGrid stream_grid(Domain domain, std::span<const Vec3> positions, int bits) {
  if (bits < 8 || bits > 24) throw InputError("--position-bits must be in 8..24 (got " + std::to_string(bits) + ")");
  const PositionGrid g = domain == Domain::sphere ? PositionGrid::for_sphere(bits) : PositionGrid::for_positions(positions, bits);
  if (float_can_hold(g)) return g;
  // The same origin and range hold fewer bits: the largest that works, if any, for the message.
  PositionGrid fewer = g;
  while (fewer.bits > 8 && !float_can_hold(fewer)) --fewer.bits;
  throw InputError("--position-bits " + std::to_string(bits) + " is finer than the float positions Draco decodes can hold for this mesh" +
                   (float_can_hold(fewer) ? " (at most " + std::to_string(fewer.bits) + " here)"
                                          : std::string(" (its coordinates are too far from 0 for their extent: translate it)")));
}

EncodedBase draco_base_encoder(const ScalarMesh& base, const std::vector<int32_t>& values, const PositionGrid& grid) {
  DracoEncodeOptions o;
  o.position_bits = grid.bits;
  o.position_origin = grid.origin;
  o.position_range = grid.range;
  o.value_name = "value";
  EncodedBase out;
  out.bytes = encode_draco(base, o, &values, &out.decoded_order);
  const DracoDecoded d = decode_draco(out.bytes, "base mesh");
  out.positions = d.mesh.positions;
  out.triangles = d.mesh.triangles;
  return out;
}

LodWriteResult write_lod(const std::string& path, const Hierarchy& h, const ScalarMesh& input,
                         const PositionGrid& grid, nlohmann::json metadata, const LodWriteOptions& options) {
  StreamEncodeOptions so = options.stream;
  // The error curve: relative L2 error of what the decoder holds, at log-spaced vertex counts.
  std::vector<std::pair<uint64_t, double>> curve;
  std::unique_ptr<L2ErrorMeter> meter;
  std::deque<std::future<std::pair<uint64_t, double>>> pending;  // measurements in flight, oldest first
  if (options.curve_points > 1 && h.n() > h.m()) {
    // The degree-2 rule on the split pieces: 12 quadrature points per input triangle instead of 48,
    // with the same pieces (where the error left is) as bench_rd's meter (error_metric.hpp); the
    // curve took two thirds of writing a level-8 file.
    ErrorOptions eo{.subdivision = 1, .rule = ErrorOptions::Rule::degree2};
    // Over the region with data when the grid had missing cells: the values filled in there are
    // not data, and a viewer greys them out (ValidityMask).
    if (metadata.contains("mask")) {
      auto mask = std::make_shared<const ValidityMask>(ValidityMask::from_json(metadata["mask"]));
      eo.has_data = [mask](const Vec3& p) { return mask->valid_at_point(p); };
    }
    meter = std::make_unique<L2ErrorMeter>(input, eo);
    const double a = std::log(double(h.m())), b = std::log(double(h.n()));
    for (int i = 0; i < options.curve_points; ++i) {
      const uint64_t c = uint64_t(std::llround(std::exp(a + (b - a) * i / (options.curve_points - 1))));
      if (so.checkpoints.empty() || so.checkpoints.back() < c) so.checkpoints.push_back(std::clamp<uint64_t>(c, h.m(), h.n() - 1));
    }
    std::sort(so.checkpoints.begin(), so.checkpoints.end());
    so.checkpoints.erase(std::unique(so.checkpoints.begin(), so.checkpoints.end()), so.checkpoints.end());
    // Each point integrates over the whole input (the costliest part of writing at level 8), so it
    // runs on threads of its own while the encoder goes on. Two in flight: the log-spaced points
    // come close together early, where the encoder, fast on the coarse mesh, waited for each.
    constexpr size_t kInFlight = 2;
    so.on_checkpoint = [&](uint64_t vertices, const Refiner& dec) {
      if (pending.size() >= kInFlight) {
        curve.push_back(pending.front().get());
        pending.pop_front();
      }
      pending.push_back(std::async(std::launch::async, [&meter, vertices, mesh = dec.mesh()] {
        return std::pair<uint64_t, double>(vertices, meter->relative_error(mesh));
      }));
      if (options.stream.on_checkpoint) options.stream.on_checkpoint(vertices, dec);
    };
    so.on_final = [&](const Refiner& dec) {
      for (; !pending.empty(); pending.pop_front()) curve.push_back(pending.front().get());
      curve.emplace_back(h.n(), meter->relative_error(dec.mesh()));
      if (options.stream.on_final) options.stream.on_final(dec);
    };
  }
  LodWriteResult res;
  res.stream = encode_stream(h, grid, so, [&](const ScalarMesh& base, const std::vector<int32_t>& v) {
    return draco_base_encoder(base, v, grid);
  });
  const EncodedStream& s = res.stream;

  double lo = 0, hi = 0, sum = 0, sum2 = 0;
  if (!h.original_values.empty()) {
    lo = hi = h.original_values[0];
    for (double v : h.original_values) {
      lo = std::min(lo, v), hi = std::max(hi, v);
      sum += v, sum2 += v * v;
    }
  }
  const double count = double(std::max<size_t>(1, h.original_values.size()));
  const double mean = sum / count;
  metadata["format"] = "lodglobe";
  metadata["version"] = kLodFormatVersion;
  metadata["n"] = h.n();
  metadata["m"] = h.m();
  metadata["stream"] = s.params.to_json();
  metadata["quantization"] = {{"position_bits", grid.bits},
                              {"position_step", double(grid.delta())},
                              {"value_step", s.params.value_step},
                              {"lossless", options.stream.max_error < 0},
                              {"max_error", options.stream.max_error < 0 ? (s.params.integer_values ? 0.0 : s.params.final_step / 2)
                                                                        : options.stream.max_error},
                              {"measured_max_error", s.max_final_error}};
  metadata["values"] = {{"min", lo}, {"max", hi}, {"mean", mean},
                        {"std", std::sqrt(std::max(0.0, sum2 / count - mean * mean))}};
  nlohmann::json jc = nlohmann::json::array();
  for (auto& [v, e] : curve) {
    jc.push_back({{"vertices", v}, {"relative_l2", e}});
  }
  metadata["error_curve"] = jc;
  metadata["stream_stats"] = {{"records", h.removal_count()},
                              {"connectivity_bits", s.stats.connectivity_bits},
                              {"position_bits", s.stats.position_bits},
                              {"detail_bits", s.stats.detail_bits},
                              {"correction_bits", s.stats.correction_bits},
                              {"drift_corrections", s.stats.drift_corrections},
                              {"final_bytes", s.stats.final_bytes},
                              {"final_nonzero", s.stats.final_nonzero},
                              {"max_error_before_final", s.max_error_before_final}};
  const std::vector<uint8_t> bytes = assemble_lod(metadata, s.base.bytes, s.chunks);
  write_file_atomically(path, bytes);
  res.bytes = bytes.size();
  res.base_bytes = s.base.bytes.size();
  res.stream.chunks.clear();
  res.stream.chunks.shrink_to_fit();
  return res;
}

}  // namespace lodglobe
