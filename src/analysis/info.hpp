// `chainsim info FILE`: a human-readable summary of a run's results.
#pragma once

#include <iosfwd>

#include "ensemble/results.hpp"

namespace chainsim {

// A compact summary: provenance, members (one table row each) and the observers present.
void print_info(const RunResults& r, std::ostream& os);

}  // namespace chainsim
