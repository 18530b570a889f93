// chainsim: ensemble simulator of vertical granular chains. The CLI lives in cli.cpp;
// `chainsim bench` is the chainsim-bench binary beside this one (src/bench/).
#include <cstring>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/process.hpp"

int main(int argc, char** argv) {
  chainsim::guard_standard_streams();  // before anything is opened or written
  if (argc > 1 && std::strcmp(argv[1], "bench") == 0) return chainsim::forward_to_bench(argc, argv);
  return chainsim::cli_main(argc, argv);
}
