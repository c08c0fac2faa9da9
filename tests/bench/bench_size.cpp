// bench_size: how big the progressive stream is, and how fast it decodes. For ETOPO5 on sphere level
// 8 (655,362 vertices) and on the paper's planar set (25,000 random points), K = 2, coastline kept
// (tiered), final values within 0.5 m (--max-error 0.5); positions on the grid `lodglobe build`
// uses by default (20 bits on the icosphere, whose records name lattice points; 16 on the plane),
// removals among near-equal costs in spatial order (--order-bins 1, lodglobe build's default); and
// the same in exact cost order, and the sphere on the 16-bit grid in exact order (both the
// defaults before this release), and with the exact-L2 cost (lazy refresh, the demo's), for
// comparison:
//   - bits per record split into connectivity / position / detail, the final corrections, the base;
//   - side by side in the same run: Draco single-rate encoding of the full-resolution mesh with the
//     value attribute (value error <= 0.5 m) and 16-bit positions, the precision the issue names, at
//     Draco's best compression (speed 0) and its default (speed 3), and Draco at speed 3 with the
//     stream's own position bits (equal precision when those are finer); the raw float32 mesh; zstd -19 of the
//     quantized values alone (integers of 1 m: error <= 0.5 m);
//   - the error a viewer sees against the bytes received while streaming (CSV);
//   - the native decoder's speed (records/s) decoding the whole stream.
//   bench_size [OUT_DIR] [--level 8] [--planar-n 25000] [--grid FILE:VAR]
#include <zstd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "lodglobe/draco_io.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/lod_dataset.hpp"
#include "lodglobe/lod_writer.hpp"
#include "lodglobe/planar.hpp"

using namespace lodglobe;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Row {
  std::string name;
  size_t n = 0, m = 0;
  uint64_t stream_bytes = 0, base_bytes = 0, final_bytes = 0;
  double conn_bits = 0, pos_bits = 0, detail_bits = 0, corr_bits = 0;  // per record
  uint64_t draco0 = 0, draco3 = 0, draco3_same = 0, raw = 0, zstd_values = 0;  // Draco at 16 bits; at the stream's bits
  int bits = 16;
  double decode_rate = 0, decode_rate_two = 0, max_error = 0;
};

// One hierarchy, encoded once per variant: lattice_level >= 0 names positions by lattice rank
// (the default for icosphere data), -1 codes seed faces and position residuals.
struct Variant {
  std::string suffix;
  int lattice_level;
};

// The single-rate references for one input mesh, computed once however many hierarchies are built
// from it: Draco with 16-bit positions at speeds 0 and 3, the raw float32 mesh, zstd -19 of the
// values as 1 m integers; and Draco at speed 3 with other position bits, on first use.
class References {
 public:
  explicit References(const ScalarMesh& input) : input_(input) {
    double lo = input.values[0], hi = lo;
    for (double v : input.values) lo = std::min(lo, v), hi = std::max(hi, v);
    while ((hi - lo) / double((1u << value_bits_) - 1) > 1.0) ++value_bits_;  // step <= 1: error <= 0.5
    const auto bytes = encode(16, 0);
    draco0 = bytes.size();
    const DracoDecoded back = decode_draco(bytes, "draco");
    double worst = 0;
    std::vector<double> sorted_in = input.values, sorted_out = back.mesh.values;
    std::sort(sorted_in.begin(), sorted_in.end());
    std::sort(sorted_out.begin(), sorted_out.end());
    for (size_t i = 0; i < sorted_in.size(); ++i) worst = std::max(worst, std::abs(sorted_in[i] - sorted_out[i]));
    std::printf("  Draco: value attribute %d bits (step %.3f), sorted-value max difference %.3f\n", value_bits_,
                (hi - lo) / double((1u << value_bits_) - 1), worst);
    draco3 = draco3_at(16);
    raw = input.vertex_count() * 16 + input.triangle_count() * 12;
    std::vector<int32_t> q(input.values.size());
    for (size_t i = 0; i < q.size(); ++i) q[i] = int32_t(std::llround(input.values[i]));
    std::vector<char> buf(ZSTD_compressBound(q.size() * 4));
    zstd_values = ZSTD_compress(buf.data(), buf.size(), q.data(), q.size() * 4, 19);
  }

  uint64_t draco3_at(int position_bits) {
    auto [it, fresh] = at_bits_.try_emplace(position_bits, 0);
    if (fresh) it->second = encode(position_bits, 3).size();
    return it->second;
  }

  uint64_t draco0 = 0, draco3 = 0, raw = 0, zstd_values = 0;

 private:
  // Draco quantizes the original positions itself.
  std::vector<uint8_t> encode(int position_bits, int speed) const {
    DracoEncodeOptions d;
    d.position_bits = position_bits;
    d.value_bits = value_bits_;
    d.speed = speed;
    return encode_draco(input_, d);
  }
  const ScalarMesh& input_;
  int value_bits_ = 1;
  std::map<int, uint64_t> at_bits_;
};

void run(const std::string& base_name, ScalarMesh mesh, References& ref, const std::string& out_dir, std::vector<Row>& rows,
         size_t base, const std::vector<Variant>& variants, int position_bits, int order_bins,
         CostKind cost = CostKind::paper, int k = 2) {
  std::printf("\n== %s: %zu vertices, %zu triangles, %d-bit positions, K = %d, %s, cost %s\n", base_name.c_str(),
              mesh.vertex_count(), mesh.triangle_count(), position_bits, k,
              order_bins ? ("order bins " + std::to_string(order_bins)).c_str() : "exact cost order",
              cost == CostKind::paper ? "paper" : (std::string(to_string(cost)) + " (lazy refresh)").c_str());
  std::fflush(stdout);
  const PositionGrid grid = stream_grid(mesh.domain, mesh.positions, position_bits);
  snap_positions(mesh.positions, grid);
  BuildOptions o;
  o.k = k;
  o.keep_isovalues = {0};
  o.lock_mode = LockMode::tiered;
  o.base_vertices = base;
  o.order_bins = order_bins;
  o.cost = cost;
  o.refresh = CostRefresh::lazy;  // for the full-analysis costs; the paper's is always eager
  auto t0 = std::chrono::steady_clock::now();
  const Hierarchy h = build_hierarchy(mesh, o);
  std::printf("  built in %.1f s: n = %zu, m = %zu\n", seconds_since(t0), h.n(), h.m());
  for (const Variant& variant : variants) {
    const std::string name = base_name + variant.suffix;
    const std::string path = out_dir + "/bench_size_" + name + ".lod";
    LodWriteOptions wo;
    wo.stream.max_error = 0.5;
    wo.stream.lattice_level = variant.lattice_level;
    wo.curve_points = 30;
    t0 = std::chrono::steady_clock::now();
    const LodWriteResult w = write_lod(path, h, mesh, grid, {{"name", name}}, wo);
    std::printf("  %s: encoded in %.1f s (with the 30-point error curve)\n", name.c_str(), seconds_since(t0));
    if (variant.lattice_level >= 0) {
      const auto& st = w.stream.stats;
      const double R0 = double(h.removal_count());
      std::printf("  lattice records: PI predicted %.2f %%, seed = located face %.2f %%, seed coded %.2f %%\n",
                  100.0 * double(st.pi_predicted) / R0, 100.0 * double(st.pi_seed_located) / R0,
                  100.0 * double(st.pi_seed_coded) / R0);
    }

    Row r;
    r.name = name;
    r.bits = position_bits;
    r.n = h.n();
    r.m = h.m();
    r.stream_bytes = w.bytes;
    r.base_bytes = w.base_bytes;
    r.final_bytes = w.stream.stats.final_bytes;
    const double R = double(h.removal_count());
    r.conn_bits = w.stream.stats.connectivity_bits / R;
    r.pos_bits = w.stream.stats.position_bits / R;
    r.detail_bits = w.stream.stats.detail_bits / R;
    r.corr_bits = w.stream.stats.correction_bits / R;
    r.max_error = w.stream.max_final_error;

    r.draco0 = ref.draco0;
    r.draco3 = ref.draco3;
    r.draco3_same = ref.draco3_at(position_bits);
    r.raw = ref.raw;
    r.zstd_values = ref.zstd_values;

    // Native decoding speed over the whole stream, on one thread and on two
    // (StreamDecoder::set_pipelined; bench_decode alternates the two).
    const LodDataset ds = LodDataset::open(path);
    const bench::DecodeRun one = bench::decode_whole_stream(ds, false);
    const bench::DecodeRun two = bench::decode_whole_stream(ds, true);
    r.decode_rate = R / one.seconds;
    r.decode_rate_two = R / two.seconds;
    if (two.values != one.values) throw std::runtime_error("bench_size: two threads decoded other values");

    // Error against bytes received: header, metadata, index and base first, then chunk by chunk.
    std::ofstream csv(out_dir + "/bench_size_" + name + "_curve.csv");
    csv << "vertices,bytes_received,relative_l2\n";
    const auto& f = ds.file();
    for (const auto& p : ds.metadata()["error_curve"]) {
      const uint64_t v = p["vertices"].get<uint64_t>();
      uint64_t bytes = f.chunk(0).offset;  // everything before the first chunk
      const uint64_t records = v - ds.m();
      for (size_t c = 0; c + 1 < f.chunk_count(); ++c) {
        const auto& ci = f.chunk(c);
        if (records >= uint64_t(ci.first_record) + ci.record_count) bytes += ci.size;
        else if (records > ci.first_record) bytes += ci.size;  // the chunk that holds record v - m - 1 is needed whole
      }
      if (v == ds.n()) bytes = f.bytes().size();
      csv << v << "," << bytes << "," << p["relative_l2"].get<double>() << "\n";
    }
    std::printf("  decode: %zu records in %.2f s = %.0f records/s (native, one core); on two threads %.2f s = %.0f records/s\n",
                h.removal_count(), one.seconds, r.decode_rate, two.seconds, r.decode_rate_two);
    rows.push_back(r);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "build/bench", grid_spec = "/usr/share/ferret-vis/data/etopo5.cdf:ROSE";
  int level = 8;
  long planar = 25000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--level" && i + 1 < argc) level = std::atoi(argv[++i]);
    else if (a == "--planar-n" && i + 1 < argc) planar = std::atol(argv[++i]);
    else if (a == "--grid" && i + 1 < argc) grid_spec = argv[++i];
    else if (a.rfind("--", 0) != 0) out = a;
    else {
      std::fprintf(stderr, "usage: bench_size [OUT_DIR] [--level 8] [--planar-n 25000] [--grid FILE:VAR]\n");
      return 2;
    }
  }
  std::filesystem::create_directories(out);
  const LatLonGrid grid = read_netcdf_grid(parse_grid_spec(grid_spec));
  std::vector<Row> rows;
  {
    ScalarMesh s = make_icosphere(level);
    s.values = sample_grid(grid, s.positions);
    std::printf("\n== sphere level %d: the single-rate references\n", level);
    References ref(s);
    // lodglobe build's defaults (20-bit positions, --order-bins 1); exact cost order; and both as
    // before this release (16 bits, exact order).
    const std::string name = "sphere-l" + std::to_string(level);
    run(name, s, ref, out, rows, 4000, {{"", level}}, 20, 1);
    run(name + "-exact", s, ref, out, rows, 4000, {{"", level}}, 20, 0);
    run(name + "-16bit-exact", s, ref, out, rows, 4000, {{"", level}}, 16, 0);
    // The exact-L2 cost (codec/README.md, "Which cost to use"), at K = 2 and at K = 1 (the demo's:
    // codec/README.md, "Choosing K").
    run(name + "-l2", s, ref, out, rows, 4000, {{"", level}}, 20, 1, CostKind::l2);
    run(name + "-l2-k1", s, ref, out, rows, 4000, {{"", level}}, 20, 1, CostKind::l2, 1);
  }
  {
    ScalarMesh p = make_planar_random(size_t(planar), 1);
    p.values = sample_window(grid, p.positions, PlanarWindow{});
    std::printf("\n== planar %ld: the single-rate references\n", planar);
    References ref(p);
    const std::string name = "planar-" + std::to_string(planar);
    run(name, p, ref, out, rows, 500, {{"", -1}}, 16, 1);
    run(name + "-exact", p, ref, out, rows, 500, {{"", -1}}, 16, 0);
    run(name + "-l2", p, ref, out, rows, 500, {{"", -1}}, 16, 1, CostKind::l2);
  }
  std::printf("\nbench_size — stream vs single-rate, final values within 0.5 m; Draco with 16-bit positions (d-s0, d-s3) and with the\n"
              "stream's own position bits (d-s3 same: equal precision)\n");
  std::printf("%-22s %9s %7s %4s | %6s %6s %6s %6s %6s | %10s %8s | %10s %10s %10s %10s %10s | %6s %6s %6s | %10s %10s\n", "data", "n",
              "m", "bits", "conn", "pos", "detail", "drift", "final", "stream B", "base B", "draco-s0", "draco-s3", "d-s3 same",
              "raw f32", "zstd vals", "/d-s0", "/d-s3", "/same", "dec rec/s", "2 threads");
  std::ofstream csv(out + "/bench_size.csv");
  csv << "data,n,m,position_bits,conn_bits,pos_bits,detail_bits,drift_correction_bits,final_bits,stream_bytes,base_bytes,draco_s0,draco_s3,"
         "draco_s3_same_bits,raw_f32,zstd19_values,ratio_s0,ratio_s3,ratio_s3_same_bits,decode_records_per_s,decode_records_per_s_two_threads,max_final_error\n";
  for (const Row& r : rows) {
    const double R = double(r.n - r.m);
    const double fin = 8.0 * double(r.final_bytes) / R;
    const double b = double(r.stream_bytes);
    std::printf("%-22s %9zu %7zu %4d | %6.2f %6.2f %6.2f %6.2f %6.2f | %10llu %8llu | %10llu %10llu %10llu %10llu %10llu | %6.3f %6.3f %6.3f | %10.0f %10.0f\n",
                r.name.c_str(), r.n, r.m, r.bits, r.conn_bits, r.pos_bits, r.detail_bits, r.corr_bits, fin,
                (unsigned long long)r.stream_bytes, (unsigned long long)r.base_bytes, (unsigned long long)r.draco0,
                (unsigned long long)r.draco3, (unsigned long long)r.draco3_same, (unsigned long long)r.raw,
                (unsigned long long)r.zstd_values, b / double(r.draco0), b / double(r.draco3), b / double(r.draco3_same), r.decode_rate,
                r.decode_rate_two);
    csv << r.name << "," << r.n << "," << r.m << "," << r.bits << "," << r.conn_bits << "," << r.pos_bits << "," << r.detail_bits << ","
        << r.corr_bits << "," << fin << "," << r.stream_bytes << "," << r.base_bytes << "," << r.draco0 << "," << r.draco3 << ","
        << r.draco3_same << "," << r.raw << "," << r.zstd_values << "," << b / double(r.draco0) << "," << b / double(r.draco3) << ","
        << b / double(r.draco3_same) << "," << r.decode_rate << "," << r.decode_rate_two << "," << r.max_error << "\n";
  }
  std::printf("(bits per record; targets: stream <= 1.25 x Draco single-rate (stretch 1.0); decoder >= 3 M records/s native)\n");
  return 0;
}
