// The files a scene names ([chain.profile] file, initial.file, initial.text_file), as the parser
// takes them. The parser itself opens the scene alone; what it names is read by the readers its
// caller gives (io/scene_files.hpp: those of a run), so model/ needs no HDF5, and a parser given
// none (the fuzzer's) refuses each such key as it would a missing file.
#pragma once

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/state_file.hpp"  // StateColumns, StateFileError

namespace chainsim {

// A reader's failure, "PATH: reason" in one line: the parser reports it under the key.
struct SceneFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// [chain.profile] file: an HDF5 file's /mass and /radius, top grain first.
struct ProfileArrays {
  std::vector<double> mass, radius;  // empty where the file has no such dataset
};

// initial.file: the last snapshot of member 0 of a chainsim output.
struct LastSnapshot {
  std::size_t members = 0, snapshots = 0;      // the file's: where either is 0 there is none
  double time = 0;                             // the snapshot's
  std::vector<double> velocity, displacement;  // member 0's grains then
};

// Each reader throws SceneFileError (the text one StateFileError); one not given refuses its key.
struct SceneFiles {
  std::function<ProfileArrays(const std::string& path)> profile;       // [chain.profile] file
  std::function<LastSnapshot(const std::string& path)> last_snapshot;  // initial.file
  std::function<StateColumns(const std::string& path)> state_columns;  // initial.text_file
};

}  // namespace chainsim
