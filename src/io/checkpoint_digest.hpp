// Checksums of a checkpoint: crc32 of each blob, and a digest of everything else a resume takes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "ensemble/results.hpp"

namespace chainsim {

// zlib's crc32 of n bytes (0 for none).
std::uint32_t crc_of(const void* p, std::size_t n);

// (item, digest) in a fixed order: the scene, every dataset of the schema but the blobs, and the
// run loop's own numbers.
using Digest = std::vector<std::pair<std::string, std::uint64_t>>;

// `rows`: the file row of each of r's members (null: row j is member j); `lead`: this process
// adds the items that are not per member; `blob_names`: every blob name of the file. The sums of
// every rank's digests (mod 2^64) are the serial writer's.
Digest resume_digest(const RunResults& r, const std::vector<std::size_t>* rows, bool lead,
                     const std::vector<std::string>& blob_names);

}  // namespace chainsim
