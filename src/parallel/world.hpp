// This process's place in MPI_COMM_WORLD (MPI builds only): its rank, the number of ranks, and
// the agreement on an error that every rank must learn.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <string>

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

// Collective over MPI_COMM_WORLD: the error of the lowest rank that has one (with "(rank N)"
// where that is not rank 0), on every rank; empty when no rank has one.
inline std::string agree(const std::string& error) {
  const int me = rank(), n = size();
  int mine = error.empty() ? n : me, first = n;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first == n) return {};
  int len = me == first ? int(std::min<std::size_t>(error.size(), 4096)) : 0;
  MPI_Bcast(&len, 1, MPI_INT, first, MPI_COMM_WORLD);
  std::string msg = me == first ? error.substr(0, std::size_t(len)) : std::string(std::size_t(len), '\0');
  MPI_Bcast(msg.data(), len, MPI_CHAR, first, MPI_COMM_WORLD);
  return first == 0 ? msg : msg + " (rank " + std::to_string(first) + ")";
}

}  // namespace chainsim::mpi
