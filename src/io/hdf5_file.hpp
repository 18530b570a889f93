// The results file: HDF5 persistence of a run's RunResults (results.hpp). The layout, dataset by
// dataset, is the schema in results_schema.hpp; analysis/info.hpp summarises one for a reader.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "chainsim_config.hpp"
#include "ensemble/results.hpp"

namespace chainsim {

// Any failure to write or read a results file: a one-line message "PATH: what is wrong".
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Writes the whole file to `staging`, flushes it to the disk, renames it to `path` (atomic
// replace: a reader sees the old file or the new one, never half of one) and flushes the
// directory. The file is built in memory and written with POSIX calls, so a full disk or a size
// limit is one FileError. On failure nothing is left at `staging` and `path` is untouched.
void write_results(const RunResults& r, const std::string& path, const std::string& staging);
void write_results(const RunResults& r, const std::string& path);  // staging: path + ".tmp"

// The same for any bytes (a file built elsewhere in memory, e.g. by `chainsim analyze`).
void replace_file(const std::string& path, const std::string& staging, const std::vector<unsigned char>& bytes);

// Writes the whole file to `partial_path` itself, flushed, with no rename. The `complete`
// attribute is r.complete. On failure the file is removed (if this call created it) and
// FileError is thrown.
void write_results_partial(const RunResults& r, const std::string& partial_path);

// MPI builds: one file written by every rank at once (io/collective_writer.hpp). Each rank passes
// its members as rows of the file; the result is the file a single process would write.
struct FileShare {
  std::size_t members = 0;          // M, the rows of the whole file
  std::size_t grains = 0;           // N_max of the whole file (the columns of /peaks, /pulse, /snapshots)
  std::vector<std::size_t> rows;    // the file row of each of this rank's members, ascending
};

// Reads a file written by write_results or write_results_partial. A missing, unreadable, non-HDF5,
// truncated or corrupt file, or one without the layout above, throws FileError; so does a
// checkpoint whose checksums fail ("PATH: checkpoint blob batch0/r0 fails its checksum: ..."); one
// written before checksums reads with checkpoint.unchecked set. The HDF5 reading happens in a
// child process (read_isolated): a file that crashes libhdf5 throws FileError too.
RunResults read_results(const std::string& path);

// Runs `work` in a forked child process and returns what it returns. For work that makes libhdf5
// read `path`, which a damaged file can make crash or spin: a signal in the child (a CPU limit far
// above any real read ends a stuck one) becomes FileError "PATH: corrupt file (...)"; a FileError
// thrown by `work` is rethrown here with its message. The child must not touch MPI or Kokkos.
std::string read_isolated(const std::string& path, const std::function<std::string()>& work);

}  // namespace chainsim
