// bench_build: how fast the hierarchy builder is and how much memory it needs, on ETOPO5 sampled on
// icospheres of levels 6..9 (10 with --with-10), K = 2, the paper's cost, the coastline kept with
// tiered locks (so the builder runs all the way down). Beside it, on the same sphere positions and
// down to the same vertex count, OpenMesh's Decimater with the quadric module: a standard,
// well-optimised greedy decimation of comparable shape (heap of candidates, one collapse at a time),
// so the ratio says what the local L2 analysis costs on top of a plain greedy simplifier. (The two do
// not do the same work: the quadric decimater collapses edges using geometry only, lodglobe removes
// vertices, re-triangulates with exact predicates and solves a local least-squares problem per
// removal.)
//
// Every measurement runs in its own child process (this executable re-run with --child), so each
// peak RSS is that of one job alone, nothing left over from the previous level. Just before the timed
// part the child resets its VmHWM (/proc/self/clear_refs, "5") — reading the netCDF grid has a
// transient peak larger than a small build — and records its RSS (grid + mesh + values); the peak
// after the job minus that RSS is the builder's (or the decimater's) own memory.
//
//   bench_build [OUT_DIR] [--levels 6,7,8,9] [--with-10] [--grid FILE:VAR] [--no-openmesh]
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"

using namespace lodglobe;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A field of /proc/self/status in MiB (VmRSS: now; VmHWM: the peak so far).
double status_mib(const char* field) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const size_t len = std::strlen(field);
  while (std::getline(f, line))
    if (line.compare(0, len, field) == 0 && line.size() > len && line[len] == ':')
      return std::strtod(line.c_str() + len + 1, nullptr) / 1024.0;  // the kernel reports kB
  return -1;
}

// Resets VmHWM to the current RSS (Linux >= 4.0), so that the peak measured afterwards belongs to
// the timed job and not to the transient buffers of reading the grid. Returns false if refused.
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return bool(f);
}

ScalarMesh sphere_mesh(int level, const std::string& grid_spec, bool with_values) {
  ScalarMesh mesh = make_icosphere(level);
  if (with_values) {
    const LatLonGrid grid = read_netcdf_grid(parse_grid_spec(grid_spec));
    mesh.values = sample_grid(grid, mesh.positions);
  }
  return mesh;
}

// Child: the lodglobe build. Prints one "key=value ..." line.
int child_build(int level, const std::string& grid_spec) {
  const ScalarMesh mesh = sphere_mesh(level, grid_spec, true);
  const bool reset = reset_peak_rss();
  const double rss_before = status_mib("VmRSS");
  BuildOptions o;
  o.k = 2;
  o.cost = CostKind::paper;
  o.keep_isovalues = {0.0};
  o.lock_mode = LockMode::tiered;
  auto last = std::chrono::steady_clock::now();
  o.progress = [&](size_t done, size_t planned) {
    if (seconds_since(last) < 30) return;
    last = std::chrono::steady_clock::now();
    std::fprintf(stderr, "  [level %d] %zu / %zu removals\n", level, done, planned);
  };
  BuildStats st;
  const auto t0 = std::chrono::steady_clock::now();
  const Hierarchy h = build_hierarchy(mesh, o, &st);
  const double wall = seconds_since(t0);
  std::printf("n=%zu removals=%zu base=%zu locked=%zu rejected=%zu rejected_fill=%zu rejected_reach=%zu "
              "rejected_degenerate=%zu rejected_gain=%zu seconds=%.4f stats_seconds=%.4f rss_before=%.1f peak=%.1f peak_reset=%d\n",
              mesh.vertex_count(), st.removals, h.m(), st.locked, st.rejected_attempts, st.rejected_fill, st.rejected_reach,
              st.rejected_degenerate, st.rejected_gain, wall, st.seconds, rss_before, status_mib("VmHWM"), int(reset));
  return 0;
}

struct OmTraits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;

// Child: OpenMesh's quadric decimation of the same sphere down to `target` vertices. The timed part
// is what build_hierarchy also does internally: the OpenMesh mesh from the indexed triangles, then
// the greedy loop (here initialize + decimate_to).
int child_openmesh(int level, size_t target) {
  const ScalarMesh mesh = sphere_mesh(level, "", false);
  const bool reset = reset_peak_rss();
  const double rss_before = status_mib("VmRSS");
  const auto t0 = std::chrono::steady_clock::now();
  OmMesh om;
  om.reserve(mesh.vertex_count(), mesh.vertex_count() + mesh.triangle_count(), mesh.triangle_count());
  std::vector<OmMesh::VertexHandle> vh;
  vh.reserve(mesh.vertex_count());
  for (const Vec3& p : mesh.positions) vh.push_back(om.add_vertex(OmMesh::Point(p[0], p[1], p[2])));
  for (const Triangle& t : mesh.triangles) om.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
  const double t_mesh = seconds_since(t0);
  OpenMesh::Decimater::DecimaterT<OmMesh> dec(om);
  OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle quadric;
  dec.add(quadric);
  dec.initialize();
  const size_t collapses = dec.decimate_to(target);
  const double wall = seconds_since(t0);
  std::printf("n=%zu removals=%zu target=%zu seconds=%.4f mesh_seconds=%.4f rss_before=%.1f peak=%.1f peak_reset=%d\n",
              mesh.vertex_count(), collapses, target, wall, t_mesh, rss_before, status_mib("VmHWM"), int(reset));
  return 0;
}

// Runs this executable as a child with `args` and parses its "key=value" line.
std::map<std::string, double> run_child(const std::string& args) {
  char self[4096];
  const ssize_t len = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) throw std::runtime_error("cannot find /proc/self/exe");
  self[len] = 0;
  const std::string cmd = std::string("'") + self + "' --child " + args;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + cmd);
  std::string out;
  char buf[1024];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = ::pclose(p);
  if (status != 0) throw std::runtime_error("child failed (" + std::to_string(status) + "): " + cmd);
  std::map<std::string, double> kv;
  std::istringstream is(out);
  std::string tok;
  while (is >> tok) {
    const size_t eq = tok.find('=');
    if (eq != std::string::npos) kv[tok.substr(0, eq)] = std::strtod(tok.c_str() + eq + 1, nullptr);
  }
  return kv;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "bench_build: %s\nusage: bench_build [OUT_DIR] [--levels 6,7,8,9] [--with-10] [--grid FILE:VAR] [--no-openmesh]\n", why);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::string out = "bench-out", grid = "/usr/share/ferret-vis/data/etopo5.cdf:ROSE";
  std::vector<int> levels = {6, 7, 8, 9};
  bool openmesh = true, have_out = false;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + s).c_str());
      return argv[++i];
    };
    if (s == "--child") {
      // --child build LEVEL GRID | --child openmesh LEVEL TARGET
      if (i + 3 >= argc) usage("--child needs 3 arguments");
      const std::string what = argv[i + 1];
      const int level = std::atoi(argv[i + 2]);
      if (what == "build") return child_build(level, argv[i + 3]);
      if (what == "openmesh") return child_openmesh(level, std::strtoull(argv[i + 3], nullptr, 10));
      usage("unknown child job");
    } else if (s == "--levels") {
      levels.clear();
      std::stringstream ss(value());
      std::string tok;
      while (std::getline(ss, tok, ',')) levels.push_back(std::stoi(tok));
    } else if (s == "--with-10") {
      levels.push_back(10);
    } else if (s == "--grid") {
      grid = value();
    } else if (s == "--no-openmesh") {
      openmesh = false;
    } else if (!s.empty() && s[0] == '-') {
      usage(("unknown flag " + s).c_str());
    } else if (!have_out) {
      out = s, have_out = true;
    } else {
      usage(("unexpected argument " + s).c_str());
    }
  }
  ::mkdir(out.c_str(), 0755);
  std::printf("bench_build: %s on icospheres, K = 2, paper cost, isovalue 0 kept (tiered locks); one process per job\n",
              grid.c_str());
  std::printf("  %5s %9s %9s | %9s %11s %8s %8s | %8s %11s %8s %8s | %7s %8s\n", "level", "vertices", "removals",
              "build s", "removals/s", "peak MiB", "own MiB", "OM s", "OM coll/s", "peak MiB", "own MiB", "time x",
              "memory x");
  std::ofstream csv(out + "/build.csv");
  csv << "level,vertices,removals,base,locked,rejected,build_seconds,removals_per_second,rss_before_mib,peak_mib,"
         "openmesh_collapses,openmesh_seconds,openmesh_mesh_seconds,openmesh_rss_before_mib,openmesh_peak_mib,"
         "time_ratio,memory_ratio\n";
  for (int level : levels) {
    auto b = run_child("build " + std::to_string(level) + " '" + grid + "'");
    std::map<std::string, double> om;
    if (openmesh) om = run_child("openmesh " + std::to_string(level) + " " + std::to_string(size_t(b["base"])));
    const double rate = b["removals"] / b["seconds"];
    const double own = b["peak"] - b["rss_before"];  // the builder's share of the peak
    if (b["peak_reset"] == 0 || (openmesh && om["peak_reset"] == 0))
      std::fprintf(stderr, "warning: VmHWM could not be reset; peaks include the grid reading's\n");
    const double om_rate = openmesh ? om["removals"] / om["seconds"] : NAN;
    const double om_own = openmesh ? om["peak"] - om["rss_before"] : NAN;
    const double tratio = openmesh ? b["seconds"] / om["seconds"] : NAN;
    const double mratio = openmesh ? own / om_own : NAN;
    std::printf("  %5d %9.0f %9.0f | %9.2f %11.0f %8.1f %8.1f | %8.2f %11.0f %8.1f %8.1f | %7.2f %8.2f\n", level,
                b["n"], b["removals"], b["seconds"], rate, b["peak"], own, openmesh ? om["seconds"] : NAN, om_rate,
                openmesh ? om["peak"] : NAN, om_own, tratio, mratio);
    std::fflush(stdout);
    char line[512];
    std::snprintf(line, sizeof line, "%d,%.0f,%.0f,%.0f,%.0f,%.0f,%.4f,%.1f,%.1f,%.1f,%.0f,%.4f,%.4f,%.1f,%.1f,%.4f,%.4f\n",
                  level, b["n"], b["removals"], b["base"], b["locked"], b["rejected"], b["seconds"], rate,
                  b["rss_before"], b["peak"], openmesh ? om["removals"] : NAN, openmesh ? om["seconds"] : NAN,
                  openmesh ? om["mesh_seconds"] : NAN, openmesh ? om["rss_before"] : NAN, openmesh ? om["peak"] : NAN,
                  tratio, mratio);
    csv << line;
    csv.flush();
  }
  std::printf("  (peak MiB: the child process's peak RSS during the job (grid + mesh + job); own MiB: that peak\n"
              "   minus the RSS just before the job, i.e. the builder's / the decimater's own memory;\n"
              "   time x, memory x: lodglobe / OpenMesh, seconds and own MiB)\n");
  std::printf("bench_build: CSV in %s/build.csv\n", out.c_str());
  return 0;
}
