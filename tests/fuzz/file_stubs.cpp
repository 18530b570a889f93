// The fuzzer builds the scene parser alone (cmake/fuzz.sh): the files a scene may name
// ([chain.profile] file, [initial] file) are read by src/io, which it does not link. These stand
// in for the two readers and fail as a missing file does, so the parser's own handling of a
// reader's error (one line naming the key) is what gets fuzzed.
#include "io/hdf5_file.hpp"
#include "io/profile_file.hpp"

namespace chainsim {

RunResults read_results(const std::string& path) {
  throw FileError(path + ": no such file (the fuzzer reads no files)");
}

ProfileArrays read_profile_file(const std::string& path) {
  throw FileError(path + ": no such file (the fuzzer reads no files)");
}

}  // namespace chainsim
