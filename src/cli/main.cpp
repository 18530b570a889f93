// chainsim: ensemble simulator of vertical granular chains. The CLI lives in cli.cpp.
#include "cli/cli.hpp"

int main(int argc, char** argv) { return chainsim::cli_main(argc, argv); }
