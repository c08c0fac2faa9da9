// `lodglobe extract` (the mesh at a chosen resolution) and `lodglobe info` (what a file holds).
#include <cmath>
#include <cstdio>

#include "commands.hpp"
#include "lodglobe/hierarchy_file.hpp"
#include "lodglobe/ply.hpp"
#include "lodglobe/refiner.hpp"

namespace lodglobe::cli {

namespace {

struct ExtractArgs {
  std::string file, out;
  long long vertices = -1;
  double fraction = -1;
  bool subsample = false, ascii = false;
};

int run_extract(const ExtractArgs& a) {
  if (a.out.empty()) throw InputError("--out FILE.ply is required");
  if ((a.vertices >= 0) == (a.fraction >= 0)) throw InputError("give exactly one of --vertices N or --fraction F");
  const HierarchyFile f = read_hierarchy_file(a.file);
  const Hierarchy& h = f.hierarchy;
  long long n = a.vertices;
  if (a.fraction >= 0) {
    if (!(a.fraction <= 1)) throw InputError("--fraction must be in [0, 1]");
    n = std::max<long long>((long long)h.m(), std::llround(a.fraction * double(h.n())));
  }
  if (n < (long long)h.m() || n > (long long)h.n())
    throw InputError("--vertices " + std::to_string(n) + " is out of range for " + a.file + ": valid is " +
                     std::to_string(h.m()) + " (base) to " + std::to_string(h.n()) + " (full)");
  ScalarMesh m = a.subsample ? subsample(h, size_t(n)) : reconstruct(h, size_t(n));
  PlyWriteOptions o;
  o.binary = !a.ascii;
  write_ply(a.out, m, o);
  std::printf("wrote %s: %zu vertices, %zu triangles (%s)\n", a.out.c_str(), m.vertex_count(), m.triangle_count(),
              a.subsample ? "sub-sampled original values" : "L2 approximation");
  return 0;
}

struct InfoArgs {
  std::string file;
  bool json = false;
};

int run_info(const InfoArgs& a) {
  const HierarchyFile f = read_hierarchy_file(a.file);
  const Hierarchy& h = f.hierarchy;
  if (a.json) {
    std::printf("%s\n", f.metadata.dump(2).c_str());
    return 0;
  }
  const auto& md = f.metadata;
  auto str = [&](const char* k) { return md.contains(k) && md[k].is_string() ? md[k].get<std::string>() : std::string("-"); };
  std::printf("%s\n", a.file.c_str());
  std::printf("  name        %s\n", str("name").c_str());
  std::printf("  source      %s  variable %s  units %s\n", str("source").c_str(), str("variable").c_str(), str("units").c_str());
  std::printf("  domain      %s (radius %.0f)\n", to_string(h.domain), h.radius);
  std::printf("  vertices    n = %zu (full), m = %zu (base), %zu removals\n", h.n(), h.m(), h.removal_count());
  std::printf("  method      K = %d, cost %s, locks %s", h.k, to_string(h.cost), to_string(h.lock_mode));
  for (double v : h.keep_isovalues) std::printf(", keep isovalue %g", v);
  std::printf("\n");
  if (md.contains("value_range"))
    std::printf("  values      %g .. %g\n", md["value_range"][0].get<double>(), md["value_range"][1].get<double>());
  if (md.contains("build"))
    std::printf("  built by    lodglobe %s: %s\n", str("lodglobe_version").c_str(), str("command").c_str());
  return 0;
}

}  // namespace

Run add_extract(CLI::App& app) {
  auto a = std::make_shared<ExtractArgs>();
  CLI::App* c = app.add_subcommand("extract", "Write the mesh at a chosen resolution");
  c->add_option("file", a->file, "hierarchy file (.lod)")->required();
  c->add_option("--vertices", a->vertices, "vertex count, between the base size m and the full size n");
  c->add_option("--fraction", a->fraction, "vertex count as a fraction of n");
  c->add_option("--out", a->out, "output PLY file (float property 'value')");
  c->add_flag("--subsample", a->subsample, "same mesh, original values at its vertices (for comparison)");
  c->add_flag("--ascii", a->ascii, "ASCII PLY instead of binary");
  return [a] { return run_extract(*a); };
}

Run add_info(CLI::App& app) {
  auto a = std::make_shared<InfoArgs>();
  CLI::App* c = app.add_subcommand("info", "Describe a hierarchy file");
  c->add_option("file", a->file, "hierarchy file (.lod)")->required();
  c->add_flag("--json", a->json, "print the metadata as JSON");
  return [a] { return run_info(*a); };
}

}  // namespace lodglobe::cli
