// `chainsim analyze FILE.h5 [--json] [--window A:B] [--no-write]`: the power-law analysis of a run
// (src/analysis/analysis.hpp, depth.hpp), printed as tables or JSON and stored in the file under /analysis.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <optional>

#include "analysis/analysis.hpp"
#include "cli/commands.hpp"
#include "cli/plots.hpp"
#include "common/process.hpp"
#include "io/hdf5_file.hpp"
#include "io/output_files.hpp"
#include "io/posix_files.hpp"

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
      const std::string& file = args->file;
      // A run's checkpoint belongs to the run: analysed, never rewritten (the run replaces it).
      const bool checkpoint = file.size() > 8 && file.compare(file.size() - 8, 8, ".partial") == 0;
      const bool write = !args->no_write && !checkpoint;
      if (write && name_kind(file) == NameKind::Link)
        throw OutputRefused(fmt::format(
            "{}: is a symbolic link: analyze replaces the file it names; give the file itself or --no-write", file));
      if (checkpoint && !args->no_write)
        print_or_drop(stderr, "chainsim: {} is a run's checkpoint: analysed, /analysis not written\n", file);
      // One lock from the read to the rewrite: a run that finished in between would otherwise get
      // the analysis of the file it replaced.
      std::optional<FileLock> lock;
      if (write) lock.emplace(file, "", "wait for it to end, then analyze");
      const Analysis a = analyze(read_results(file), options);
      if (args->json)
        std::cout << analysis_json(a) << "\n";
      else
        print_analysis(a, std::cout);
      if (write) write_analysis_held(a, file);
      lock.reset();
      if (!args->plot.empty()) plot_run(args->file, args->plot);
      return 0;
    };
  });
}

}  // namespace chainsim
