#include "cli/plots.hpp"

#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>

#include <filesystem>
#include <stdexcept>

#include "analysis/analysis.hpp"
#include "chainsim_config.hpp"
#include "common/process.hpp"
#include "common/share_files.hpp"
#include "io/hdf5_file.hpp"

extern char** environ;

namespace chainsim {

void run_plot_script(const std::string& script, const std::vector<std::string>& args) {
  std::string python = CHAINSIM_PYTHON;
  if (python.empty()) python = "/usr/bin/python3";
  std::vector<std::string> all = {python, share_file(script)};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  int status = 0;
  drop_broken_streams();
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0 || waitpid(pid, &status, 0) < 0 ||
      !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(fmt::format("the plot failed ({} {})", python, all[1]));
}

void plot_run(const std::string& h5, const std::string& dir) {
  std::filesystem::create_directories(dir);
  run_plot_script("plot_paper.py", {h5, dir});
}

void analyze_and_plot(const std::string& h5, const std::string& dir) {
  write_analysis(analyze(read_results(h5), AnalysisOptions{}), h5);
  plot_run(h5, dir);
}

}  // namespace chainsim
