// Subcommands defined outside cli.cpp (each in its own file beside it).
// Each adds itself to the CLI11 app and, when chosen on the command line, sets `action` to the function that runs it
// (called inside Kokkos' scope). Errors: throw SceneError / std::invalid_argument for bad input (exit 2), anything else
// exit 1.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace chainsim {

void register_analyze_command(CLI::App& app, std::function<int()>& action);  // analysis_cli.cpp
void register_bench_command(CLI::App& app, std::function<int()>& action);    // bench_forward.cpp
void register_tradeoff_command(CLI::App& app, std::function<int()>& action); // tradeoff.cpp
void register_schema_command(CLI::App& app, std::function<int()>& action);   // schema_cli.cpp
void register_import_pulsedyn_command(CLI::App& app, std::function<int()>& action);  // pulsedyn_cli.cpp

// `chainsim bench ARGS` (main.cpp, before any parsing): execs chainsim-bench ARGS from beside this binary.
int forward_to_bench(int argc, char** argv);  // bench_forward.cpp

}  // namespace chainsim
