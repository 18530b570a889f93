// The readers of the files a scene names (see scene_files.hpp).
#include "io/scene_files.hpp"

#include <string>

#include "io/hdf5_file.hpp"
#include "io/profile_file.hpp"

namespace chainsim {
namespace {

// initial.file: member 0's last snapshot of a chainsim output.
LastSnapshot last_snapshot_of(const RunResults& results) {
  LastSnapshot last;
  last.members = results.member_count(), last.snapshots = results.snapshot_request.size();
  if (last.members == 0 || last.snapshots == 0) return last;
  const std::size_t k = last.snapshots, width = results.snapshot_velocity.size() / (last.members * k);  // N_max
  const std::size_t grains = std::size_t(results.members.grains[0]), from = (k - 1) * width;
  last.time = results.snapshot_request[k - 1];
  last.velocity.assign(results.snapshot_velocity.begin() + from, results.snapshot_velocity.begin() + from + grains);
  last.displacement.assign(results.snapshot_displacement.begin() + from,
                           results.snapshot_displacement.begin() + from + grains);
  return last;
}

}  // namespace

SceneFiles scene_file_readers() {
  SceneFiles files;
  files.profile = [](const std::string& path) {
    try {
      return read_profile_file(path);
    } catch (const FileError& e) {
      throw SceneFileError(e.what());
    }
  };
  files.last_snapshot = [](const std::string& path) {
    try {
      return last_snapshot_of(read_results(path));
    } catch (const FileError& e) {
      throw SceneFileError(e.what());
    }
  };
  files.state_columns = read_state_columns;
  return files;
}

}  // namespace chainsim
