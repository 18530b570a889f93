// A grain profile from a file ([chain.profile] file): HDF5 datasets /mass and /radius, each
// optional, 1-D, numeric, top grain first. Read in a child process (read_isolated), so a damaged
// file is a FileError "PATH: ...", never a crash of the scene's reader.
#pragma once

#include <string>

#include "model/scene_files.hpp"  // ProfileArrays

namespace chainsim {

ProfileArrays read_profile_file(const std::string& path);

}  // namespace chainsim
