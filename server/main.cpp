// lodglobe: build, inspect and extract multiresolution hierarchies of scalar fields.
#include <cstdio>
#include <exception>
#include <map>

#include "commands.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe::cli {
std::string g_command_line;
}

int main(int argc, char** argv) {
  using namespace lodglobe;
  // The program is named "lodglobe" whatever path ran it, so the same input gives the same bytes.
  cli::g_command_line = "lodglobe";
  for (int i = 1; i < argc; ++i) cli::g_command_line += " " + std::string(argv[i]);
  CLI::App app{"lodglobe — level-of-detail scalar fields on the globe (Bonneau & Gerussi 1998)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(LODGLOBE_VERSION));
  std::map<CLI::App*, cli::Run> runs;
  for (auto add : {cli::add_build, cli::add_extract, cli::add_info, cli::add_serve}) {
    const size_t before = app.get_subcommands({}).size();
    cli::Run run = add(app);
    runs[app.get_subcommands({}).at(before)] = std::move(run);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "lodglobe: %s (see `lodglobe --help`)\n", e.what());
    return 2;
  }
  try {
    for (auto& [sub, run] : runs)
      if (sub->parsed()) return run();
  } catch (const InputError& e) {
    std::fprintf(stderr, "lodglobe: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "lodglobe: out of memory\n");
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lodglobe: internal error: %s\n", e.what());
    return 1;
  }
  return 2;
}
