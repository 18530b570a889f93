// This process's place in MPI_COMM_WORLD (MPI builds only): its rank, the number of ranks, and
// the agreement on an error that every rank must learn.
#pragma once

#include <mpi.h>

#include <string>

#include "io/collective_writer.hpp"  // agree_on_error

namespace chainsim::mpi {

inline int rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

inline int size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

// Collective over MPI_COMM_WORLD: the error of the lowest rank that has one, on every rank
// (io/collective_writer.hpp's agree_on_error).
inline std::string agree(const std::string& error) { return agree_on_error(MPI_COMM_WORLD, error); }

}  // namespace chainsim::mpi
