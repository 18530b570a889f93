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

// MPI builds: one file written by every rank of MPI_COMM_WORLD at once (parallel HDF5). Each rank
// passes its members as rows of the file; the result is the file a single process would write.
struct FileShare {
  std::size_t members = 0;          // M, the rows of the whole file
  std::size_t grains = 0;           // N_max of the whole file (the columns of /peaks, /pulse, /snapshots)
  std::vector<std::size_t> rows;    // the file row of each of this rank's members, ascending
};

// Collective: every rank calls it with its own rows (`local`: the tables already N_max wide; the
// root attributes, observers, snapshot times and checkpoint.samples_done the same on every rank).
// Checkpoint blobs are each rank's own; the file lists them in rank order. Writes `staging`
// (every rank writes its rows; the variable-length strings, which parallel HDF5 cannot write,
// are gathered to rank 0 and written there after the collective close), then rank 0 renames it to
// `path`. A failure found alike on every rank (bad shapes, cannot create the file, the rename)
// throws the same FileError on every rank with `staging` removed; one inside a collective HDF5
// call, where the other ranks could wait forever, removes `staging` and aborts the job (MPI_Abort).
void write_results_collective(const RunResults& local, const FileShare& share, const std::string& path,
                              const std::string& staging);

#if CHAINSIM_ENABLE_MPI
// Collective over MPI_COMM_WORLD: the error of the lowest rank that has one (with "(rank N)"
// where that is not rank 0), on every rank; empty when no rank has one.
std::string agree(const std::string& error);
#endif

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
