// The subcommands of the `lodglobe` executable. Each registers its flags on the CLI11 app and
// returns the function that runs it; main.cpp turns InputError into one line on stderr and exit 2.
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace lodglobe::cli {

using Run = std::function<int()>;

Run add_build(CLI::App& app);
Run add_extract(CLI::App& app);
Run add_info(CLI::App& app);
Run add_serve(CLI::App& app);

// The command line as typed, for the metadata of what it builds.
extern std::string g_command_line;

}  // namespace lodglobe::cli
