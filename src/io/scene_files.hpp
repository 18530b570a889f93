// The readers of the files a scene names, for a run (model/scene_files.hpp says what each gives):
// a grain profile and a results file read from HDF5 in a child process (profile_file.hpp,
// read_results), a state read from text (model/state_file.hpp).
#pragma once

#include "model/scene_files.hpp"

namespace chainsim {

SceneFiles scene_file_readers();

}  // namespace chainsim
