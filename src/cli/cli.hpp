#pragma once

namespace chainsim {
// Parses the command line and runs a subcommand; returns the process exit status:
// 0 done, 1 failure while running, 2 bad input, 128 + signal when interrupted.
int cli_main(int argc, char** argv);
}  // namespace chainsim
