// Inside src/io: the one results writer, walking the schema, for the serial and the collective file.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ensemble/results.hpp"
#include "io/checkpoint_digest.hpp"
#include "io/results_schema.hpp"

namespace chainsim {

// What of the file this process writes. The serial writer: all of it. An MPI rank (the collective
// writer): its members' rows, what is not per member where it is the lead (rank 0), and its own
// checkpoint blobs; variable-length string datasets it only creates (parallel HDF5 cannot write
// their values: rank 0 writes them after the collective close).
struct Part {
  bool parallel = false;
  bool lead = true;
  schema::Extents extents;                      // of the file (M, N_max, the blob count)
  hid_t xfer = H5P_DEFAULT;                     // collective transfers (parallel)
  std::vector<hsize_t> blob_sizes;              // every checkpoint blob of the file, in order
  std::vector<const unsigned char*> blob_data;  // its bytes where this process writes it, else null
  std::vector<std::uint32_t> blob_crc;          // crc32 of every blob, in order
  Digest digest;                                // of what a resume takes (resume_digest)
  // Parallel: writes this rank's rows of a per-member dataset of `dims` (collective).
  std::function<void(hid_t dset, hid_t space, const std::vector<hsize_t>& dims, hid_t mem_type, const void* data,
                     const std::string& name)>
      write_rows;
};

// Writes `count` elements of `data` shaped `mem_dims` to the selection already made in `space`
// (a process with nothing to write still takes part in a collective transfer, with count 0).
void write_selected(hid_t dset, hid_t space, const std::vector<hsize_t>& mem_dims, hsize_t count, hid_t mem_type,
                    const void* data, hid_t xfer, const std::string& name);

// The whole file at `path` through `fapl`. `image`: for an in-memory file, its bytes, taken
// before the close. Throws h5::Failure.
void write_file(const RunResults& r, const std::string& path, const Part& part, hid_t fapl,
                std::vector<unsigned char>* image = nullptr);

}  // namespace chainsim
