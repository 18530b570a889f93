// Inside src/io: the results reader, in this process (read_results runs it in a child).
#pragma once

#include <string>

#include "ensemble/results.hpp"

namespace chainsim {

// Reads a results file as the schema lays it out; throws h5::Failure (no path prefix). Call it
// with HDF5's error printing silenced.
RunResults read_file(const std::string& path);

}  // namespace chainsim
