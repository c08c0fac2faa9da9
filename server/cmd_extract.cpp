// `lodglobe extract` (the mesh at a chosen resolution) and `lodglobe info` (what a file holds).
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "lodglobe/validity_mask.hpp"
#include "lodglobe/lod_dataset.hpp"
#include "lodglobe/lod_file.hpp"
#include "lodglobe/mesh_formats.hpp"

namespace lodglobe::cli {

namespace {

struct ExtractArgs {
  std::string file, out, format;
  long long vertices = -1;
  double fraction = -1, error = -1;
  bool subsample = false, ascii = false;
  int draco_speed = 0;
  bool draco_speed_given = false;  // otherwise the format's default
  int threads = 2;
};

int run_extract(const ExtractArgs& a) {
  if (a.out.empty()) throw InputError("--out FILE is required (.ply, .drc, .glb or .json; or give --format)");
  // The format from --format, else from the file's extension.
  std::string fmt = a.format;
  if (fmt.empty()) {
    const std::string ext = std::filesystem::path(a.out).extension().string();
    if (ext == ".ply" || ext == ".drc" || ext == ".glb" || ext == ".json") fmt = ext.substr(1);
    else throw InputError("cannot tell the format from '" + a.out + "': use a .ply, .drc, .glb or .json name, or --format ply|drc|glb|glb-raw|json");
  }
  const MeshFormat format = parse_mesh_format(fmt);
  if (int(a.vertices >= 0) + int(a.fraction >= 0) + int(a.error >= 0) != 1)
    throw InputError("give exactly one of --vertices N, --fraction F or --error E");
  if (a.threads != 1 && a.threads != 2)
    throw InputError("--threads " + std::to_string(a.threads) + " is not supported: give 1 (one thread) or 2 (the values synthesised on a second thread)");
  const LodDataset d = LodDataset::open(a.file);
  long long n = a.vertices;
  if (a.fraction >= 0) {
    if (!(a.fraction <= 1)) throw InputError("--fraction must be in [0, 1]");
    n = std::max<long long>((long long)d.m(), std::llround(a.fraction * double(d.n())));
  }
  if (a.error >= 0) n = (long long)d.vertices_for_error(a.error);
  if (n < (long long)d.m() || n > (long long)d.n())
    throw InputError("--vertices " + std::to_string(n) + " is out of range for " + a.file + ": valid is " +
                     std::to_string(d.m()) + " (base) to " + std::to_string(d.n()) + " (full)");
  const bool two = a.threads == 2;
  const ScalarMesh m = a.subsample ? d.subsample_at(uint64_t(n), two) : d.mesh_at(uint64_t(n), two);
  MeshFormatOptions o;
  o.ascii_ply = a.ascii;
  o.no_data = d.mask() ? &*d.mask() : nullptr;  // every format flags the vertices where the source had no data
  if (a.ascii && format != MeshFormat::ply) throw InputError("--ascii applies to PLY only");
  if (a.draco_speed_given) {
    if (format != MeshFormat::drc && format != MeshFormat::glb) throw InputError("--draco-speed applies to drc and glb only");
    if (a.draco_speed < 0 || a.draco_speed > 10) throw InputError("--draco-speed " + std::to_string(a.draco_speed) + " is out of range: use 0 (smallest) .. 10 (fastest)");
    o.draco_speed = a.draco_speed;
  }
  const std::vector<uint8_t> bytes = encode_mesh(m, format, o);
  write_file_atomically(a.out, bytes);
  std::printf("wrote %s (%s, %zu bytes): %zu vertices, %zu triangles (%s)\n", a.out.c_str(), to_string(format),
              bytes.size(), m.vertex_count(), m.triangle_count(),
              a.subsample ? "sub-sampled final values" : "L2 approximation");
  return 0;
}

struct InfoArgs {
  std::string file;
  bool json = false;
};

int print_info(const InfoArgs& a, const LodFile& f);

int run_info(const InfoArgs& a) {
  const LodFile f = LodFile::open(a.file);
  try {
    return print_info(a, f);
  } catch (const nlohmann::json::exception& e) {
    // The container is valid (its CRCs match) but a descriptive field has an unexpected type.
    throw InputError(a.file + ": a metadata field has an unexpected type (" + e.what() + ")");
  }
}

int print_info(const InfoArgs& a, const LodFile& f) {
  const auto& md = f.metadata();
  if (a.json) {
    std::printf("%s\n", md.dump(2).c_str());
    return 0;
  }
  auto str = [&](const char* k) { return md.contains(k) && md[k].is_string() ? md[k].get<std::string>() : std::string("-"); };
  auto num = [&](const nlohmann::json& j, const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN; };
  std::printf("%s  (%zu bytes, format version %u)\n", a.file.c_str(), f.bytes().size(), kLodFormatVersion);
  std::printf("  name        %s\n", str("name").c_str());
  std::printf("  source      %s  variable %s  units %s\n", str("source").c_str(), str("variable").c_str(), str("units").c_str());
  std::printf("  domain      %s (radius %.0f)\n", str("domain").c_str(), num(md, "radius"));
  std::printf("  vertices    n = %llu (full), m = %llu (base), %llu records in %zu chunks (+ final corrections)\n",
              (unsigned long long)f.n(), (unsigned long long)f.m(), (unsigned long long)f.record_count(), f.chunk_count() - 1);
  std::printf("  method      K = %s, cost %s", md.contains("k") ? md["k"].dump().c_str() : "-", str("cost").c_str());
  if (md.value("cost_refresh", std::string()) == "lazy") std::printf(" (lazy refresh)");
  if (md.contains("locks") && md["locks"].is_object()) {
    std::printf(", locks %s", md["locks"].value("mode", std::string("-")).c_str());
    if (const uint64_t u = md["locks"].value("unlock_below", uint64_t(0)); u > 0)
      std::printf(" (unlocked below %llu vertices)", static_cast<unsigned long long>(u));
    if (md["locks"].contains("isovalues"))
      for (const auto& v : md["locks"]["isovalues"]) std::printf(", keep isovalue %g", v.get<double>());
  }
  std::printf("\n");
  if (md.contains("values") && md["values"].is_object())
    std::printf("  values      %g .. %g (mean %g, std %g)\n", num(md["values"], "min"), num(md["values"], "max"),
                num(md["values"], "mean"), num(md["values"], "std"));
  if (md.contains("display") && md["display"].is_object() && md["display"].contains("colormap") &&
      md["display"]["colormap"].is_string())
    std::printf("  colour map  %s (the viewer opens it so)\n", md["display"]["colormap"].get<std::string>().c_str());
  if (md.contains("quantization") && md["quantization"].is_object()) {
    const auto& q = md["quantization"];
    std::printf("  precision   positions %g bits (step %.3g), values step %g, %s, measured max error %g\n",
                num(q, "position_bits"), num(q, "position_step"), num(q, "value_step"),
                q.contains("lossless") && q["lossless"].is_boolean() && q["lossless"].get<bool>() ? "lossless" : ("max error " + std::to_string(num(q, "max_error"))).c_str(),
                num(q, "measured_max_error"));
  }
  if (md.contains("mask")) {
    ValidityMask mask;
    try {
      mask = ValidityMask::from_json(md["mask"]);
    } catch (const InputError& e) {
      throw InputError(a.file + ": " + e.what());
    }
    const size_t cells = mask.valid.size(), missing = mask.missing_cells();
    const bool first = md.contains("no_data_first") && md["no_data_first"].is_boolean() && md["no_data_first"].get<bool>();
    std::printf("  no data     %zu of %zu grid cells (%.1f %%) were missing%s: filled for the hierarchy, shown as no data "
                "(mask %u x %u, %g x %g deg)%s\n", missing, cells, 100.0 * double(missing) / double(cells),
                mask.covers_sphere() || mask.plane ? "" : ", and the sphere outside the grid's region",
                mask.cols, mask.rows, mask.dlon, mask.dlat, first ? "; its vertices removed first" : "");
  }
  std::printf("  base mesh   %zu bytes (Draco)\n", f.base_bytes().size());
  if (md.contains("error_curve") && md["error_curve"].is_array() && !md["error_curve"].empty()) {
    std::printf("  error curve (relative L2):");
    int i = 0;
    for (const auto& p : md["error_curve"])
      if (i++ % 6 == 0) std::printf("  %llu: %.3g", (unsigned long long)p.value("vertices", 0ull), num(p, "relative_l2"));
    std::printf("\n");
  }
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
  c->add_option("--error", a->error, "the smallest vertex count whose relative L2 error (error curve) is at most E");
  c->add_option("--out", a->out, "output file: .ply (float property 'value'), .drc, .glb (glTF + Draco) or .json");
  c->add_option("--format", a->format, "ply, drc, glb, glb-raw (glTF without compression) or json (default: from --out)");
  c->add_flag("--subsample", a->subsample, "same mesh, final values at its vertices (plain sub-sampling, for comparison)");
  c->add_flag("--ascii", a->ascii, "ASCII PLY instead of binary");
  c->add_option("--threads", a->threads,
                 "decoding threads: 2 (default) synthesises the values on a second thread while the records are read; 1 decodes on one")
      ->capture_default_str();
  CLI::Option* speed = c->add_option("--draco-speed", a->draco_speed,
                                     "drc and glb: Draco's encoder speed, 0 (smallest) .. 10 (fastest); default 6, as /mesh serves");
  return [a, speed] {
    a->draco_speed_given = speed->count() > 0;
    return run_extract(*a);
  };
}

Run add_info(CLI::App& app) {
  auto a = std::make_shared<InfoArgs>();
  CLI::App* c = app.add_subcommand("info", "Describe a hierarchy file");
  c->add_option("file", a->file, "hierarchy file (.lod)")->required();
  c->add_flag("--json", a->json, "print the metadata as JSON");
  return [a] { return run_info(*a); };
}

}  // namespace lodglobe::cli
