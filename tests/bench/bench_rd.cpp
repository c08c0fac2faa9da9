// bench_rd: the paper's Figure 7 (relative L2 error against vertex count) on ETOPO5, for the two
// experiments of Bonneau & Gerussi 1998 (DESIGN.md 2.6):
//   planar  25,000 random points in the unit square (the whole globe mapped onto it), Delaunay;
//   sphere  the icosphere of level 8 (655,362 vertices).
// Both with K = 2 and the paper's cost, three times: the coastline (isovalue 0) kept with strict locks
// (the paper: coastal vertices never go), kept with tiered locks (they go last, so the curve reaches
// lower counts), and not kept (no locks: the like-for-like comparison with a uniform mesh).
// For each: the error of the L2 method (the refiner's values) and of sub-sampling (the same vertices
// and triangles, the input's own values) at ~30 log-spaced counts.
// Then: the parameters K = 1, 2, 3 and the three costs on the planar set and a smaller sphere, at
// 10 %, 1 % and 0.3 % of the vertices; and a uniform vertex set of the same sizes (the nested
// icosphere levels, sub-sampled) as the baseline the adaptive hierarchy should beat.
//
// Prints tables; writes CSV files and gnuplot PNGs into the output directory.
//   bench_rd [OUT_DIR] [--level L] [--planar-n N] [--param-level L] [--param-planar-n N]
//            [--points P] [--grid FILE:VAR] [--skip-curves] [--skip-params] [--skip-sphere]
//            [--skip-planar] [--skip-l2cost]
// (--skip-curves leaves out Figure 7 and the uniform baseline, --skip-params the K / cost table,
// --skip-l2cost the curves of the exact-L2 cost with lazy refresh beside the paper's.)
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "lodglobe/error_metric.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/planar.hpp"
#include "lodglobe/refiner.hpp"

using namespace lodglobe;

namespace {

struct Args {
  std::string out = "bench-out";
  std::string grid = "/usr/share/ferret-vis/data/etopo5.cdf:ROSE";
  int level = 8;
  size_t planar_n = 25000;
  int param_level = 6;
  size_t param_planar_n = 0;  // 0: planar_n
  int points = 30;
  bool params = true, curves = true, sphere = true, planar = true, l2cost = true;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "bench_rd: %s\nusage: bench_rd [OUT_DIR] [--level L] [--planar-n N] [--param-level L] "
               "[--param-planar-n N] [--points P] [--grid FILE:VAR] [--skip-curves] [--skip-params] "
               "[--skip-sphere] [--skip-planar] [--skip-l2cost]\n",
               why);
  std::exit(2);
}

Args parse_args(int argc, char** argv) {
  Args a;
  bool have_out = false;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + s).c_str());
      return argv[++i];
    };
    if (s == "--level") a.level = std::stoi(value());
    else if (s == "--planar-n") a.planar_n = std::stoul(value());
    else if (s == "--param-level") a.param_level = std::stoi(value());
    else if (s == "--param-planar-n") a.param_planar_n = std::stoul(value());
    else if (s == "--points") a.points = std::stoi(value());
    else if (s == "--grid") a.grid = value();
    else if (s == "--skip-params") a.params = false;
    else if (s == "--skip-curves") a.curves = false;
    else if (s == "--skip-sphere") a.sphere = false;
    else if (s == "--skip-planar") a.planar = false;
    else if (s == "--skip-l2cost") a.l2cost = false;
    else if (s == "-h" || s == "--help") usage("help");
    else if (!s.empty() && s[0] == '-') usage(("unknown flag " + s).c_str());
    else if (!have_out) a.out = s, have_out = true;
    else usage(("unexpected argument " + s).c_str());
  }
  if (a.param_planar_n == 0) a.param_planar_n = a.planar_n;
  if (a.points < 2) usage("--points must be >= 2");
  return a;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct CurvePoint {
  size_t vertices = 0;
  double l2 = 0, sub = 0;  // relative L2 errors: L2 method, sub-sampling
};

// `points` counts log-spaced from m to n, plus the `extra` counts that fall in [m, n].
std::vector<size_t> curve_counts(size_t m, size_t n, int points, const std::vector<size_t>& extra) {
  std::vector<size_t> c;
  for (int i = 0; i < points; ++i) {
    const double t = double(i) / double(points - 1);
    c.push_back(size_t(std::llround(std::exp(std::log(double(m)) * (1 - t) + std::log(double(n)) * t))));
  }
  for (size_t e : extra)
    if (e >= m && e <= n) c.push_back(e);
  std::sort(c.begin(), c.end());
  c.erase(std::unique(c.begin(), c.end()), c.end());
  c.front() = std::max(c.front(), m);
  return c;
}

// The error curve of one hierarchy. A single Refiner walks up through the counts in increasing order
// (inserting the removal records in reverse, as reconstruct() does from scratch each time), so the
// whole curve costs one full refinement plus one error evaluation per count.
std::vector<CurvePoint> error_curve(const Hierarchy& h, const L2ErrorMeter& meter, const std::vector<size_t>& counts,
                                    double* eval_seconds) {
  Refiner r = base_refiner(h);
  std::vector<CurvePoint> out;
  double eval = 0;
  for (size_t count : counts) {
    refine_forward(r, h, count);
    std::vector<uint32_t> ids;
    const ScalarMesh approx = r.mesh(&ids);
    std::vector<std::vector<double>> sets(2);
    sets[0] = approx.values;
    sets[1].resize(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) sets[1][i] = h.original_values[ids[i]];
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<double> e = meter.relative_errors(approx.positions, approx.triangles, sets);
    eval += seconds_since(t0);
    out.push_back({count, e[0], e[1]});
  }
  if (eval_seconds) *eval_seconds = eval;
  return out;
}

// Log-log interpolation of a curve at x (NaN outside the curve's range).
double interpolate(const std::vector<CurvePoint>& c, size_t x, bool sub) {
  for (size_t i = 0; i < c.size(); ++i) {
    const double yi = sub ? c[i].sub : c[i].l2;
    if (c[i].vertices == x) return yi;
    if (i + 1 < c.size() && c[i].vertices < x && x < c[i + 1].vertices) {
      const double yj = sub ? c[i + 1].sub : c[i + 1].l2;
      if (!(yi > 0 && yj > 0)) return NAN;
      const double t = (std::log(double(x)) - std::log(double(c[i].vertices))) /
                       (std::log(double(c[i + 1].vertices)) - std::log(double(c[i].vertices)));
      return std::exp(std::log(yi) * (1 - t) + std::log(yj) * t);
    }
  }
  return NAN;
}

std::string fmt(double x, const char* f = "%.4e") {
  if (std::isnan(x)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

struct Built {
  Hierarchy h;
  BuildStats stats;
};

// The ways of treating the coastline: the paper's strict locks, tiered locks (coastal vertices go
// last), none at all — the fair comparison with a uniform mesh, which keeps no coastline — and tiered
// locks that end at twice the coastline's count (`--unlock-below 2x`, the demo's: every mesh above
// it keeps the whole coastline, the coarse ones are not the coastline alone).
enum class Locks { strict = 0, tiered = 1, none = 2, tiered_2x = 3 };
constexpr int kLockKinds = 4;
const char* to_string(Locks l) {
  const char* names[] = {"strict", "tiered", "none", "tiered2x"};
  return names[int(l)];
}
constexpr Locks kAllLocks[] = {Locks::strict, Locks::tiered, Locks::none, Locks::tiered_2x};
const char* label(Locks l) {
  const char* labels[] = {"strict locks", "tiered locks", "no locks", "tiered locks ending at 2x"};
  return labels[int(l)];
}

Built build(const ScalarMesh& mesh, int k, CostKind cost, Locks locks, const std::string& label,
            CostRefresh refresh = CostRefresh::eager) {
  BuildOptions o;
  o.k = k;
  o.cost = cost;
  o.refresh = refresh;
  if (locks != Locks::none) o.keep_isovalues = {0.0};  // the coastline
  o.lock_mode = locks == Locks::strict ? LockMode::strict : LockMode::tiered;
  if (locks == Locks::tiered_2x) o.unlock_below_factor = 2;
  auto last = std::chrono::steady_clock::now();
  o.progress = [&](size_t done, size_t planned) {
    if (seconds_since(last) < 10) return;
    last = std::chrono::steady_clock::now();
    std::fprintf(stderr, "  [%s] %zu / %zu removals\n", label.c_str(), done, planned);
  };
  Built b;
  b.h = build_hierarchy(mesh, o, &b.stats);
  return b;
}

void write_curve_csv(const std::string& path, const std::vector<CurvePoint>& c, size_t n) {
  std::ofstream f(path);
  f << "vertices,fraction,l2_error,subsample_error\n";
  char b[160];
  for (const CurvePoint& p : c) {
    std::snprintf(b, sizeof b, "%zu,%.6g,%.8e,%.8e\n", p.vertices, double(p.vertices) / double(n), p.l2, p.sub);
    f << b;
  }
}

using Curves = std::vector<CurvePoint>[kLockKinds];  // by Locks

// The exact-L2 cost (lazy refresh: the same errors as eager at a third of the analyses, see
// codec/README.md) without locks, the fair match for a uniform mesh, which keeps no coastline: its
// curve at `points` counts plus `extra`, printed as one line and written to `csv`.
std::vector<CurvePoint> l2cost_curve(const ScalarMesh& mesh, const L2ErrorMeter& meter, int points,
                                     const std::vector<size_t>& extra, const std::string& domain, const std::string& csv) {
  const Built b = build(mesh, 2, CostKind::l2, Locks::none, domain + " l2 lazy", CostRefresh::lazy);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<CurvePoint> c = error_curve(b.h, meter, curve_counts(b.h.m(), b.h.n(), points, extra), nullptr);
  std::printf("%s l2 lazy none: n = %zu, base %zu, build %.2f s (%.0f removals/s, %zu stale pops), curve %.2f s\n",
              domain.c_str(), b.h.n(), b.h.m(), b.stats.seconds, double(b.stats.removals) / b.stats.seconds,
              b.stats.stale_pops, seconds_since(t0));
  write_curve_csv(csv, c, mesh.vertex_count());
  return c;
}

// The paper's cost under each lock mode, then (`l2cost`, if not empty) the exact-L2 cost with lazy
// refresh and no locks.
void print_curves(const std::string& title, const Curves& curves, const std::vector<CurvePoint>& l2cost, size_t n) {
  std::printf("\n%s — relative L2 error ||F - F_N|| / ||F|| (n = %zu)\n", title.c_str(), n);
  std::printf("  %-8s %10s | %-11s %-11s %7s\n", "locks", "vertices", "L2 method", "sub-sample", "sub/L2");
  auto row = [](const char* name, const CurvePoint& p) {
    std::printf("  %-8s %10zu | %-11s %-11s %7s\n", name, p.vertices, fmt(p.l2).c_str(), fmt(p.sub).c_str(),
                p.l2 > 0 ? fmt(p.sub / p.l2, "%.2f").c_str() : "-");
  };
  for (Locks l : kAllLocks)
    for (const CurvePoint& p : curves[int(l)]) row(to_string(l), p);
  if (!l2cost.empty()) {
    std::printf("  (cost l2, lazy refresh, no locks:)\n");
    for (const CurvePoint& p : l2cost) row("l2-none", p);
  }
}

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

// One log-log plot of a domain's curves (the last point, the exact reconstruction at n, is left out:
// its error is 0 up to rounding).
void plot(const std::string& dir, const std::string& name, const std::string& title, size_t n, bool with_uniform,
          bool with_l2cost) {
  const std::string gp = dir + "/" + name + ".gp";
  std::ofstream f(gp);
  f << "set terminal pngcairo size 1000,700 noenhanced\n"
    << "set output '" << dir << "/" << name << ".png'\n"
    << "set datafile separator ','\n"
    << "set logscale xy\nset grid\nset key bottom left\n"
    << "set xlabel 'vertices'\nset ylabel 'relative L2 error'\n"
    << "set title '" << title << "'\n"
    << "lim(x, y) = (x < " << n << " ? y : 1/0)\n"
    << "plot ";
  const char* colours[] = {"#7b2cbf", "#1f77b4", "#2ca02c", "#ff7f0e"};
  for (Locks l : kAllLocks) {
    const std::string csv = dir + "/" + name + "_" + to_string(l) + ".csv";
    const std::string lc = std::string(" lc rgb '") + colours[int(l)] + "'";
    if (l != Locks::strict) f << ", \\\n     ";
    f << "'" << csv << "' every ::1 using 1:(lim($1,$3)) with linespoints lw 2" << lc << " title 'L2 method, "
      << label(l) << "', \\\n     '' every ::1 using 1:(lim($1,$4)) with linespoints dt 2" << lc
      << " title 'sub-sampling, " << label(l) << "'";
  }
  if (with_l2cost)
    f << ", \\\n     '" << dir << "/" << name << "_l2cost_none.csv' every ::1 using 1:(lim($1,$3)) with linespoints lw 2 "
      << "lc rgb '#d62728' title 'L2 method, cost l2 (lazy), no locks'";
  if (with_uniform)
    f << ", \\\n     '" << dir << "/rd_uniform.csv' every ::1 using 2:3 with points pt 7 ps 1.5 lc rgb 'black' title 'uniform icosphere levels, sub-sampled'";
  f << "\n";
  f.close();
  const std::string cmd = "gnuplot '" + gp + "'";
  if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "gnuplot failed on %s\n", gp.c_str());
}

// The costs of the K / cost table: the three, and the two full-analysis ones with lazy refresh.
constexpr std::pair<CostKind, CostRefresh> kCostVariants[] = {
    {CostKind::paper, CostRefresh::eager}, {CostKind::detail, CostRefresh::eager}, {CostKind::detail, CostRefresh::lazy},
    {CostKind::l2, CostRefresh::eager},    {CostKind::l2, CostRefresh::lazy}};
std::string cost_label(CostKind c, CostRefresh r) {
  return std::string(to_string(c)) + (r == CostRefresh::lazy ? "/lazy" : "");
}

struct FractionRow {
  std::string domain;
  size_t n;
  int k;
  std::string cost;
  double build_s;
  size_t base;
  double fraction;
  size_t vertices;
  double l2, sub;
};

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // tables and stderr progress interleave in order
  const Args args = parse_args(argc, argv);
  ::mkdir(args.out.c_str(), 0755);
  const auto t_all = std::chrono::steady_clock::now();
  const LatLonGrid grid = read_netcdf_grid(parse_grid_spec(args.grid));
  std::printf("bench_rd: %s (%zu x %zu), K = 2, paper cost, coastline = isovalue 0; output in %s\n", args.grid.c_str(),
              grid.cols(), grid.rows(), args.out.c_str());
  const bool plots = have_gnuplot();

  // ---- Figure 7, planar --------------------------------------------------------------------------
  if (args.planar && args.curves) {
    ScalarMesh mesh = make_planar_random(args.planar_n, 1);
    mesh.values = sample_window(grid, mesh.positions, PlanarWindow{});
    const L2ErrorMeter meter(mesh);
    Curves curves;
    for (Locks lm : kAllLocks) {
      const Built b = build(mesh, 2, CostKind::paper, lm, std::string("planar ") + to_string(lm));
      const auto counts = curve_counts(b.h.m(), b.h.n(), args.points, {});
      double eval_s = 0;
      const auto t0 = std::chrono::steady_clock::now();
      curves[int(lm)] = error_curve(b.h, meter, counts, &eval_s);
      std::printf("planar %-6s: n = %zu, locked %zu, base %zu, build %.2f s, curve %.2f s (error evaluation %.2f s)\n",
                  to_string(lm), b.h.n(), b.stats.locked, b.h.m(), b.stats.seconds, seconds_since(t0), eval_s);
      write_curve_csv(args.out + "/rd_planar_" + to_string(lm) + ".csv", curves[int(lm)], mesh.vertex_count());
    }
    const std::vector<CurvePoint> l2cost =
        args.l2cost ? l2cost_curve(mesh, meter, args.points, {}, "planar", args.out + "/rd_planar_l2cost_none.csv")
                    : std::vector<CurvePoint>{};
    print_curves("Planar (Figure 7, left)", curves, l2cost, mesh.vertex_count());
    if (plots)
      plot(args.out, "rd_planar", "ETOPO5, " + std::to_string(args.planar_n) + " random points in the plane, K = 2",
           mesh.vertex_count(), false, args.l2cost);
  }

  // ---- Figure 7, sphere, and the uniform baseline ------------------------------------------------
  if (args.sphere && args.curves) {
    ScalarMesh mesh = make_icosphere(args.level);
    mesh.values = sample_grid(grid, mesh.positions);
    const L2ErrorMeter meter(mesh);
    // The nested icosphere levels below the reference: level L's vertices are the first 10*4^L+2
    // of the reference's, at the same positions (make_icosphere appends each level's midpoints).
    struct Uniform {
      int level;
      size_t vertices;
      double error;
    };
    std::vector<Uniform> uniform;
    std::vector<size_t> uniform_counts;
    for (int L = std::max(1, args.level - 4); L < args.level; ++L) {
      ScalarMesh u = make_icosphere(L);
      for (size_t i = 0; i < u.positions.size(); ++i) {
        if (u.positions[i] != mesh.positions[i]) {
          std::fprintf(stderr, "icosphere level %d is not nested in level %d at vertex %zu\n", L, args.level, i);
          return 1;
        }
        u.values[i] = mesh.values[i];
      }
      uniform.push_back({L, u.vertex_count(), meter.relative_error(u)});
      uniform_counts.push_back(u.vertex_count());
    }
    Curves curves;
    for (Locks lm : kAllLocks) {
      const Built b = build(mesh, 2, CostKind::paper, lm, std::string("sphere ") + to_string(lm));
      const auto counts = curve_counts(b.h.m(), b.h.n(), args.points, uniform_counts);
      double eval_s = 0;
      const auto t0 = std::chrono::steady_clock::now();
      curves[int(lm)] = error_curve(b.h, meter, counts, &eval_s);
      std::printf("sphere %-6s: n = %zu, locked %zu, base %zu, build %.2f s, curve %.2f s (error evaluation %.2f s, %zu counts)\n",
                  to_string(lm), b.h.n(), b.stats.locked, b.h.m(), b.stats.seconds, seconds_since(t0), eval_s,
                  counts.size());
      write_curve_csv(args.out + "/rd_sphere_" + to_string(lm) + ".csv", curves[int(lm)], mesh.vertex_count());
    }
    const std::vector<CurvePoint> l2cost =
        args.l2cost ? l2cost_curve(mesh, meter, args.points, uniform_counts, "sphere", args.out + "/rd_sphere_l2cost_none.csv")
                    : std::vector<CurvePoint>{};
    print_curves("Sphere, icosphere level " + std::to_string(args.level) + " (Figure 7, right)", curves, l2cost,
                 mesh.vertex_count());

    std::ofstream f(args.out + "/rd_uniform.csv");
    f << "level,vertices,uniform_error,l2_strict,l2_tiered,l2_none,sub_none,ratio_l2_strict,ratio_l2_tiered,"
         "ratio_l2_none,l2cost_none,ratio_l2cost_none,l2_tiered2x,ratio_l2_tiered2x\n";
    std::printf("\nUniform vertex set (nested icosphere levels, sub-sampled) against the hierarchy at the same counts\n");
    std::printf("  %5s %8s | %-10s | %-10s %-10s %-10s %-10s | %-6s %-6s %-6s | %-10s %-6s | %-10s %-6s\n", "level",
                "vertices", "uniform", "L2 strict", "L2 tiered", "L2 none", "sub none", "s/unif", "t/unif", "n/unif",
                "l2c none", "l/unif", "L2 t2x", "2/unif");
    for (const Uniform& u : uniform) {
      auto at = [&](Locks l, bool sub) { return interpolate(curves[int(l)], u.vertices, sub); };
      const double ls = at(Locks::strict, false), lt = at(Locks::tiered, false), ln = at(Locks::none, false),
                   sn = at(Locks::none, true), l2x = at(Locks::tiered_2x, false);
      const double lc = l2cost.empty() ? NAN : interpolate(l2cost, u.vertices, false);
      std::printf("  %5d %8zu | %-10s | %-10s %-10s %-10s %-10s | %-6s %-6s %-6s | %-10s %-6s | %-10s %-6s\n", u.level,
                  u.vertices, fmt(u.error).c_str(), fmt(ls).c_str(), fmt(lt).c_str(), fmt(ln).c_str(), fmt(sn).c_str(),
                  fmt(ls / u.error, "%.3f").c_str(), fmt(lt / u.error, "%.3f").c_str(), fmt(ln / u.error, "%.3f").c_str(),
                  fmt(lc).c_str(), fmt(lc / u.error, "%.3f").c_str(), fmt(l2x).c_str(), fmt(l2x / u.error, "%.3f").c_str());
      char b[480];
      std::snprintf(b, sizeof b, "%d,%zu,%.8e,%.8e,%.8e,%.8e,%.8e,%.6f,%.6f,%.6f,%.8e,%.6f,%.8e,%.6f\n", u.level, u.vertices,
                    u.error, ls, lt, ln, sn, ls / u.error, lt / u.error, ln / u.error, lc, lc / u.error, l2x, l2x / u.error);
      f << b;
    }
    std::printf("  (L2 .../unif: the hierarchy's L2 error over the uniform mesh's; < 1: the hierarchy wins. L2 strict,\n"
                "   tiered, none, t2x (tiered ending at twice the locked count): the paper's cost (1); l2c none: the\n"
                "   exact-L2 cost, lazy refresh, no locks)\n");
    f.close();
    if (plots)
      plot(args.out, "rd_sphere", "ETOPO5 on the level-" + std::to_string(args.level) + " icosphere, K = 2",
           mesh.vertex_count(), true, args.l2cost);
  }

  // ---- K and the cost ----------------------------------------------------------------------------
  if (args.params) {
    std::vector<FractionRow> rows;
    const double fractions[] = {0.10, 0.01, 0.003};
    for (int d = 0; d < 2; ++d) {
      ScalarMesh mesh;
      std::string domain;
      if (d == 0) {
        if (!args.planar) continue;
        mesh = make_planar_random(args.param_planar_n, 1);
        mesh.values = sample_window(grid, mesh.positions, PlanarWindow{});
        domain = "planar";
      } else {
        if (!args.sphere) continue;
        mesh = make_icosphere(args.param_level);
        mesh.values = sample_grid(grid, mesh.positions);
        domain = "sphere-L" + std::to_string(args.param_level);
      }
      const L2ErrorMeter meter(mesh);
      const size_t n = mesh.vertex_count();
      for (int k : {1, 2, 3})
        for (auto [cost, refresh] : kCostVariants) {
          const std::string name = cost_label(cost, refresh);
          const Built b = build(mesh, k, cost, Locks::tiered, domain + " K=" + std::to_string(k) + " " + name, refresh);
          std::vector<size_t> counts;
          for (double fr : fractions) counts.push_back(size_t(std::llround(fr * double(n))));
          std::vector<size_t> reachable;
          for (size_t c : counts)
            if (c >= b.h.m()) reachable.push_back(c);
          std::sort(reachable.begin(), reachable.end());
          const auto curve = error_curve(b.h, meter, reachable, nullptr);
          for (size_t i = 0; i < counts.size(); ++i) {
            FractionRow r{domain, n, k, name, b.stats.seconds, b.h.m(), fractions[i], counts[i], NAN, NAN};
            for (const CurvePoint& p : curve)
              if (p.vertices == counts[i]) r.l2 = p.l2, r.sub = p.sub;
            rows.push_back(r);
          }
          std::fprintf(stderr, "  %s K=%d %s: %.2f s\n", domain.c_str(), k, name.c_str(), b.stats.seconds);
        }
    }
    std::ofstream f(args.out + "/rd_params.csv");
    f << "domain,n,k,cost,build_seconds,base_vertices,fraction,vertices,l2_error,subsample_error\n";
    std::printf("\nK and cost (tiered coastline locks): relative L2 error at 10 %%, 1 %%, 0.3 %% of the vertices\n");
    std::printf("  %-10s %2s %-11s %8s %6s | %-21s | %-21s | %-21s\n", "domain", "K", "cost", "build s", "base",
                "10 %: L2 / sub", "1 %: L2 / sub", "0.3 %: L2 / sub");
    for (size_t i = 0; i < rows.size(); i += 3) {
      const FractionRow& r = rows[i];
      std::printf("  %-10s %2d %-11s %8.2f %6zu", r.domain.c_str(), r.k, r.cost.c_str(), r.build_s, r.base);
      for (size_t j = i; j < i + 3; ++j)
        std::printf(" | %-10s %-10s", fmt(rows[j].l2, "%.3e").c_str(), fmt(rows[j].sub, "%.3e").c_str());
      std::printf("\n");
    }
    for (const FractionRow& r : rows) {
      char b[256];
      std::snprintf(b, sizeof b, "%s,%zu,%d,%s,%.3f,%zu,%.4f,%zu,%.8e,%.8e\n", r.domain.c_str(), r.n, r.k,
                    r.cost.c_str(), r.build_s, r.base, r.fraction, r.vertices, r.l2, r.sub);
      f << b;
    }
  }
  std::printf("\nbench_rd: done in %.1f s; CSV%s in %s\n", seconds_since(t_all), plots ? " and PNG" : "",
              args.out.c_str());
  return 0;
}
