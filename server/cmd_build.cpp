// `lodglobe build`: a data set in, a hierarchy file out.
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "commands.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/lod_writer.hpp"
#include "lodglobe/mesh_check.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/sphere_lattice.hpp"
#include "lodglobe/planar.hpp"
#include "lodglobe/ply.hpp"
#include "lodglobe/validity_mask.hpp"

namespace lodglobe::cli {

namespace {

struct BuildArgs {
  std::string grid, mesh, property = "value", keep_property, domain, window, out, name, cost = "paper", cost_refresh = "eager",
                         locks = "strict";
  int icosphere = -1;
  long long planar = -1;
  int k = 2;
  int threads = 0;         // BuildOptions::threads
  std::vector<double> isovalues;
  long long base_vertices = 0;
  std::string unlock_below;  // BuildOptions::unlock_below (N) or unlock_below_factor (Fx)
  unsigned long long seed = 1;
  double max_missing = 0.5;
  bool quiet = false;
  int order_bins = 1;     // BuildOptions::order_bins (the library's default is 0, exact order)
  int position_bits = 16;
  bool position_bits_given = false;  // otherwise 20 on an icosphere (lattice records), else 16
  double max_error = -1;
  bool lossless = false;
  unsigned chunk_records = 4096;
  int curve_points = 30;
  std::string sampling = "bilinear";
  std::string no_data_first = "on";
  std::string colormap;
  double value_step = 0;
};

double peak_rss_mib() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_maxrss) / 1024.0;
}

int run_build(const BuildArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const int inputs = int(!a.mesh.empty()) + int(!a.grid.empty() && a.mesh.empty());
  if (inputs != 1) throw InputError("give exactly one input: --grid FILE[:VAR[:INDEX]] with --icosphere L or --planar-random N, or --mesh FILE.ply");
  if (!a.mesh.empty() && !a.grid.empty()) throw InputError("--mesh and --grid cannot be combined (the mesh carries its own values)");
  if (a.out.empty()) throw InputError("--out FILE.lod is required");
  if (a.base_vertices < 0) throw InputError("--base-vertices must be >= 0");
  if (a.lossless && a.max_error >= 0) throw InputError("--lossless and --max-error E exclude each other");
  if (a.max_error == 0 || (a.max_error < 0 && a.max_error != -1)) throw InputError("--max-error must be positive");
  if (a.chunk_records < 1 || a.chunk_records > (1u << 20)) throw InputError("--chunk-records must be in 1..1048576");

  if (a.no_data_first != "on" && a.no_data_first != "off")
    throw InputError("--no-data-first must be on or off (got '" + a.no_data_first + "')");
  if (!a.colormap.empty() && a.colormap != "topography" && a.colormap != "sequential" && a.colormap != "diverging")
    throw InputError("--colormap must be topography, sequential or diverging (got '" + a.colormap + "')");
  std::string colormap = a.colormap;
  ScalarMesh mesh;
  std::optional<ValidityMask> no_data;
  nlohmann::json meta;
  meta["lodglobe_version"] = LODGLOBE_VERSION;
  meta["command"] = g_command_line;
  if (!a.grid.empty()) {
    if ((a.icosphere >= 0) == (a.planar >= 0)) throw InputError("with --grid, give exactly one of --icosphere L or --planar-random N");
    const GridSpec spec = parse_grid_spec(a.grid);
    MissingPolicy policy;
    policy.max_missing_fraction = a.max_missing;
    const LatLonGrid grid = read_grid(spec, policy);
    // A GTX grid holds heights of a reference surface (a geoid) above the ellipsoid: signed, and
    // their 0 is no coastline, so the viewer opens it on the diverging map, not the topography map
    // its metres crossing 0 would otherwise choose (web/src/view/colormaps.js, defaultColormap).
    if (colormap.empty() && is_gtx_path(spec.path)) colormap = "diverging";
    meta["source"] = grid.path;
    meta["variable"] = grid.variable;
    meta["units"] = grid.units;
    meta["long_name"] = grid.long_name;
    meta["grid"] = {{"rows", grid.rows()}, {"cols", grid.cols()}, {"filled_missing", grid.filled_missing}, {"index", spec.index}};
    // The filled cells, and the outside of a regional grid, are shown as no data (validity_mask.hpp),
    // not as the values made up for them; a planar set's mask maps its plane through its window.
    auto attach_mask = [&](std::optional<ValidityMask::PlaneWindow> window) {
      if (!ValidityMask::needed_for(grid)) return;
      std::optional<ValidityMask> mask = ValidityMask::from_grid(grid);
      if (!mask) {
        std::fprintf(stderr, "lodglobe build: note: the grid's %zu missing cells (and any outside of a regional grid) are filled "
                     "and shown as data: its no-data mask is not stored (more than %u rows or columns, or more than %zu runs)\n",
                     grid.filled_missing, ValidityMask::kMaxSide, ValidityMask::kMaxRuns);
        return;
      }
      mask->plane = window;
      meta["mask"] = mask->to_json();
      no_data = std::move(mask);
    };
    if (a.icosphere >= 0) {
      mesh = make_icosphere(a.icosphere);
      if (a.sampling != "bilinear" && a.sampling != "nearest")
        throw InputError("--sampling must be bilinear or nearest (got '" + a.sampling + "')");
      mesh.values = sample_grid(grid, mesh.positions, a.sampling == "nearest");
      meta["mesh"] = {{"kind", "icosphere"}, {"level", a.icosphere}};
      attach_mask(std::nullopt);
    } else {
      if (a.planar < 4) throw InputError("--planar-random needs at least 4 points (got " + std::to_string(a.planar) + ")");
      mesh = make_planar_random(size_t(a.planar), a.seed);
      const PlanarWindow w = a.window.empty() ? PlanarWindow{} : parse_window(a.window);
      mesh.values = sample_window(grid, mesh.positions, w);
      attach_mask(ValidityMask::PlaneWindow{w.lon0, w.lon1, w.lat0, w.lat1});
      meta["mesh"] = {{"kind", "planar-random"}, {"points", a.planar}, {"seed", a.seed}, {"window", {w.lon0, w.lon1, w.lat0, w.lat1}}};
    }
  } else {
    PlyReadOptions o;
    o.property = a.property;
    o.keep_property = a.keep_property;
    if (a.domain == "sphere") o.domain = Domain::sphere;
    else if (a.domain == "plane") o.domain = Domain::plane;
    else if (!a.domain.empty()) throw InputError("--domain must be sphere or plane (got '" + a.domain + "')");
    mesh = read_ply(a.mesh, o);
    meta["source"] = a.mesh;
    meta["variable"] = a.property;
    meta["units"] = "";
    meta["mesh"] = {{"kind", "ply"}};
  }
  if (!colormap.empty()) meta["display"] = {{"colormap", colormap}};
  meta["name"] = a.name.empty() ? std::filesystem::path(a.out).stem().string() : a.name;
  if (!mesh.values.empty()) {
    const auto [lo, hi] = std::minmax_element(mesh.values.begin(), mesh.values.end());
    meta["value_range"] = {*lo, *hi};
  }

  // Positions are quantized once, here, to the grid the stream carries: the builder, the encoder and
  // every decoder then use the same coordinates (codec/FORMAT.md, "Positions").
  // On an icosphere the records name lattice points, so finer positions cost nothing per record,
  // and at level 8 the polygon-of-influence prediction needs them: on the 16-bit grid the snapping
  // moves points by more than the sphere bulges over an edge, and a third of the holes matched
  // neither cavity (ETOPO5 level 8: 2,043,091 bytes at 16 bits, 1,823,239 at 20, 1,821,947 at 21;
  // the base mesh grows by 5.6 KB).
  const int position_bits = a.position_bits_given ? a.position_bits : a.icosphere >= 0 ? 20 : 16;
  const PositionGrid pgrid = stream_grid(mesh.domain, mesh.positions, position_bits);
  snap_positions(mesh.positions, pgrid);
  if (const std::string problem = validate_mesh(mesh); !problem.empty())
    throw InputError("after quantizing positions to " + std::to_string(position_bits) +
                     " bits the mesh is not valid (" + problem + "): use more --position-bits");

  BuildOptions opt;
  opt.k = a.k;
  opt.cost = parse_cost(a.cost);
  opt.refresh = parse_cost_refresh(a.cost_refresh);
  opt.order_bins = a.order_bins;
  opt.threads = a.threads;
  opt.lock_mode = parse_lock_mode(a.locks);
  opt.keep_isovalues = a.isovalues;
  if (no_data && a.no_data_first == "on") {
    opt.has_data = vertex_has_data(mesh, *no_data);
    meta["no_data_first"] = true;
  }
  opt.base_vertices = size_t(a.base_vertices);
  if (!a.unlock_below.empty()) {
    const std::string& u = a.unlock_below;
    const bool factor = u.back() == 'x';
    const std::string number = factor ? u.substr(0, u.size() - 1) : u;
    size_t used = 0;
    double x = -1;
    try {
      x = std::stod(number, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (number.empty() || used != number.size() || !(x >= 0) || !std::isfinite(x) || (!factor && (x != std::floor(x) || x > 1e12)))
      throw InputError("--unlock-below must be a vertex count (e.g. 60000) or a multiple of the locked vertices (e.g. 2x), got '" + u + "'");
    if (x > 0 && a.isovalues.empty() && a.keep_property.empty())
      throw InputError("--unlock-below ends the feature locks, but there are none: give --keep-isovalue or --keep-property");
    if (factor) opt.unlock_below_factor = x;
    else opt.unlock_below = size_t(x);
  }
  const bool tty = !a.quiet && isatty(2);
  const auto tb = std::chrono::steady_clock::now();
  if (tty)
    opt.progress = [tb](size_t done, size_t planned) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
      const double rate = s > 0 ? double(done) / s : 0;
      const double eta = rate > 0 && planned > done ? double(planned - done) / rate : 0;
      std::fprintf(stderr, "\r  removed %zu / %zu  %.0f removals/s  ETA %.0f s   ", done, planned, rate, eta);
    };
  std::fprintf(stderr, "lodglobe build: %zu vertices, %zu triangles (%s), K = %d, cost %s%s\n", mesh.vertex_count(),
               mesh.triangle_count(), to_string(mesh.domain), a.k, a.cost.c_str(),
               opt.refresh == CostRefresh::lazy && opt.cost != CostKind::paper ? " (lazy refresh)" : "");
  BuildStats stats;
  const Hierarchy h = build_hierarchy(mesh, opt, &stats);
  if (tty) std::fprintf(stderr, "\n");
  // No timings in the file: the same input must give the same bytes.
  meta["build"] = {{"removals", stats.removals}, {"locked", stats.locked},
                   {"rejected_attempts", stats.rejected_attempts}, {"rejected_fill", stats.rejected_fill},
                   {"rejected_reach", stats.rejected_reach}, {"rejected_degenerate", stats.rejected_degenerate},
                   {"rejected_gain", stats.rejected_gain}};
  meta["domain"] = to_string(h.domain);
  meta["radius"] = h.radius;
  meta["k"] = h.k;
  meta["cost"] = to_string(h.cost);
  meta["cost_refresh"] = to_string(h.refresh);
  meta["order_bins"] = a.order_bins;
  meta["locks"] = {{"mode", to_string(h.lock_mode)}, {"isovalues", h.keep_isovalues},
                   {"mask", !mesh.keep.empty()}, {"locked", stats.locked}, {"unlock_below", h.unlock_below}};
  LodWriteOptions wo;
  wo.stream.chunk_records = a.chunk_records;
  wo.stream.max_error = a.max_error;
  if (a.value_step < 0) throw InputError("--value-step must be positive");
  wo.stream.value_step = a.value_step;
  wo.curve_points = a.curve_points;
  // Icosphere samples are lattice points: records then name them by rank (FORMAT.md).
  if (a.icosphere >= 0 && LatticePoints::grid_supported(pgrid)) wo.stream.lattice_level = a.icosphere;
  const auto te = std::chrono::steady_clock::now();
  if (tty)
    wo.stream.progress = [te](uint64_t done, uint64_t total) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - te).count();
      std::fprintf(stderr, "\r  encoded %llu / %llu records  %.0f records/s   ", (unsigned long long)done,
                   (unsigned long long)total, s > 0 ? double(done) / s : 0.0);
    };
  const LodWriteResult w = write_lod(a.out, h, mesh, pgrid, meta, wo);
  if (tty) std::fprintf(stderr, "\n");
  const double encode_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - te).count();
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("built %s: n = %zu, m = %zu (%zu locked), %zu removals in %.2f s (%.0f removals/s); "
              "stream %.2f s, %llu bytes (base %llu), %.2f bits/record, max final error %g; total %.2f s, peak memory %.0f MiB\n",
              a.out.c_str(), h.n(), h.m(), stats.locked, stats.removals, stats.seconds,
              stats.seconds > 0 ? double(stats.removals) / stats.seconds : 0.0, encode_s,
              (unsigned long long)w.bytes, (unsigned long long)w.base_bytes,
              h.removal_count() ? 8.0 * double(w.bytes - w.base_bytes) / double(h.removal_count()) : 0.0,
              w.stream.max_final_error, total, peak_rss_mib());
  return 0;
}

}  // namespace

Run add_build(CLI::App& app) {
  auto a = std::make_shared<BuildArgs>();
  CLI::App* c = app.add_subcommand("build", "Build a hierarchy from a grid sampled on a mesh, or from a PLY mesh");
  c->add_option("--grid", a->grid, "lat/lon grid: a netCDF FILE[:VARIABLE[:INDEX[,INDEX...]]] or a GTX FILE.gtx (geoid heights)");
  c->add_option("--icosphere", a->icosphere, "sample the grid on an icosphere of this level (0..11)");
  c->add_option("--planar-random", a->planar, "sample the grid on N random points in a square, Delaunay-triangulated");
  c->add_option("--window", a->window, "lon/lat window for --planar-random: LON0,LON1,LAT0,LAT1 (default the globe)");
  c->add_option("--seed", a->seed, "random seed for --planar-random");
  c->add_option("--mesh", a->mesh, "PLY mesh with a per-vertex scalar");
  c->add_option("--property", a->property, "the PLY vertex property holding the scalar (default value)");
  c->add_option("--keep-property", a->keep_property, "PLY vertex property; non-zero marks vertices to keep");
  c->add_option("--domain", a->domain, "sphere or plane (default: detected from the PLY positions)");
  c->add_option("--out", a->out, "output hierarchy file (.lod)");
  c->add_option("--name", a->name, "data set name (default: the output file's stem)");
  c->add_option("--k", a->k, "localization: the K-ring of each local problem (1..8, default 2)");
  c->add_option("--cost", a->cost, "removal order: paper (formula 1), detail (|b|) or l2 (exact L2 error)");
  c->add_option("--cost-refresh", a->cost_refresh,
                "detail and l2: eager (every changed cost at once: the exact greedy order) or lazy (stale costs "
                "recomputed when they reach the top: about 3x faster, the same errors measured)");
  c->add_option("--threads", a->threads,
                "threads for the cost refreshes of --cost detail and l2 (default 0: every core); the result does not "
                "depend on it");
  c->add_option("--order-bins", a->order_bins,
                "costs within 2^(1/B) of each other are removed in a spatial order, so consecutive records lie close "
                "together and cost fewer bits (default 1; 0: exact cost order, the paper's)");
  c->add_option("--keep-isovalue", a->isovalues, "keep vertices whose 1-ring crosses this value (repeatable; 0 = coastlines)");
  c->add_option("--locks", a->locks, "strict (locked vertices are never removed) or tiered (removed after all others)");
  c->add_option("--unlock-below", a->unlock_below,
                "N or Fx: the feature locks hold while the mesh has more than N vertices (Fx: F times the locked "
                "ones), then every vertex competes by cost (default: to the end); with tiered locks, a small base "
                "that is not the features alone");
  c->add_option("--base-vertices", a->base_vertices, "stop at this many vertices (default: as few as allowed)");
  c->add_option("--max-missing", a->max_missing, "refuse grids with a larger fraction of missing cells (default 0.5)");
  c->add_option("--no-data-first", a->no_data_first,
                "on (default) or off: with a grid's missing cells (shown as no data), scale each removal's cost by the "
                "share of data around the vertex, so the meshes spend their vertices where there is data");
  c->add_option("--colormap", a->colormap,
                "the colour map the viewer opens the data set with: topography, sequential or diverging (default: "
                "diverging for a GTX grid, else the viewer's choice: topography for metres crossing 0, sequential "
                "otherwise)");
  c->add_option("--sampling", a->sampling, "grid on an icosphere: bilinear (default) or nearest (integer data stay integers)");
  CLI::Option* bits = c->add_option("--position-bits", a->position_bits, "position quantization, bits per axis (8..24 as float precision allows: 22 on the sphere; default 20 with --icosphere, else 16)");
  c->add_option("--max-error", a->max_error, "bound on the final values' error, in their units (default: lossless)");
  c->add_flag("--lossless", a->lossless, "exact integers (ETOPO5's metres), otherwise within 1e-6 of the range (the default)");
  c->add_option("--value-step", a->value_step, "quantization step of base values and details (default: the error bound)");
  c->add_option("--chunk-records", a->chunk_records, "records per chunk (default 4096)");
  c->add_option("--curve-points", a->curve_points, "points of the error curve in the metadata (default 30, 0 = none)");
  c->add_flag("--quiet", a->quiet, "no progress output");
  return [a, bits] {
    a->position_bits_given = bits->count() > 0;
    return run_build(*a);
  };
}

}  // namespace lodglobe::cli
