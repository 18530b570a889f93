// Placeholder until the benchmark module lands: `chainsim bench` (see src/bench.cpp).
#include "commands.hpp"

namespace chainsim {
void register_bench_command(CLI::App&, std::function<int()>&) {}
}  // namespace chainsim
