// The checkpoint checksums: what a resume takes, digested row by row (see checkpoint_digest.hpp).
//
// A resume takes the device state (the blobs) and everything else of the file as the run's results
// so far, so all of it is checksummed, as attributes of /checkpoint only (complete files keep
// their bytes): `blob_crc32` (crc32 of each blob) and, per item, `checksummed` (its name) and
// `checksums` (its digest). An item's digest is the sum mod 2^64 of the hashes of its rows, each
// hash including the row's file index: a rank holding some rows adds its part, and MPI_Allreduce
// gives the serial writer's value.
#include "io/checkpoint_digest.hpp"

#include <zlib.h>

#include <cstring>
#include <type_traits>
#include <variant>

#include "io/results_schema.hpp"

namespace chainsim {
namespace {

// crc32 and adler32 (zlib) of (row, bytes): 64 bits, and any single flipped bit changes the crc.
std::uint64_t row_hash(std::uint64_t row, const void* p, std::size_t n) {
  unsigned char index[8];
  std::memcpy(index, &row, sizeof index);
  uLong crc = crc32_z(0, index, sizeof index), adler = adler32_z(1, index, sizeof index);
  if (n > 0)
    crc = crc32_z(crc, static_cast<const Bytef*>(p), n), adler = adler32_z(adler, static_cast<const Bytef*>(p), n);
  return (std::uint64_t(crc & 0xffffffffu) << 32) | (adler & 0xffffffffu);
}

}  // namespace

std::uint32_t crc_of(const void* p, std::size_t n) {
  return n ? std::uint32_t(crc32_z(0, static_cast<const Bytef*>(p), n)) : 0;  // crc32(0, NULL, 0) = 0 too
}

Digest resume_digest(const RunResults& r, const std::vector<std::size_t>* rows, bool lead,
                     const std::vector<std::string>& blob_names) {
  using schema::Split;
  Digest digest;
  const schema::Extents e = schema::extents_of(r);
  auto row_of = [&](std::size_t j) -> std::uint64_t { return rows ? (*rows)[j] : j; };
  digest.emplace_back("scene", lead ? row_hash(0, r.scene_text.data(), r.scene_text.size()) : 0);
  for (const schema::Dataset& d : schema::datasets()) {
    if (d.shape == schema::Shape::Blobs) continue;  // blob_crc32 covers them
    if (d.presence->since_0_2 && !d.present(r)) continue;  // absent, and unknown to 0.1's files
    const schema::Field f = d.of(r);
    std::uint64_t sum = 0;
    if (d.split == Split::RankBlobs) {  // the names of every blob of the file, in file order
      for (std::size_t b = 0; b < blob_names.size(); ++b)
        sum += row_hash(b, blob_names[b].data(), blob_names[b].size());
      digest.emplace_back(d.path, lead ? sum : 0);
      continue;
    }
    if (d.split == Split::Lead) {
      const std::size_t bytes = schema::dims(d, e)[0] * schema::element_size(d.element);
      digest.emplace_back(d.path, lead ? row_hash(0, schema::data_of(f), bytes) : 0);
      continue;
    }
    // An absent table digests as 0; the other per-member items of an absent group hash their
    // empty rows (as the checkpoints written before the schema do, so those still verify).
    if (!d.present(r) && d.rank() == 2) {
      digest.emplace_back(d.path, 0);
      continue;
    }
    if (const auto* strings = std::get_if<std::vector<std::string>*>(&f)) {
      for (std::size_t j = 0; j < e.m; ++j) sum += row_hash(row_of(j), (**strings)[j].data(), (**strings)[j].size());
    } else {
      const std::size_t row_bytes = schema::row_elements(d, e) * schema::element_size(d.element);
      const auto* base = static_cast<const unsigned char*>(schema::data_of(f));
      for (std::size_t j = 0; j < e.m; ++j) sum += row_hash(row_of(j), base + j * row_bytes, row_bytes);
    }
    digest.emplace_back(d.path, sum);
  }
  // The run loop's own numbers: where it continues, its totals so far, and that it is unfinished.
  const std::int64_t done = r.checkpoint.samples_done, complete = r.complete;
  unsigned char run[32];
  std::memcpy(run, &done, 8), std::memcpy(run + 8, &r.grain_steps, 8), std::memcpy(run + 16, &r.wall_seconds, 8);
  std::memcpy(run + 24, &complete, 8);
  digest.emplace_back("/checkpoint samples_done, grain_steps, wall_seconds, complete",
                      lead ? row_hash(0, run, sizeof run) : 0);
  return digest;
}

}  // namespace chainsim
