// The git revision chainsim was built from (`git describe --always --dirty`, "unknown" outside a
// checkout). Defined in the generated revision.cpp (cmake/revision.cmake), the only file a new
// commit recompiles; the other build options are in chainsim_config.hpp.
#pragma once

namespace chainsim {

const char* git_revision();

}  // namespace chainsim
