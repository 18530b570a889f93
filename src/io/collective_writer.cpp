// The collective writer (MPI builds): one results file written by every rank at once (parallel HDF5).
#include "io/collective_writer.hpp"
#if CHAINSIM_ENABLE_MPI

#include <fcntl.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "io/checkpoint_digest.hpp"
#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"
#include "io/posix_files.hpp"
#include "io/results_schema.hpp"
#include "io/results_writer.hpp"

namespace chainsim {
namespace {

using namespace h5;  // NOLINT: the handle layer is this file's vocabulary

// The communicator of the write in progress (write_results_collective's): every step of a write
// is collective over it, so the steps take it from here rather than each as an argument.
MPI_Comm g_comm = MPI_COMM_NULL;

int rank() {
  int r = 0;
  MPI_Comm_rank(g_comm, &r);
  return r;
}

int size() {
  int n = 1;
  MPI_Comm_size(g_comm, &n);
  return n;
}

// agree_on_error over the write's communicator.
std::string agree(const std::string& error) { return agree_on_error(g_comm, error); }

// Set while every rank is inside the collective part of a parallel write (its staging path).
// A failure there must not unwind: the handles' destructors would close datasets and the file
// collectively while the other ranks are still writing, and every rank would wait forever in
// mismatched collectives (seen on a full disk: one rank in MPI_File_close, one in a metadata
// sync point). So it ends the job at once.
const char* g_collective_write = nullptr;

[[noreturn]] void abort_collective(const std::string& why) {
  const char* staging = g_collective_write;
  std::remove(staging);
  std::fprintf(stderr, "chainsim: error (rank %d): %s: %s; every rank is stopped (a failure inside a collective "
               "write), the last checkpoint is kept\n", rank(), staging, why.c_str());
  std::fflush(stderr);
  MPI_Abort(g_comm, 1);
  std::abort();
}

// HDF5 1.10 maps a union of hyperslabs to chunks element by element (15 s for 4096 members of
// 2000 grains on 2 ranks here), so the rows first travel to the rank that writes their block:
// rank q writes file rows [lo, hi) as one hyperslab, and only chunks at block edges are shared.
struct Blocks {
  hsize_t lo = 0, hi = 0;                  // this rank's block of file rows
  std::vector<int> send_rows, send_at;     // local rows to each rank (local rows ascend: in order)
  std::vector<int> recv_rows, recv_at;     // rows from each rank
  std::vector<std::size_t> order;          // block row (from lo) of each received row
};

// Collective. `rows`: this rank's file rows, ascending.
Blocks make_blocks(const std::vector<std::size_t>& rows, hsize_t members) {
  const int ranks = size(), me = rank();
  auto lo_of = [&](int q) { return members * hsize_t(q) / hsize_t(ranks); };
  Blocks b;
  b.lo = lo_of(me), b.hi = lo_of(me + 1);
  b.send_rows.assign(std::size_t(ranks), 0), b.send_at.assign(std::size_t(ranks), 0);
  b.recv_rows.assign(std::size_t(ranks), 0), b.recv_at.assign(std::size_t(ranks), 0);
  int q = 0;
  for (std::size_t row : rows) {
    while (row >= lo_of(q + 1)) ++q;
    ++b.send_rows[std::size_t(q)];
  }
  MPI_Alltoall(b.send_rows.data(), 1, MPI_INT, b.recv_rows.data(), 1, MPI_INT, g_comm);
  for (std::size_t r = 1; r < std::size_t(ranks); ++r)
    b.send_at[r] = b.send_at[r - 1] + b.send_rows[r - 1], b.recv_at[r] = b.recv_at[r - 1] + b.recv_rows[r - 1];
  const std::size_t total = std::size_t(b.recv_at.back() + b.recv_rows.back());
  std::vector<unsigned long long> mine(rows.begin(), rows.end()), ids(total);
  MPI_Alltoallv(mine.data(), b.send_rows.data(), b.send_at.data(), MPI_UNSIGNED_LONG_LONG, ids.data(),
                b.recv_rows.data(), b.recv_at.data(), MPI_UNSIGNED_LONG_LONG, g_comm);
  if (total != b.hi - b.lo) throw Failure("the ranks' rows do not cover the file");
  for (unsigned long long id : ids) {
    if (id < b.lo || id >= b.hi) throw Failure("a rank sent a row outside the block");
    b.order.push_back(std::size_t(id - b.lo));
  }
  return b;
}

// Collective: this rank's block of a per-member dataset, from every rank's rows (row_bytes each).
std::vector<unsigned char> to_block(const Blocks& b, const void* data, std::size_t row_bytes) {
  const std::size_t ranks = b.send_rows.size();
  std::vector<int> sc(ranks), sd(ranks), rc(ranks), rd(ranks);
  auto bytes = [&](int rows) {
    const unsigned long long n = static_cast<unsigned long long>(rows) * row_bytes;
    if (n > INT_MAX) throw Failure("more than 2 GB of one dataset between two ranks");
    return int(n);
  };
  for (std::size_t r = 0; r < ranks; ++r) {
    sc[r] = bytes(b.send_rows[r]), sd[r] = bytes(b.send_at[r]);
    rc[r] = bytes(b.recv_rows[r]), rd[r] = bytes(b.recv_at[r]);
  }
  std::vector<unsigned char> got(b.order.size() * row_bytes), block(got.size());
  MPI_Alltoallv(data, sc.data(), sd.data(), MPI_BYTE, got.data(), rc.data(), rd.data(), MPI_BYTE, g_comm);
  for (std::size_t k = 0; k < b.order.size(); ++k)
    std::memcpy(block.data() + b.order[k] * row_bytes, got.data() + k * row_bytes, row_bytes);
  return block;
}
// Parallel: this rank's block of a per-member dataset (Part::write_rows), one hyperslab.
void write_block(const Blocks& b, hid_t dset, hid_t space, const std::vector<hsize_t>& dims, hid_t mem_type,
                 const void* data, hid_t xfer, const std::string& name) {
  const hsize_t inner = element_count(dims) / dims[0];
  const std::vector<unsigned char> block = to_block(b, data, inner * H5Tget_size(mem_type));
  check(H5Sselect_none(space), "cannot select in " + name);
  std::vector<hsize_t> start(dims.size(), 0), extent = dims;
  start[0] = b.lo, extent[0] = b.hi - b.lo;
  if (b.hi > b.lo)
    check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, extent.data(), nullptr),
          "cannot select rows of " + name);
  const hsize_t count = (b.hi - b.lo) * inner;
  // Memory shaped as the selection: HDF5 1.10 maps any other shape to chunks element by element.
  write_selected(dset, space, count > 0 ? extent : std::vector<hsize_t>{1}, count, mem_type, block.data(), xfer, name);
}

// f's error message; empty when it succeeds.
template <class F>
std::string attempt(F&& f) {
  try {
    f();
    return {};
  } catch (const std::bad_alloc&) {
    return "out of memory while writing";
  } catch (const std::exception& e) {
    return e.what();
  }
}


void put(std::string& b, std::uint64_t x) { b.append(reinterpret_cast<const char*>(&x), sizeof x); }
void put(std::string& b, const std::string& s) {
  put(b, std::uint64_t(s.size()));
  b += s;
}
struct Unpacker {
  const std::string& b;
  std::size_t at = 0;
  bool done() const { return at == b.size(); }
  std::uint64_t u64() {
    std::uint64_t x = 0;
    if (b.size() - at < sizeof x) throw Failure("truncated exchange between ranks");
    std::memcpy(&x, b.data() + at, sizeof x);
    at += sizeof x;
    return x;
  }
  std::string str() {
    const std::uint64_t n = u64();
    if (b.size() - at < n) throw Failure("truncated exchange between ranks");
    at += n;
    return b.substr(at - n, n);
  }
};

// Collective: every rank's `mine` in rank order, on every rank (all) or on rank 0 only.
std::vector<std::string> collect(const std::string& mine, bool all) {
  const int n = size(), me = rank();
  long long len = static_cast<long long>(mine.size()), total = 0;
  std::vector<long long> lens(std::size_t(n), 0);
  MPI_Allgather(&len, 1, MPI_LONG_LONG, lens.data(), 1, MPI_LONG_LONG, g_comm);
  for (long long l : lens) total += l;
  if (total > INT_MAX) throw Failure("more than 2 GB of strings to collect from the ranks");  // alike on every rank
  std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  for (int r = 0, at = 0; r < n; ++r) counts[r] = int(lens[r]), displs[r] = at, at += counts[r];
  std::string buf(all || me == 0 ? std::size_t(total) : 0, '\0');
  if (all)
    MPI_Allgatherv(mine.data(), int(len), MPI_CHAR, buf.data(), counts.data(), displs.data(), MPI_CHAR, g_comm);
  else
    MPI_Gatherv(mine.data(), int(len), MPI_CHAR, buf.data(), counts.data(), displs.data(), MPI_CHAR, 0, g_comm);
  std::vector<std::string> out;
  if (all || me == 0)
    for (int r = 0; r < n; ++r) out.push_back(buf.substr(std::size_t(displs[r]), std::size_t(counts[r])));
  return out;
}

// This rank's part, checked before anything collective: a bad one fails alike on every rank.
void check_share(const RunResults& r, const FileShare& share) {
  schema::validate(r);
  const std::size_t m = r.member_count();
  if (share.rows.size() != m)
    throw Failure("inconsistent share: " + std::to_string(share.rows.size()) + " rows for " + std::to_string(m) +
                  " members");
  for (std::size_t j = 0; j < m; ++j)
    if (share.rows[j] >= share.members || (j > 0 && share.rows[j] <= share.rows[j - 1]))
      throw Failure("inconsistent share: the rows are not ascending rows of a file of " +
                    std::to_string(share.members));
  const schema::Extents e = schema::extents_of(r);
  for (const schema::Dataset& d : schema::datasets()) {
    if (!d.present(r) || !schema::has_extent(d.shape, 'N')) continue;
    const std::size_t n = e.inner(d.group(), 'N');
    if (n != share.grains)
      throw Failure(std::string("inconsistent share: ") + d.field + " has " + std::to_string(n) +
                    " grains, the file N_max = " + std::to_string(share.grains));
  }
}

// 53 bits of a hash of what the file takes from one rank (provenance, scene, snapshot times).
double fingerprint(const RunResults& r) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&h](const void* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<const unsigned char*>(p)[i]) * 1099511628211ull;
  };
  for (const schema::Attribute& a : schema::attributes()) {
    const schema::AttributeField f = a.of(r);
    if (const auto* s = std::get_if<std::string*>(&f)) mix((*s)->c_str(), (*s)->size() + 1);
  }
  const schema::Extents e = schema::extents_of(r);
  for (const schema::Dataset& d : schema::datasets())
    if (d.split == schema::Split::Lead)  // the snapshot times, the series' grains
      mix(schema::data_of(d.of(r)), schema::dims(d, e)[0] * schema::element_size(d.element));
  return double(h >> 11);
}

// Collective: what the file takes from any one rank is the same on all of them.
void check_agreement(const RunResults& r, const FileShare& share) {
  std::vector<std::string> names = {"M", "N_max", "the observers"};
  std::vector<double> mine = {double(share.members), double(share.grains), 0};
  const auto presences = schema::presences();
  for (std::size_t i = 0; i < presences.size(); ++i)
    if (presences[i]->observer && presences[i]->present(r)) mine[2] += double(1u << i);
  const schema::Extents e = schema::extents_of(r);
  for (const std::string& g : schema::groups())
    names.push_back("the samples of " + g), mine.push_back(double(e.inner(g, 'S')));
  names.insert(names.end(), {"the series stops", "the snapshot times", "complete", "wall_seconds", "grain_steps",
                             "a checkpoint", "checkpoint samples_done", "provenance, scene or snapshot times"});
  mine.insert(mine.end(), {double(e.t), double(e.k), double(r.complete), r.wall_seconds, r.grain_steps,
                           double(r.checkpoint.present), double(r.checkpoint.samples_done), fingerprint(r)});
  const int n = int(mine.size());
  std::vector<double> lo(mine.size()), hi(mine.size());
  MPI_Allreduce(mine.data(), lo.data(), n, MPI_DOUBLE, MPI_MIN, g_comm);
  MPI_Allreduce(mine.data(), hi.data(), n, MPI_DOUBLE, MPI_MAX, g_comm);
  for (int i = 0; i < n; ++i)
    if (lo[i] != hi[i]) throw Failure("the ranks disagree on " + names[i]);
  long long rows = static_cast<long long>(share.rows.size()), total = 0;
  MPI_Allreduce(&rows, &total, 1, MPI_LONG_LONG, MPI_SUM, g_comm);
  if (total != static_cast<long long>(share.members))
    throw Failure("the ranks hold " + std::to_string(total) + " rows of a file of " + std::to_string(share.members));
}

// The per-member string datasets: parallel HDF5 cannot write variable-length strings, so they
// travel to rank 0 and are written there after the collective close.
std::vector<const schema::Dataset*> string_rows(const RunResults& r) {
  std::vector<const schema::Dataset*> out;
  for (const schema::Dataset& d : schema::datasets())
    if (d.present(r) && d.per_member() && d.element == schema::Element::String) out.push_back(&d);
  return out;
}

// Rank 0, after the collective close: the values of the string datasets write_file created.
void write_strings_serially(const std::string& path,
                            const std::vector<std::pair<std::string, const std::vector<std::string>*>>& sets) {
  Handle fapl = file_access_plist();
  Handle file = file_handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl), "cannot reopen the file for its strings");
  Handle type = vlen_string_type();
  for (const auto& [name, values] : sets) {
    if (values->empty()) continue;
    Handle dset = dataset_handle(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "cannot open " + name);
    std::vector<const char*> ptrs;
    ptrs.reserve(values->size());
    for (const auto& v : *values) ptrs.push_back(v.c_str());
    check(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()), "cannot write " + name);
    if (!dset.close()) fail("cannot close " + name);
  }
  if (!file.close()) fail("cannot close (flush) the file");
}

void fail_all(const std::string& where, const std::string& error) {
  if (!error.empty()) throw FileError(where + ": " + error);
}

// The collective writer's plan, agreed by every rank before anything is created.
struct Plan {
  Part part;
  std::vector<std::vector<std::string>> strings;  // rank 0: every member's value of each string_rows dataset
  std::vector<std::string> blob_names;            // every rank's blobs in rank order
};

// Collective: every rank's string rows (to rank 0) and its blob list (name, size, crc; to all).
void exchange(const RunResults& r, const FileShare& share, std::vector<std::string>& strings,
              std::vector<std::string>& blob_lists) {
  std::string mine, blobs;
  const auto columns = string_rows(r);
  for (std::size_t j = 0; j < share.rows.size(); ++j) {
    put(mine, share.rows[j]);
    for (const schema::Dataset* d : columns) put(mine, (*std::get<std::vector<std::string>*>(d->of(r)))[j]);
  }
  strings = collect(mine, false);
  if (r.checkpoint.present)
    for (std::size_t b = 0; b < r.checkpoint.blobs.size(); ++b)
      put(blobs, r.checkpoint.blob_names[b]), put(blobs, r.checkpoint.blobs[b].size()),
          put(blobs, crc_of(r.checkpoint.blobs[b].data(), r.checkpoint.blobs[b].size()));
  blob_lists = collect(blobs, true);
}

// This rank's Part of the file from what the ranks exchanged; rank 0 also unpacks the strings.
void plan_part(const RunResults& r, const FileShare& share, const std::vector<std::string>& strings,
               const std::vector<std::string>& blob_lists, Plan& plan) {
  const int me = rank();
  Part& part = plan.part;
  for (int q = 0; q < size(); ++q)
    for (Unpacker u{blob_lists[std::size_t(q)]}; !u.done();) {
      plan.blob_names.push_back(u.str());
      part.blob_sizes.push_back(u.u64());
      part.blob_crc.push_back(std::uint32_t(u.u64()));
      part.blob_data.push_back(nullptr);
    }
  std::size_t first = 0;  // this rank's first blob in the file
  for (int q = 0; q < me; ++q)
    for (Unpacker u{blob_lists[std::size_t(q)]}; !u.done(); u.str(), u.u64(), u.u64()) ++first;
  for (std::size_t b = 0; b < r.checkpoint.blobs.size() && r.checkpoint.present; ++b)
    part.blob_data[first + b] = r.checkpoint.blobs[b].data();
  part.extents.b = part.blob_sizes.size();
  // This rank's share of the checksums: its rows, and rank 0 what is not per member.
  if (r.checkpoint.present) part.digest = resume_digest(r, &share.rows, me == 0, plan.blob_names);
  if (me != 0) return;
  plan.strings.assign(string_rows(r).size(), std::vector<std::string>(share.members));
  for (const std::string& from : strings)
    for (Unpacker u{from}; !u.done();) {
      const std::uint64_t row = u.u64();
      if (row >= share.members) throw Failure("a rank sent a row beyond the file");
      for (auto& c : plan.strings) c[row] = u.str();
    }
}

// 1. Checks and exchanges, failing alike on every rank; nothing exists yet when one fails.
Plan agree_on_plan(const RunResults& r, const FileShare& share, const std::string& staging) {
  fail_all(staging, agree(attempt([&] { check_share(r, share); })));
  std::vector<std::string> strings, blob_lists;
  fail_all(staging, agree(attempt([&] {
    check_agreement(r, share);
    exchange(r, share, strings, blob_lists);
  })));
  Plan plan;
  Part& part = plan.part;
  part.parallel = true;
  part.lead = rank() == 0;
  part.extents = schema::extents_of(r);
  part.extents.m = share.members;
  for (auto& group_n : part.extents.n) group_n.second = share.grains;
  fail_all(staging, agree(attempt([&] {
    plan_part(r, share, strings, blob_lists, plan);
    if (rank() != 0) return;
    // With POSIX first, as write_results_partial: plain messages for the common failures, and
    // a link or FIFO at the staging name refused before MPI-IO opens it by name.
    try {
      create_fresh(staging);
    } catch (const FileError& e) {
      throw Failure(std::string(e.what()).substr(staging.size() + 2));
    }
  })));
  // The checksums of the whole file, on every rank (the items are in the same order on all).
  if (!part.digest.empty()) {
    std::vector<std::uint64_t> sums;
    for (const auto& item : part.digest) sums.push_back(item.second);
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_UINT64_T, MPI_SUM, g_comm);
    for (std::size_t i = 0; i < sums.size(); ++i) part.digest[i].second = sums[i];
  }
  return plan;
}

// 2. Every rank writes its part; a failure here may leave other ranks inside a collective call,
// so it ends the job (the file removed first; see g_collective_write).
void write_collectively(const RunResults& r, const FileShare& share, const std::string& staging, Part& part) {
  g_collective_write = staging.c_str();
  const FailureHandler before = set_failure_handler(abort_collective);
  try {
    Handle fapl = file_access_plist();
    check(H5Pset_fapl_mpio(fapl, g_comm, MPI_INFO_NULL), "cannot set MPI-IO file access");
    check(H5Pset_all_coll_metadata_ops(fapl, true), "cannot set collective metadata");
    check(H5Pset_coll_metadata_write(fapl, true), "cannot set collective metadata");
    Handle xfer = plist_handle(H5Pcreate(H5P_DATASET_XFER), "cannot create transfer properties");
    check(H5Pset_dxpl_mpio(xfer, H5FD_MPIO_COLLECTIVE), "cannot set collective transfers");
    part.xfer = xfer;
    const Blocks blocks = make_blocks(share.rows, share.members);
    part.write_rows = [&blocks, &part](hid_t dset, hid_t space, const std::vector<hsize_t>& dims, hid_t mem_type,
                                       const void* data, const std::string& name) {
      write_block(blocks, dset, space, dims, mem_type, data, part.xfer, name);
    };
    write_file(r, staging, part, fapl);
  } catch (const std::exception& e) {
    abort_collective(e.what());
  }
  set_failure_handler(before);
  g_collective_write = nullptr;
}

}  // namespace

std::string agree_on_error(MPI_Comm comm, const std::string& error) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  int mine = error.empty() ? n : me, first = n;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == n) return {};
  int len = me == first ? int(std::min<std::size_t>(error.size(), 4096)) : 0;
  MPI_Bcast(&len, 1, MPI_INT, first, comm);
  std::string msg = me == first ? error.substr(0, std::size_t(len)) : std::string(std::size_t(len), '\0');
  MPI_Bcast(msg.data(), len, MPI_CHAR, first, comm);
  return first == 0 ? msg : msg + " (rank " + std::to_string(first) + ")";
}

void write_results_collective(const RunResults& r, const FileShare& share, const std::string& path,
                              const std::string& staging, MPI_Comm comm) {
  struct CommScope {  // g_comm for this write, cleared however it ends
    explicit CommScope(MPI_Comm c) { g_comm = c; }
    ~CommScope() { g_comm = MPI_COMM_NULL; }
  } scope(comm);
  QuietErrors quiet;
  const int me = rank();
  Plan plan = agree_on_plan(r, share, staging);
  write_collectively(r, share, staging, plan.part);

  // 3. Rank 0 writes the strings, then renames; every rank learns how that went.
  std::string error = attempt([&] {
    if (me != 0) return;
    std::vector<std::pair<std::string, const std::vector<std::string>*>> sets;
    const auto columns = string_rows(r);
    for (std::size_t i = 0; i < columns.size(); ++i) sets.emplace_back(columns[i]->path, &plan.strings[i]);
    for (const schema::Dataset& d : schema::datasets())  // the blob names: every rank's, in rank order
      if (d.split == schema::Split::RankBlobs && d.element == schema::Element::String)
        sets.emplace_back(d.path, &plan.blob_names);
    write_strings_serially(staging, sets);
    sync_to_disk(staging);
  });
  if (me == 0 && !error.empty()) std::remove(staging.c_str());
  fail_all(staging, agree(error));
  if (me == 0) error = replace_refusal(path);
  if (me == 0 && !error.empty()) {
    std::remove(staging.c_str());
  } else if (me == 0 && std::rename(staging.c_str(), path.c_str()) != 0) {
    error = std::string("cannot rename ") + staging + " to it: " + std::strerror(errno);
    std::remove(staging.c_str());
  } else if (me == 0) {
    sync_directory_of(path);
  }
  fail_all(path, agree(error));
}

}  // namespace chainsim

#endif  // CHAINSIM_ENABLE_MPI
