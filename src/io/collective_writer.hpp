// The collective writer (MPI builds): one results file written by every rank of a communicator
// at once (parallel HDF5).
#pragma once

#include "chainsim_config.hpp"
#if CHAINSIM_ENABLE_MPI

#include <mpi.h>

#include <string>

#include "ensemble/results.hpp"
#include "io/hdf5_file.hpp"  // FileShare, FileError

namespace chainsim {

// Collective over `comm`: every rank calls it with its own rows (`local`: the tables already
// N_max wide; the root attributes, observers, snapshot times and checkpoint.samples_done the same
// on every rank). Checkpoint blobs are each rank's own; the file lists them in rank order. Writes
// `staging` (every rank writes its rows; the variable-length strings, which parallel HDF5 cannot
// write, are gathered to rank 0 and written there after the collective close), then rank 0
// renames it to `path`. A failure found alike on every rank (bad shapes, cannot create the file,
// the rename) throws the same FileError on every rank with `staging` removed; one inside a
// collective HDF5 call, where the other ranks could wait forever, removes `staging` and aborts
// the job (MPI_Abort on `comm`).
void write_results_collective(const RunResults& local, const FileShare& share, const std::string& path,
                              const std::string& staging, MPI_Comm comm);

// Collective over `comm`: the error of the lowest rank that has one (with "(rank N)" where that
// is not rank 0), on every rank; empty when no rank has one. The writer's steps agree through it,
// and parallel/world.hpp's mpi::agree over MPI_COMM_WORLD.
std::string agree_on_error(MPI_Comm comm, const std::string& error);

}  // namespace chainsim

#endif  // CHAINSIM_ENABLE_MPI
