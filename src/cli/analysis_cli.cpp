// `chainsim analyze FILE.h5 [--json] [--window A:B] [--no-write]`: the power-law analysis of a run
// (src/analysis/analysis.hpp, depth.hpp), printed as tables or JSON and stored in the file under /analysis.
#include <iostream>
#include <memory>

#include "analysis/analysis.hpp"
#include "cli/commands.hpp"
#include "cli/plots.hpp"
#include "io/hdf5_file.hpp"

namespace chainsim {

void register_analyze_command(CLI::App& app, std::function<int()>& action) {
  struct Args {
    std::string file, window, plot;
    bool json = false, no_write = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "analyze",
      "power laws of the leading peak and the signal properties in depth, regimes, the asymptotic exponent, the "
      "properties at fixed depths against the kick; writes /analysis");
  cmd->add_option("file", args->file, "HDF5 file written by chainsim run")->required();
  cmd->add_flag("--json", args->json, "print JSON instead of tables");
  cmd->add_option("--window", args->window,
                  "depth window N_MIN:N_MAX of the fits (default 20:1500, clipped to the depth the leading "
                  "peak reached; local exponents over octaves from N_MIN)");
  cmd->add_flag("--no-write", args->no_write, "do not store the results in the file under /analysis");
  cmd->add_option("--plot", args->plot, "then draw the paper's figures into this folder (share/chainsim/plot_paper.py)")
      ->excludes("--no-write");
  cmd->callback([&action, args]() {
    action = [args]() {
      AnalysisOptions options;
      if (!args->window.empty()) options = parse_window(args->window, options);
      const Analysis a = analyze(read_results(args->file), options);
      if (args->json)
        std::cout << analysis_json(a) << "\n";
      else
        print_analysis(a, std::cout);
      if (!args->no_write) write_analysis(a, args->file);
      if (!args->plot.empty()) plot_run(args->file, args->plot);
      return 0;
    };
  });
}

}  // namespace chainsim
