// bench_mesh_steps: where a cold /mesh request's time goes, step by step, on a real .lod — the same
// steps as the server's KeyframeCache::mesh_at and encode_mesh_for_http, timed one by one.
//
//   bench_mesh_steps OUT_DIR --lod FILE.lod [--vertices N] [--repeat R]
//
// Decodes from the base to the last chunk boundary at or below N once (the keyframe a warm-up
// request leaves), then R times: restore a decoder from that keyframe (mesh and lattice points),
// decode the records up to N, copy the mesh out, and encode it as glb, drc and ply. Each row is run
// twice, side by side: with the allocator as `lodglobe serve` sets it (freed memory kept for reuse)
// and with glibc's default allocator (which maps large blocks and hands them back to the kernel on
// free, adjusting its threshold as it goes: often fresh pages next time).
// Prints the median of each step and writes mesh_steps.csv.
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "lodglobe/lod_dataset.hpp"
#include "lodglobe/mesh_formats.hpp"

using namespace lodglobe;
using Clock = std::chrono::steady_clock;
using bench::median;

namespace {

double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "bench_mesh_steps: %s\nusage: bench_mesh_steps OUT_DIR --lod FILE.lod [--vertices N] [--repeat R]\n", why.c_str());
  std::exit(2);
}

struct Steps {
  std::vector<double> restore, records, mesh, glb, drc, ply;
  size_t glb_bytes = 0;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) usage("missing OUT_DIR");
  const std::string out_dir = argv[1];
  std::string lod_path;
  uint64_t vertices = 100000;
  int repeat = 5;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage("missing value after " + a);
      return argv[++i];
    };
    if (a == "--lod") lod_path = value();
    else if (a == "--vertices") vertices = std::stoull(value());
    else if (a == "--repeat") repeat = std::max(1, std::stoi(value()));
    else usage("unknown argument " + a);
  }
  if (lod_path.empty()) usage("missing --lod FILE.lod");
  try {
    const LodDataset lod = LodDataset::open(lod_path);
    vertices = std::clamp<uint64_t>(vertices, lod.m(), lod.n() - 1);
    const uint64_t cr = lod.params().chunk_records;
    const uint64_t boundary = lod.m() + (vertices - lod.m()) / cr * cr;
    auto chunk = [&](size_t i) { return lod.file().chunk_bytes(i); };
    StreamDecoder warm = lod.decoder();
    warm.refine_to(boundary, chunk);
    const ScalarMesh key_mesh = warm.mesh();
    const std::vector<uint32_t> key_ids = warm.lattice_ids();
    std::printf("bench_mesh_steps: %s, a cold request at %llu vertices from the keyframe at %llu (%llu records), %d repetitions\n",
                lod_path.c_str(), (unsigned long long)vertices, (unsigned long long)boundary,
                (unsigned long long)(vertices - boundary), repeat);

    auto run = [&](bool keep_memory) {
      if (keep_memory) {  // as lodglobe serve (server/cmd_serve.cpp)
        mallopt(M_MMAP_THRESHOLD, 32 << 20);
        mallopt(M_TRIM_THRESHOLD, 256 << 20);
      }  // otherwise glibc's own (dynamic) thresholds: this run comes first, before any mallopt
      Steps s;
      for (int r = 0; r <= repeat; ++r) {  // repetition 0 warms up and is not counted
        const auto t0 = Clock::now();
        StreamDecoder d(lod.params());
        d.restore(key_mesh, key_ids);
        const auto t1 = Clock::now();
        d.refine_to(vertices, chunk);
        const auto t2 = Clock::now();
        ScalarMesh m = d.mesh();
        m.radius = lod.base().radius;
        const auto t3 = Clock::now();
        const std::vector<uint8_t> glb = encode_mesh(m, MeshFormat::glb);
        const auto t4 = Clock::now();
        const std::vector<uint8_t> drc = encode_mesh(m, MeshFormat::drc);
        const auto t5 = Clock::now();
        const std::vector<uint8_t> ply = encode_mesh(m, MeshFormat::ply);
        const auto t6 = Clock::now();
        if (r == 0) continue;
        s.restore.push_back(ms(t0, t1));
        s.records.push_back(ms(t1, t2));
        s.mesh.push_back(ms(t2, t3));
        s.glb.push_back(ms(t3, t4));
        s.drc.push_back(ms(t4, t5));
        s.ply.push_back(ms(t5, t6));
        s.glb_bytes = glb.size();
      }
      return s;
    };
    const Steps fresh = run(false);  // first: mallopt cannot be undone
    const Steps kept = run(true);

    std::printf("  median ms            kept memory (as lodglobe serve)   glibc's default allocator\n");
    auto line = [&](const char* what, const std::vector<double>& a, const std::vector<double>& b) {
      std::printf("  %-20s %12.1f %32.1f\n", what, median(a), median(b));
    };
    line("restore", kept.restore, fresh.restore);
    line("records", kept.records, fresh.records);
    line("mesh copy", kept.mesh, fresh.mesh);
    line("glb (Draco, parts)", kept.glb, fresh.glb);
    std::vector<double> total_k, total_f;
    for (size_t i = 0; i < kept.glb.size(); ++i) {
      total_k.push_back(kept.restore[i] + kept.records[i] + kept.mesh[i] + kept.glb[i]);
      total_f.push_back(fresh.restore[i] + fresh.records[i] + fresh.mesh[i] + fresh.glb[i]);
    }
    line("= a cold glb", total_k, total_f);
    line("drc instead", kept.drc, fresh.drc);
    line("ply instead", kept.ply, fresh.ply);
    const double per_record = median(kept.records) * 1000 / double(std::max<uint64_t>(1, vertices - boundary));
    std::printf("  glb %zu bytes; records %.1f us each (kept memory)\n", kept.glb_bytes, per_record);

    std::filesystem::create_directories(out_dir);
    const std::string csv = (std::filesystem::path(out_dir) / "mesh_steps.csv").string();
    std::ofstream f(csv);
    f << "allocator,step,median_ms\n";
    auto rows = [&](const char* alloc, const Steps& s) {
      f << alloc << ",restore," << median(s.restore) << "\n" << alloc << ",records," << median(s.records) << "\n"
        << alloc << ",mesh," << median(s.mesh) << "\n" << alloc << ",glb," << median(s.glb) << "\n"
        << alloc << ",drc," << median(s.drc) << "\n" << alloc << ",ply," << median(s.ply) << "\n";
    };
    rows("kept", kept);
    rows("glibc_default", fresh);
    std::printf("bench_mesh_steps: CSV in %s\n", csv.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_mesh_steps: %s\n", e.what());
    return 1;
  }
  return 0;
}
