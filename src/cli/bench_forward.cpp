// `chainsim bench ARGS`: runs chainsim-bench ARGS, the bench's own binary beside this one, in
// this process (exec). Registered with CLI11 only so that `chainsim --help` lists it.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "common/share_files.hpp"

namespace chainsim {

void register_bench_command(CLI::App& app, std::function<int()>&) {
  app.add_subcommand("bench",
                     "kernel throughput against plain C++ loops: runs chainsim-bench (see chainsim-bench --help)")
      ->allow_extras();
}

int forward_to_bench(int argc, char** argv) {
  std::string bench;
  try {
    bench = (own_executable().parent_path() / "chainsim-bench").string();
  } catch (const std::exception& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 1;
  }
  std::vector<char*> args{bench.data()};
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(bench.c_str(), args.data());
  std::cerr << "chainsim: error: cannot run " << bench << ": " << std::strerror(errno) << "\n";
  return 1;
}

}  // namespace chainsim
