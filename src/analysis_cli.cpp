// Placeholder until the analysis module lands: `chainsim analyze` (see src/analysis.cpp).
#include "commands.hpp"

namespace chainsim {
void register_analyze_command(CLI::App&, std::function<int()>&) {}
}  // namespace chainsim
