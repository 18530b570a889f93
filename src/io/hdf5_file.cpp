// HDF5 persistence of RunResults; the layout is documented in hdf5_file.hpp.
#include "io/hdf5_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <climits>
#include <cmath>
#include <cstdint>
#include <functional>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "chainsim_config.hpp"
#if CHAINSIM_ENABLE_MPI
#include <mpi.h>
#endif

namespace chainsim {
namespace {

// An HDF5 or layout failure inside this file; the public functions prefix the path and rethrow it
// as FileError.
struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The description of the innermost entry of HDF5's error stack, where the failure was detected
// (e.g. "truncated file: eof = 1000, ..."). Must run before any other HDF5 call, which clears it.
std::string hdf5_detail() {
  std::string detail;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
      },
      &detail);
  // System errors come as a multi-line dump of the write call ("... errno = 28, error message =
  // 'No space left on device', buf = 0x..."): the user gets the reason, on one line.
  const std::string::size_type at = detail.find("error message = '");
  if (at != std::string::npos) {
    const std::string::size_type from = at + 17, to = detail.find('\'', from);
    const std::string::size_type what = detail.find_first_of(":,(");
    detail = detail.substr(0, std::min(what, at)) + ": " + detail.substr(from, to == std::string::npos ? to : to - from);
  }
  std::replace_if(detail.begin(), detail.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
  return detail;
}

#if CHAINSIM_ENABLE_MPI
// Set while every rank is inside the collective part of a parallel write (its staging path).
// A failure there must not unwind: the handles' destructors would close datasets and the file
// collectively while the other ranks are still writing, and every rank would wait forever in
// mismatched collectives (seen on a full disk: one rank in MPI_File_close, one in a metadata
// sync point). So it ends the job at once.
const char* g_collective_write = nullptr;
[[noreturn]] void abort_collective(const std::string& why);
#endif

[[noreturn]] void fail(const std::string& what) {
  const std::string detail = hdf5_detail();
  const std::string message = detail.empty() ? what : what + " (" + detail + ")";
#if CHAINSIM_ENABLE_MPI
  if (g_collective_write) abort_collective(message);
#endif
  throw Failure(message);
}

// Silences HDF5's automatic printing of its error stack for one scope, and restores the caller's
// handler afterwards: a caller may have its own.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// Owns one hid_t (file, group, dataset, attribute, dataspace, datatype or property list).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  operator hid_t() const { return id_; }  // NOLINT: pass straight to the C API

  // Closes now and reports whether that worked (closing a file flushes it).
  bool close() {
    const herr_t status = id_ >= 0 ? closer_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return status >= 0;
  }

 private:
  void reset() {
    if (id_ >= 0) closer_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

Handle checked(hid_t id, Handle::Closer closer, const std::string& what) {
  if (id < 0) fail(what);
  return Handle(id, closer);
}
Handle file_handle(hid_t id, const std::string& what) { return checked(id, H5Fclose, what); }
Handle group_handle(hid_t id, const std::string& what) { return checked(id, H5Gclose, what); }
Handle dataset_handle(hid_t id, const std::string& what) { return checked(id, H5Dclose, what); }
Handle attribute_handle(hid_t id, const std::string& what) { return checked(id, H5Aclose, what); }
Handle space_handle(hid_t id, const std::string& what) { return checked(id, H5Sclose, what); }
Handle type_handle(hid_t id, const std::string& what) { return checked(id, H5Tclose, what); }
Handle plist_handle(hid_t id, const std::string& what) { return checked(id, H5Pclose, what); }

void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s;
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? "x" : "") + std::to_string(dims[i]);
  return dims.empty() ? "scalar" : s;
}

// Variable-length UTF-8 strings: no length limit, and an attribute's value lives in the global
// heap, so a long scene text does not hit the 64 KiB object-header limit.
Handle vlen_string_type() {
  Handle t = type_handle(H5Tcopy(H5T_C_S1), "cannot create string type");
  check(H5Tset_size(t, H5T_VARIABLE), "cannot create string type");
  check(H5Tset_cset(t, H5T_CSET_UTF8), "cannot create string type");
  return t;
}

Handle file_access_plist() {
  Handle fapl = plist_handle(H5Pcreate(H5P_FILE_ACCESS), "cannot create file access properties");
#if H5_VERSION_GE(1, 13, 0) || (H5_VERS_MINOR == 12 && H5_VERS_RELEASE >= 1) || \
    (H5_VERS_MINOR == 10 && H5_VERS_RELEASE >= 7)
  // Lock where the file system can, carry on where it cannot (some NFS and Lustre mounts).
  check(H5Pset_file_locking(fapl, true, true), "cannot set file locking");
#endif
  return fapl;
}

// ---------------------------------------------------------------------------------------------
// Writing

// Chunks are per member: one row (or a member's K x N block), at most kMaxChunk elements;
// short rows are grouped up to about kMinChunk elements so that many small members do not
// become many tiny chunks.
constexpr hsize_t kMaxChunk = 128 * 1024;  // 1 MiB of doubles
constexpr hsize_t kMinChunk = 8 * 1024;    // 64 KiB of doubles

Handle dataset_create_plist(const std::vector<hsize_t>& dims) {
  Handle dcpl = plist_handle(H5Pcreate(H5P_DATASET_CREATE), "cannot create dataset properties");
  // No modification times in object headers: the same results give the same bytes.
  check(H5Pset_obj_track_times(dcpl, false), "cannot set dataset properties");
  const bool empty = std::find(dims.begin(), dims.end(), hsize_t{0}) != dims.end();
  if (dims.size() < 2 || empty) return dcpl;  // contiguous (and, if empty, nothing stored)

  std::vector<hsize_t> chunk(dims.size());
  hsize_t inner = 1;  // elements in one member's chunk
  for (std::size_t i = dims.size() - 1; i >= 1; --i) {
    chunk[i] = std::min(dims[i], std::max<hsize_t>(1, kMaxChunk / inner));
    inner *= chunk[i];
  }
  chunk[0] = std::clamp<hsize_t>(kMinChunk / inner, 1, dims[0]);
  check(H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data()), "cannot set chunking");
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
    check(H5Pset_shuffle(dcpl), "cannot set shuffle filter");
    check(H5Pset_deflate(dcpl, 4), "cannot set deflate filter");
  }
  return dcpl;
}

// What of the file this process writes. The serial writer: all of it. An MPI rank (the collective
// writer): its members' rows, what is not per member where it is the lead (rank 0), and its own
// checkpoint blobs; variable-length string datasets it only creates (parallel HDF5 cannot write
// their values: rank 0 writes them after the collective close).
#if CHAINSIM_ENABLE_MPI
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
  int ranks = 1, me = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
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
  MPI_Alltoall(b.send_rows.data(), 1, MPI_INT, b.recv_rows.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (std::size_t r = 1; r < std::size_t(ranks); ++r)
    b.send_at[r] = b.send_at[r - 1] + b.send_rows[r - 1], b.recv_at[r] = b.recv_at[r - 1] + b.recv_rows[r - 1];
  const std::size_t total = std::size_t(b.recv_at.back() + b.recv_rows.back());
  std::vector<unsigned long long> mine(rows.begin(), rows.end()), ids(total);
  MPI_Alltoallv(mine.data(), b.send_rows.data(), b.send_at.data(), MPI_UNSIGNED_LONG_LONG, ids.data(),
                b.recv_rows.data(), b.recv_at.data(), MPI_UNSIGNED_LONG_LONG, MPI_COMM_WORLD);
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
  MPI_Alltoallv(data, sc.data(), sd.data(), MPI_BYTE, got.data(), rc.data(), rd.data(), MPI_BYTE, MPI_COMM_WORLD);
  for (std::size_t k = 0; k < b.order.size(); ++k)
    std::memcpy(block.data() + b.order[k] * row_bytes, got.data() + k * row_bytes, row_bytes);
  return block;
}
#endif

struct Part {
  bool parallel = false;
  bool lead = true;
  hsize_t members = 0, grains = 0;                 // M and N_max of the file
  hid_t xfer = H5P_DEFAULT;                        // collective transfers (parallel)
  std::vector<hsize_t> blob_sizes;                 // every checkpoint blob of the file, in order
  std::vector<const unsigned char*> blob_data;     // its bytes where this process writes it, else null
  std::vector<std::uint32_t> blob_crc;             // crc32 of every blob, in order
  std::vector<std::pair<std::string, std::uint64_t>> digest;  // of what a resume takes (resume_digest)
#if CHAINSIM_ENABLE_MPI
  const Blocks* blocks = nullptr;                  // where the rows are written (parallel)
#endif
};

// Which elements of a dataset this process writes (parallel only; the serial writer writes all).
enum class Mine { All, None, Rows };

// Parallel: this process's selection of `dims` (rows: dims[0] is the member), collective transfer;
// a process with nothing to write still takes part, with an empty selection.
void write_selection(hid_t dset, hid_t space, const std::vector<hsize_t>& dims, hid_t mem_type,
                     const void* data, const Part& part, Mine mine, const std::string& name) {
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  hsize_t count = 0;
  check(H5Sselect_none(space), "cannot select in " + name);
  if (mine == Mine::All) {
    check(H5Sselect_all(space), "cannot select in " + name);
    count = n;
  }
#if CHAINSIM_ENABLE_MPI
  std::vector<unsigned char> block;
  if (mine == Mine::Rows) {  // this rank's block, one hyperslab
    const Blocks& b = *part.blocks;
    const hsize_t inner = n / dims[0];
    block = to_block(b, data, inner * H5Tget_size(mem_type));
    data = block.data();
    std::vector<hsize_t> start(dims.size(), 0), extent = dims;
    start[0] = b.lo, extent[0] = b.hi - b.lo;
    if (b.hi > b.lo)
      check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, extent.data(), nullptr),
            "cannot select rows of " + name);
    count = (b.hi - b.lo) * inner;
  }
#endif
  // Memory shaped as the selection: HDF5 1.10 maps any other shape to chunks element by element.
  std::vector<hsize_t> mem_dims = mine == Mine::All ? dims : std::vector<hsize_t>{std::max<hsize_t>(count, 1)};
#if CHAINSIM_ENABLE_MPI
  if (mine == Mine::Rows && count > 0) mem_dims = dims, mem_dims[0] = part.blocks->hi - part.blocks->lo;
#endif
  Handle mem = space_handle(H5Screate_simple(int(mem_dims.size()), mem_dims.data(), nullptr),
                            "cannot create dataspace for " + name);
  if (count == 0) check(H5Sselect_none(mem), "cannot select in " + name);
  static const double nothing = 0;
  check(H5Dwrite(dset, mem_type, mem, space, part.xfer, count ? data : &nothing), "cannot write " + name);
}

void write_dataset(hid_t loc, const std::string& name, const std::vector<hsize_t>& dims,
                   hid_t file_type, hid_t mem_type, const void* data, const Part& part, Mine mine) {
  Handle space = space_handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                              "cannot create dataspace for " + name);
  Handle dcpl = dataset_create_plist(dims);
  Handle dset = dataset_handle(
      H5Dcreate2(loc, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
      "cannot create " + name);
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  if (n > 0 && !part.parallel)
    check(H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write " + name);
  else if (n > 0)
    write_selection(dset, space, dims, mem_type, data, part, mine, name);
  if (!dset.close()) fail("cannot close " + name);
}

void write_doubles(hid_t loc, const std::string& name, const std::vector<hsize_t>& dims,
                   const double* data, const Part& part, Mine mine) {
  write_dataset(loc, name, dims, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data, part, mine);
}

// A per-member table: the file's M rows, this process's among them.
void write_table(hid_t loc, const std::string& name, const Table& t, const Part& part) {
  write_doubles(loc, name, {part.members, t.cols}, t.data.data(), part, Mine::Rows);
}

// `count` strings; parallel: the dataset only (see Part).
void write_strings(hid_t loc, const std::string& name, hsize_t count, const std::vector<std::string>& values,
                   const Part& part) {
  Handle type = vlen_string_type();
  if (part.parallel) {
    Handle space = space_handle(H5Screate_simple(1, &count, nullptr), "cannot create dataspace for " + name);
    Handle dcpl = dataset_create_plist({count});
    Handle dset = dataset_handle(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                                 "cannot create " + name);
    if (!dset.close()) fail("cannot close " + name);
    return;
  }
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  write_dataset(loc, name, {values.size()}, type, type, ptrs.data(), part, Mine::All);
}

void write_string_attribute(hid_t loc, const char* name, const std::string& value) {
  Handle type = vlen_string_type();
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create scalar dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  const char* ptr = value.c_str();
  check(H5Awrite(attr, type, &ptr), std::string("cannot write attribute ") + name);
}

template <class T>
void write_scalar_attribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, T value) {
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create scalar dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  check(H5Awrite(attr, mem_type, &value), std::string("cannot write attribute ") + name);
}

// A 1-D attribute of n values (a null dataspace when n = 0).
void write_array_attribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, hsize_t n, const void* data) {
  Handle space = space_handle(n ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_NULL), "cannot create dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  if (n) check(H5Awrite(attr, mem_type, data), std::string("cannot write attribute ") + name);
}

// The checksums of a checkpoint (see resume_digest). The item names are fixed-length strings:
// nothing a reader checks against lives in the global heap.
void write_checksums(hid_t g, const Part& part) {
  std::size_t width = 1;
  for (const auto& [name, sum] : part.digest) width = std::max(width, name.size() + 1);
  std::vector<char> names(part.digest.size() * width, '\0');
  std::vector<std::uint64_t> sums;
  for (std::size_t i = 0; i < part.digest.size(); ++i) {
    std::memcpy(names.data() + i * width, part.digest[i].first.data(), part.digest[i].first.size());
    sums.push_back(part.digest[i].second);
  }
  Handle type = type_handle(H5Tcopy(H5T_C_S1), "cannot create string type");
  check(H5Tset_size(type, width), "cannot create string type");
  write_array_attribute(g, "checksummed", type, type, part.digest.size(), names.data());
  write_array_attribute(g, "checksums", H5T_STD_U64LE, H5T_NATIVE_UINT64, sums.size(), sums.data());
  write_array_attribute(g, "blob_crc32", H5T_STD_U32LE, H5T_NATIVE_UINT32, part.blob_crc.size(), part.blob_crc.data());
}

Handle create_group(hid_t loc, const char* name) {
  Handle gcpl = plist_handle(H5Pcreate(H5P_GROUP_CREATE), "cannot create group properties");
  check(H5Pset_obj_track_times(gcpl, false), "cannot set group properties");
  return group_handle(H5Gcreate2(loc, name, H5P_DEFAULT, gcpl, H5P_DEFAULT),
                      std::string("cannot create /") + name);
}

// The sizes HDF5 will read from the vectors, checked before anything is written: a mismatch would
// otherwise read past the end of a vector.
void validate(const RunResults& r) {
  const std::size_t m = r.member_count();
  auto length = [m](const char* name, std::size_t n) {
    if (n != m)
      throw Failure("inconsistent results: " + std::string(name) + " has " + std::to_string(n) +
                    " entries for " + std::to_string(m) + " members");
  };
  const MemberTable& mt = r.members;
  length("members.p", mt.p.size());
  length("members.eta", mt.eta.size());
  length("members.dt", mt.dt.size());
  length("members.gravity", mt.gravity.size());
  length("members.mass", mt.mass.size());
  length("members.diameter", mt.diameter.size());
  length("members.grains", mt.grains.size());
  length("members.method", mt.method.size());
  length("members.precision", mt.precision.size());
  length("members.law", mt.law.size());
  length("status_code", r.status_code.size());
  length("status_step", r.status_step.size());
  length("status_time", r.status_time.size());
  length("status_message", r.status_message.size());

  // Every table of a group: M rows, the same columns as the group's first, and rows * cols data.
  auto tables = [m](std::initializer_list<std::pair<const char*, const Table*>> list) {
    const std::size_t cols = list.begin()->second->cols;
    for (const auto& [name, t] : list) {
      if (t->rows != m || t->cols != cols || t->data.size() != t->rows * t->cols)
        throw Failure("inconsistent results: " + std::string(name) + " is " +
                      std::to_string(t->rows) + "x" + std::to_string(t->cols) + " with " +
                      std::to_string(t->data.size()) + " values, expected " + std::to_string(m) +
                      "x" + std::to_string(cols));
    }
  };
  if (r.has_peaks) tables({{"peak_value", &r.peak_value}, {"peak_time", &r.peak_time}});
  if (r.has_pulse)
    tables(
        {{"max_compression", &r.max_compression}, {"pulse_displacement", &r.pulse_displacement}});
  if (r.has_energy)
    tables({{"energy_time", &r.energy_time},
            {"energy_total", &r.energy_total},
            {"energy_drift", &r.energy_drift}});
  if (r.has_front)
    tables({{"front_time", &r.front_time},
            {"front_grain", &r.front_grain},
            {"window_grains", &r.window_grains}});
  if (!r.snapshot_request.empty()) {
    const std::size_t k = r.snapshot_request.size();
    if (r.snapshot_time.rows != m || r.snapshot_time.cols != k ||
        r.snapshot_time.data.size() != m * k)
      throw Failure("inconsistent results: snapshot_time is " +
                    std::to_string(r.snapshot_time.rows) + "x" +
                    std::to_string(r.snapshot_time.cols) + ", expected " + std::to_string(m) + "x" +
                    std::to_string(k));
    const std::size_t total = r.snapshot_velocity.size();
    const bool ok = m * k == 0 ? total == 0 : total % (m * k) == 0;
    if (!ok || r.snapshot_displacement.size() != total ||
        (r.has_peaks && m * k > 0 && total / (m * k) != r.peak_value.cols))
      throw Failure(
          "inconsistent results: snapshot_velocity and snapshot_displacement have " +
          std::to_string(total) + " and " + std::to_string(r.snapshot_displacement.size()) +
          " values, not M*K*N_max with M = " + std::to_string(m) + ", K = " + std::to_string(k));
  }
}

std::vector<unsigned char> file_image(hid_t file) {
  check(H5Fflush(file, H5F_SCOPE_GLOBAL), "cannot flush the file");
  const ssize_t size = H5Fget_file_image(file, nullptr, 0);
  if (size < 0) fail("cannot take the file's image");
  std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
  if (H5Fget_file_image(file, bytes.data(), bytes.size()) != size) fail("cannot take the file's image");
  return bytes;
}

// ---------------------------------------------------------------------------------------------
// Checkpoint checksums. A resume takes the device state (the blobs) and everything else of the
// file as the run's results so far, so all of it is checksummed, as attributes of /checkpoint
// only (complete files keep their bytes): `blob_crc32` (crc32 of each blob) and, per item below,
// `checksummed` (its name) and `checksums` (its digest). An item's digest is the sum mod 2^64 of
// the hashes of its rows, each hash including the row's file index: a rank holding some rows
// adds its part, and MPI_Allreduce gives the serial writer's value.

std::uint32_t crc_of(const void* p, std::size_t n) {
  return n ? std::uint32_t(crc32_z(0, static_cast<const Bytef*>(p), n)) : 0;  // crc32(0, NULL, 0) = 0 too
}

// crc32 and adler32 (zlib) of (row, bytes): 64 bits, and any single flipped bit changes the crc.
std::uint64_t row_hash(std::uint64_t row, const void* p, std::size_t n) {
  unsigned char index[8];
  std::memcpy(index, &row, sizeof index);
  uLong crc = crc32_z(0, index, sizeof index), adler = adler32_z(1, index, sizeof index);
  if (n > 0) crc = crc32_z(crc, static_cast<const Bytef*>(p), n), adler = adler32_z(adler, static_cast<const Bytef*>(p), n);
  return (std::uint64_t(crc & 0xffffffffu) << 32) | (adler & 0xffffffffu);
}

// The items; `rows`: the file row of each of r's members (null: row j is member j); `lead`: this
// process adds the items that are not per member; `blob_names`: every blob name of the file.
std::vector<std::pair<std::string, std::uint64_t>> resume_digest(const RunResults& r, const std::vector<std::size_t>* rows,
                                                                 bool lead, const std::vector<std::string>& blob_names) {
  std::vector<std::pair<std::string, std::uint64_t>> d;
  const std::size_t m = r.member_count();
  auto row_of = [&](std::size_t j) -> std::uint64_t { return rows ? (*rows)[j] : j; };
  auto whole = [&](const char* name, const void* p, std::size_t n) { d.emplace_back(name, lead ? row_hash(0, p, n) : 0); };
  auto per_member = [&](const char* name, std::size_t bytes_per_row, auto row_data) {
    std::uint64_t sum = 0;
    for (std::size_t j = 0; j < m; ++j) sum += row_hash(row_of(j), row_data(j), bytes_per_row);
    d.emplace_back(name, sum);
  };
  auto vec = [&](const char* name, const auto& v) {
    if (v.size() != m) throw Failure(std::string("inconsistent results: ") + name + " is not one per member");
    per_member(name, sizeof v[0], [&](std::size_t j) { return &v[j]; });
  };
  auto strings = [&](const char* name, const std::vector<std::string>& v) {
    std::uint64_t sum = 0;
    for (std::size_t j = 0; j < m; ++j) sum += row_hash(row_of(j), v[j].data(), v[j].size());
    d.emplace_back(name, sum);
  };
  auto table = [&](const char* name, bool present, const Table& t) {
    if (!present) return (void)d.emplace_back(name, 0);
    per_member(name, t.cols * sizeof(double), [&](std::size_t j) { return t.row(j); });
  };
  whole("scene", r.scene_text.data(), r.scene_text.size());
  const MemberTable& mt = r.members;
  vec("/members/v_i", mt.v_i), vec("/members/p", mt.p), vec("/members/eta", mt.eta), vec("/members/dt", mt.dt);
  vec("/members/gravity", mt.gravity), vec("/members/mass", mt.mass), vec("/members/diameter", mt.diameter);
  vec("/members/grains", mt.grains);
  strings("/members/method", mt.method), strings("/members/precision", mt.precision), strings("/members/law", mt.law);
  table("/peaks/value", r.has_peaks, r.peak_value), table("/peaks/time", r.has_peaks, r.peak_time);
  table("/pulse/max_compression", r.has_pulse, r.max_compression);
  table("/pulse/displacement", r.has_pulse, r.pulse_displacement);
  table("/energy/time", r.has_energy, r.energy_time), table("/energy/total", r.has_energy, r.energy_total);
  table("/energy/drift", r.has_energy, r.energy_drift);
  table("/front/time", r.has_front, r.front_time), table("/front/grain", r.has_front, r.front_grain);
  table("/front/window", r.has_front, r.window_grains);
  const std::size_t k = r.snapshot_request.size();
  whole("/snapshots/requested", r.snapshot_request.data(), k * sizeof(double));
  table("/snapshots/time", k > 0, r.snapshot_time);
  const std::size_t block = m > 0 && k > 0 ? r.snapshot_velocity.size() / m : 0;  // one member's K x N values
  per_member("/snapshots/velocity", block * sizeof(double), [&](std::size_t j) { return r.snapshot_velocity.data() + j * block; });
  per_member("/snapshots/displacement", block * sizeof(double),
             [&](std::size_t j) { return r.snapshot_displacement.data() + j * block; });
  vec("/status/code", r.status_code), vec("/status/step", r.status_step), vec("/status/time", r.status_time);
  strings("/status/message", r.status_message);
  const Checkpoint& c = r.checkpoint;
  vec("/checkpoint/energy0", c.energy0), vec("/checkpoint/stopped", c.stopped);
  std::uint64_t names = 0;
  for (std::size_t b = 0; b < blob_names.size(); ++b) names += row_hash(b, blob_names[b].data(), blob_names[b].size());
  d.emplace_back("/checkpoint/blob_names", lead ? names : 0);
  // The run loop's own numbers: where it continues, its totals so far, and that it is unfinished.
  const std::int64_t done = c.samples_done, complete = r.complete;
  unsigned char run[32];
  std::memcpy(run, &done, 8), std::memcpy(run + 8, &r.grain_steps, 8), std::memcpy(run + 16, &r.wall_seconds, 8);
  std::memcpy(run + 24, &complete, 8);
  whole("/checkpoint samples_done, grain_steps, wall_seconds, complete", run, sizeof run);
  return d;
}

// The serial writer's Part: every row and blob of `r`.
Part whole(const RunResults& r) {
  Part part;
  part.members = r.member_count();
  for (const auto& b : r.checkpoint.blobs) {
    part.blob_sizes.push_back(b.size()), part.blob_data.push_back(b.data());
    part.blob_crc.push_back(crc_of(b.data(), b.size()));
  }
  if (r.checkpoint.present) part.digest = resume_digest(r, nullptr, true, r.checkpoint.blob_names);
  return part;
}

// `image`: the serial writer builds the file in memory (core driver) and takes its bytes here
// before closing it. No persistent free-space manager: an image taken before the close lacks
// what the close would settle, and reads back as corrupt (`chainsim analyze` rewrites the whole
// file instead of reusing space in place).
void write_file(const RunResults& r, const std::string& path, const Part& part, hid_t fapl,
                std::vector<unsigned char>* image = nullptr) {
  Handle file = file_handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), "cannot create HDF5 file");

  // Attributes: the same value from every process.
  write_string_attribute(file, "chainsim_version", r.chainsim_version);
  write_string_attribute(file, "git_revision", r.git_revision);
  write_string_attribute(file, "kokkos_version", r.kokkos_version);
  write_string_attribute(file, "backend", r.backend);
  write_string_attribute(file, "scene", r.scene_text);
  write_scalar_attribute<int>(file, "complete", H5T_STD_I32LE, H5T_NATIVE_INT, r.complete ? 1 : 0);
  write_scalar_attribute<double>(file, "wall_seconds", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                 r.wall_seconds);
  write_scalar_attribute<double>(file, "grain_steps", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                 r.grain_steps);

  const hsize_t m = part.members;
  const Mine rows = Mine::Rows, lead = part.lead ? Mine::All : Mine::None;
  {
    const MemberTable& mt = r.members;
    Handle g = create_group(file, "members");
    write_doubles(g, "v_i", {m}, mt.v_i.data(), part, rows);
    write_doubles(g, "p", {m}, mt.p.data(), part, rows);
    write_doubles(g, "eta", {m}, mt.eta.data(), part, rows);
    write_doubles(g, "dt", {m}, mt.dt.data(), part, rows);
    write_doubles(g, "gravity", {m}, mt.gravity.data(), part, rows);
    write_doubles(g, "mass", {m}, mt.mass.data(), part, rows);
    write_doubles(g, "diameter", {m}, mt.diameter.data(), part, rows);
    write_dataset(g, "grains", {m}, H5T_STD_I64LE, H5T_NATIVE_INT64, mt.grains.data(), part, rows);
    write_strings(g, "method", m, mt.method, part);
    write_strings(g, "precision", m, mt.precision, part);
    write_strings(g, "law", m, mt.law, part);
  }
  if (r.has_peaks) {
    Handle g = create_group(file, "peaks");
    write_table(g, "value", r.peak_value, part);
    write_table(g, "time", r.peak_time, part);
  }
  if (r.has_pulse) {
    Handle g = create_group(file, "pulse");
    write_table(g, "max_compression", r.max_compression, part);
    write_table(g, "displacement", r.pulse_displacement, part);
  }
  if (r.has_energy) {
    Handle g = create_group(file, "energy");
    write_table(g, "time", r.energy_time, part);
    write_table(g, "total", r.energy_total, part);
    write_table(g, "drift", r.energy_drift, part);
  }
  if (r.has_front) {
    Handle g = create_group(file, "front");
    write_table(g, "time", r.front_time, part);
    write_table(g, "grain", r.front_grain, part);
    write_table(g, "window", r.window_grains, part);
  }
  if (!r.snapshot_request.empty()) {
    const hsize_t k = r.snapshot_request.size();
    const hsize_t local_m = r.member_count();
    const hsize_t n = part.parallel ? part.grains
                      : local_m * k == 0 ? r.max_grains() : r.snapshot_velocity.size() / (local_m * k);
    Handle g = create_group(file, "snapshots");
    write_doubles(g, "requested", {k}, r.snapshot_request.data(), part, lead);
    write_table(g, "time", r.snapshot_time, part);
    write_doubles(g, "velocity", {m, k, n}, r.snapshot_velocity.data(), part, rows);
    write_doubles(g, "displacement", {m, k, n}, r.snapshot_displacement.data(), part, rows);
  }
  {
    Handle g = create_group(file, "status");
    write_dataset(g, "code", {m}, H5T_STD_I32LE, H5T_NATIVE_INT, r.status_code.data(), part, rows);
    write_dataset(g, "step", {m}, H5T_STD_I64LE, H5T_NATIVE_INT64, r.status_step.data(), part, rows);
    write_doubles(g, "time", {m}, r.status_time.data(), part, rows);
    write_strings(g, "message", m, r.status_message, part);
  }
  if (r.checkpoint.present) {
    const Checkpoint& c = r.checkpoint;
    const hsize_t cm = part.parallel ? m : c.energy0.size(), sm = part.parallel ? m : c.stopped.size();
    Handle g = create_group(file, "checkpoint");
    write_scalar_attribute<std::int64_t>(g, "samples_done", H5T_STD_I64LE, H5T_NATIVE_INT64, c.samples_done);
    write_checksums(g, part);
    write_doubles(g, "energy0", {cm}, c.energy0.data(), part, rows);
    write_dataset(g, "stopped", {sm}, H5T_STD_I32LE, H5T_NATIVE_INT, c.stopped.data(), part, rows);
    write_strings(g, "blob_names", part.blob_sizes.size(), c.blob_names, part);
    Handle blobs = create_group(g, "blobs");
    for (std::size_t b = 0; b < part.blob_sizes.size(); ++b)
      write_dataset(blobs, std::to_string(b), {part.blob_sizes[b]}, H5T_STD_U8LE, H5T_NATIVE_UCHAR,
                    part.blob_data[b], part, part.blob_data[b] ? Mine::All : Mine::None);
  }
  if (image) *image = file_image(file);
  if (!file.close()) fail("cannot close (flush) the file");
}

// ---------------------------------------------------------------------------------------------
// Reading

bool link_exists(hid_t loc, const std::string& name) {
  return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0;
}

Handle open_dataset(hid_t file, const std::string& name) {
  if (!link_exists(file, name)) throw Failure("not a chainsim file (no " + name + ")");
  return dataset_handle(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "cannot open " + name);
}

std::vector<hsize_t> dims_of(hid_t space, const std::string& name) {
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail("cannot read the shape of " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space, dims.data(), nullptr) < 0)
    fail("cannot read the shape of " + name);
  return dims;
}

template <class T>
struct Array {
  std::vector<hsize_t> dims;
  std::vector<T> data;
};

// A numeric dataset of the given rank, converted by HDF5 to mem_type (T's native type).
template <class T>
Array<T> read_array(hid_t file, const std::string& name, std::size_t rank, hid_t mem_type) {
  Handle dset = open_dataset(file, name);
  Handle type = type_handle(H5Dget_type(dset), "cannot read the type of " + name);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw Failure(name + " is not numeric");
  Handle space = space_handle(H5Dget_space(dset), "cannot read the shape of " + name);
  Array<T> a;
  a.dims = dims_of(space, name);
  if (a.dims.size() != rank)
    throw Failure(name + " has shape " + shape_text(a.dims) + ", expected " + std::to_string(rank) +
                  "-D");
  std::size_t n = 1;
  for (hsize_t d : a.dims) n *= static_cast<std::size_t>(d);
  a.data.resize(n);
  if (n > 0)
    check(H5Dread(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()),
          "cannot read " + name);
  return a;
}

Array<double> read_doubles(hid_t file, const std::string& name, std::size_t rank) {
  return read_array<double>(file, name, rank, H5T_NATIVE_DOUBLE);
}

void expect_dims(const std::string& name, const std::vector<hsize_t>& dims,
                 const std::vector<hsize_t>& expected) {
  if (dims != expected)
    throw Failure(name + " has shape " + shape_text(dims) + ", expected " + shape_text(expected));
}

// A 1-D vector of length m.
template <class T>
std::vector<T> read_vector(hid_t file, const std::string& name, hsize_t m, hid_t mem_type) {
  Array<T> a = read_array<T>(file, name, 1, mem_type);
  expect_dims(name, a.dims, {m});
  return std::move(a.data);
}

// A 2-D table with m rows; cols < 0: any number of columns.
Table read_table(hid_t file, const std::string& name, hsize_t m, long long cols = -1) {
  Array<double> a = read_doubles(file, name, 2);
  if (a.dims[0] != m || (cols >= 0 && a.dims[1] != static_cast<hsize_t>(cols)))
    throw Failure(name + " has shape " + shape_text(a.dims) + ", expected " + std::to_string(m) +
                  "x" + (cols >= 0 ? std::to_string(cols) : std::string("N")));
  Table t;
  t.rows = a.dims[0];
  t.cols = a.dims[1];
  t.data = std::move(a.data);
  return t;
}

// The values of a string dataset or attribute, fixed- or variable-length.
std::vector<std::string> read_string_values(hid_t obj, bool is_attribute, const std::string& name) {
  Handle type = type_handle(is_attribute ? H5Aget_type(obj) : H5Dget_type(obj),
                            "cannot read the type of " + name);
  if (H5Tget_class(type) != H5T_STRING) throw Failure(name + " is not a string");
  Handle space = space_handle(is_attribute ? H5Aget_space(obj) : H5Dget_space(obj),
                              "cannot read the shape of " + name);
  const hssize_t npoints = H5Sget_simple_extent_npoints(space);
  if (npoints < 0) fail("cannot read the shape of " + name);
  const std::size_t n = static_cast<std::size_t>(npoints);
  std::vector<std::string> out;
  if (n == 0) return out;
  out.reserve(n);
  auto read = [&](hid_t mem_type, void* buf) {
    check(is_attribute ? H5Aread(obj, mem_type, buf)
                       : H5Dread(obj, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf),
          "cannot read " + name);
  };

  const htri_t variable = H5Tis_variable_str(type);
  if (variable < 0) fail("cannot read the type of " + name);
  if (variable > 0) {
    Handle mem = vlen_string_type();
    check(H5Tset_cset(mem, H5Tget_cset(type)), "cannot create string type");
    std::vector<char*> ptrs(n, nullptr);
    // Frees what HDF5 allocated, however this scope is left.
    struct Reclaim {
      hid_t mem, space;
      std::vector<char*>& ptrs;
      ~Reclaim() {
#if H5_VERSION_GE(1, 12, 0)
        H5Treclaim(mem, space, H5P_DEFAULT, ptrs.data());
#else
        H5Dvlen_reclaim(mem, space, H5P_DEFAULT, ptrs.data());
#endif
      }
    } reclaim{mem, space, ptrs};
    read(mem, ptrs.data());
    for (const char* p : ptrs) out.emplace_back(p != nullptr ? p : "");
  } else {
    const std::size_t size = H5Tget_size(type);
    if (size == 0) fail("cannot read the type of " + name);
    Handle mem = type_handle(H5Tcopy(type), "cannot create string type");
    std::vector<char> buf(n * size);
    read(mem, buf.data());
    const bool space_padded = H5Tget_strpad(type) == H5T_STR_SPACEPAD;
    for (std::size_t i = 0; i < n; ++i) {
      const char* p = buf.data() + i * size;
      std::string s(p, strnlen(p, size));
      if (space_padded) s.erase(s.find_last_not_of(' ') + 1);
      out.push_back(std::move(s));
    }
  }
  return out;
}

std::vector<std::string> read_strings(hid_t file, const std::string& name, hsize_t m) {
  Handle dset = open_dataset(file, name);
  {
    Handle space = space_handle(H5Dget_space(dset), "cannot read the shape of " + name);
    expect_dims(name, dims_of(space, name), {m});
  }
  return read_string_values(dset, false, name);
}

Handle open_root_attribute(hid_t file, const char* name) {
  if (H5Aexists(file, name) <= 0)
    throw Failure(std::string("not a chainsim file (no root attribute ") + name + ")");
  return attribute_handle(H5Aopen(file, name, H5P_DEFAULT),
                          std::string("cannot open attribute ") + name);
}

std::string read_string_attribute(hid_t file, const char* name) {
  Handle attr = open_root_attribute(file, name);
  std::vector<std::string> v = read_string_values(attr, true, std::string("attribute ") + name);
  if (v.size() != 1) throw Failure(std::string("attribute ") + name + " is not a single string");
  return std::move(v[0]);
}

template <class T>
T read_scalar_attribute(hid_t file, const char* name, hid_t mem_type) {
  Handle attr = open_root_attribute(file, name);
  const std::string what = std::string("attribute ") + name;
  Handle type = type_handle(H5Aget_type(attr), "cannot read the type of " + what);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw Failure(what + " is not numeric");
  Handle space = space_handle(H5Aget_space(attr), "cannot read the shape of " + what);
  if (H5Sget_simple_extent_npoints(space) != 1) throw Failure(what + " is not a single value");
  T value{};
  check(H5Aread(attr, mem_type, &value), "cannot read " + what);
  return value;
}

// Whether a top-level group exists; a link of that name that is not a group is an error.
bool has_group(hid_t file, const char* name) {
  const std::string path = std::string("/") + name;
  if (!link_exists(file, path)) return false;
  Handle obj = checked(H5Oopen(file, path.c_str(), H5P_DEFAULT), H5Oclose, "cannot open " + path);
  if (H5Iget_type(obj) != H5I_GROUP)
    throw Failure("not a chainsim file (" + path + " is not a group)");
  return true;
}

// The values of a 1-D numeric attribute of `loc` (none for a null dataspace).
template <class T>
std::vector<T> read_array_attribute(hid_t loc, const char* name, hid_t mem_type) {
  const std::string what = std::string("/checkpoint attribute ") + name;
  Handle attr = attribute_handle(H5Aopen(loc, name, H5P_DEFAULT), "cannot open " + what);
  Handle type = type_handle(H5Aget_type(attr), "cannot read the type of " + what);
  if (H5Tget_class(type) != H5T_INTEGER) throw Failure(what + " is not an integer array");
  Handle space = space_handle(H5Aget_space(attr), "cannot read the shape of " + what);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0 || H5Sget_simple_extent_ndims(space) > 1) throw Failure(what + " is not a 1-D array");
  std::vector<T> v(static_cast<std::size_t>(n));
  if (n > 0) check(H5Aread(attr, mem_type, v.data()), "cannot read " + what);
  return v;
}

// A checkpoint is resumed only as it was written: every blob against its crc32, everything else a
// resume takes against its digest. A file from before checksums is marked unchecked.
void verify_checkpoint(hid_t g, RunResults& r) {
  Checkpoint& c = r.checkpoint;
  const htri_t has = H5Aexists(g, "checksums");
  if (has < 0) fail("cannot read the /checkpoint attributes");
  if (has == 0) {
    c.unchecked = true;
    return;
  }
  const std::string damaged = " fails its checksum: the file is damaged; rerun with --overwrite";
  std::vector<std::string> names;
  {
    Handle attr = attribute_handle(H5Aopen(g, "checksummed", H5P_DEFAULT), "cannot open /checkpoint attribute checksummed");
    names = read_string_values(attr, true, "/checkpoint attribute checksummed");
  }
  const auto sums = read_array_attribute<std::uint64_t>(g, "checksums", H5T_NATIVE_UINT64);
  const auto crcs = read_array_attribute<std::uint32_t>(g, "blob_crc32", H5T_NATIVE_UINT32);
  if (names.size() != sums.size()) throw Failure("the checkpoint's checksum list" + damaged);
  if (crcs.size() != c.blobs.size()) throw Failure("the checkpoint's blob checksums" + damaged);
  for (const auto& [name, sum] : resume_digest(r, nullptr, true, c.blob_names)) {
    const auto at = std::find(names.begin(), names.end(), name);
    if (at == names.end()) throw Failure("the checkpoint has no checksum of " + name + ": the file is damaged; rerun with --overwrite");
    if (sums[std::size_t(at - names.begin())] != sum) throw Failure("checkpoint data " + name + damaged);
  }
  for (std::size_t b = 0; b < c.blobs.size(); ++b)
    if (crc_of(c.blobs[b].data(), c.blobs[b].size()) != crcs[b]) throw Failure("checkpoint blob " + c.blob_names[b] + damaged);
}

// Plain file checks first, so the common mistakes get plain messages.
void check_readable(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw Failure(err == ENOENT ? std::string("no such file")
                                : std::string("cannot access: ") + std::strerror(err));
  }
  if (S_ISDIR(st.st_mode)) throw Failure("is a directory, not a file");
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw Failure(std::string("cannot read: ") + std::strerror(errno));
  ::close(fd);
}

// What the readers of a results file index by: a member's grain count within the per-grain
// tables (other damaged numbers give wrong numbers, not wrong memory). A flipped byte that leaves the
// layout whole can still make /members/grains 24876 in a 300-column table (`analyze` then read
// past its rows: SIGSEGV, found by the corrupt-file test).
void check_values(const RunResults& r) {
  const std::size_t n = r.has_peaks ? r.peak_value.cols : r.has_pulse ? r.max_compression.cols : 0;
  const std::size_t k = r.snapshot_request.size(), m = r.member_count();
  const std::size_t snap_n = m * k > 0 ? r.snapshot_velocity.size() / (m * k) : 0;
  const MemberTable& mt = r.members;
  for (std::size_t j = 0; j < m; ++j) {
    const std::int64_t g = mt.grains[j];
    if (g < 2 || (n > 0 && std::size_t(g) > n) || (snap_n > 0 && std::size_t(g) > snap_n))
      throw Failure("damaged values: /members/grains[" + std::to_string(j) + "] = " + std::to_string(g) +
                    " does not fit the per-grain tables");
  }
}

RunResults read_file(const std::string& path) {
  check_readable(path);
  Handle fapl = file_access_plist();
#if H5_VERSION_GE(1, 12, 0)
  const htri_t is_hdf5 = H5Fis_accessible(path.c_str(), fapl);
#else
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
#endif
  if (is_hdf5 == 0) throw Failure("not an HDF5 file");
  if (is_hdf5 < 0) fail("cannot open as HDF5");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  if (id < 0) {
    const std::string detail = hdf5_detail();
    const bool truncated = detail.find("truncated") != std::string::npos;
    throw Failure(std::string(truncated ? "truncated HDF5 file" : "cannot open HDF5 file") +
                  (detail.empty() ? "" : " (" + detail + ")"));
  }
  Handle file(id, H5Fclose);

  RunResults r;
  if (!has_group(file, "members")) throw Failure("not a chainsim file (no /members)");
  MemberTable& mt = r.members;
  mt.v_i = read_doubles(file, "/members/v_i", 1).data;
  const hsize_t m = mt.v_i.size();
  mt.p = read_vector<double>(file, "/members/p", m, H5T_NATIVE_DOUBLE);
  mt.eta = read_vector<double>(file, "/members/eta", m, H5T_NATIVE_DOUBLE);
  mt.dt = read_vector<double>(file, "/members/dt", m, H5T_NATIVE_DOUBLE);
  mt.gravity = read_vector<double>(file, "/members/gravity", m, H5T_NATIVE_DOUBLE);
  mt.mass = read_vector<double>(file, "/members/mass", m, H5T_NATIVE_DOUBLE);
  mt.diameter = read_vector<double>(file, "/members/diameter", m, H5T_NATIVE_DOUBLE);
  mt.grains = read_vector<std::int64_t>(file, "/members/grains", m, H5T_NATIVE_INT64);
  mt.method = read_strings(file, "/members/method", m);
  mt.precision = read_strings(file, "/members/precision", m);
  mt.law = read_strings(file, "/members/law", m);

  r.chainsim_version = read_string_attribute(file, "chainsim_version");
  r.git_revision = read_string_attribute(file, "git_revision");
  r.kokkos_version = read_string_attribute(file, "kokkos_version");
  r.backend = read_string_attribute(file, "backend");
  r.scene_text = read_string_attribute(file, "scene");
  r.complete = read_scalar_attribute<int>(file, "complete", H5T_NATIVE_INT) != 0;
  r.wall_seconds = read_scalar_attribute<double>(file, "wall_seconds", H5T_NATIVE_DOUBLE);
  r.grain_steps = read_scalar_attribute<double>(file, "grain_steps", H5T_NATIVE_DOUBLE);

  if ((r.has_peaks = has_group(file, "peaks"))) {
    r.peak_value = read_table(file, "/peaks/value", m);
    r.peak_time = read_table(file, "/peaks/time", m, static_cast<long long>(r.peak_value.cols));
  }
  if ((r.has_pulse = has_group(file, "pulse"))) {
    r.max_compression = read_table(file, "/pulse/max_compression", m);
    r.pulse_displacement =
        read_table(file, "/pulse/displacement", m, static_cast<long long>(r.max_compression.cols));
  }
  if ((r.has_energy = has_group(file, "energy"))) {
    r.energy_time = read_table(file, "/energy/time", m);
    const auto s = static_cast<long long>(r.energy_time.cols);
    r.energy_total = read_table(file, "/energy/total", m, s);
    r.energy_drift = read_table(file, "/energy/drift", m, s);
  }
  if ((r.has_front = has_group(file, "front"))) {
    r.front_time = read_table(file, "/front/time", m);
    const auto s = static_cast<long long>(r.front_time.cols);
    r.front_grain = read_table(file, "/front/grain", m, s);
    r.window_grains = read_table(file, "/front/window", m, s);
  }
  if (has_group(file, "snapshots")) {
    r.snapshot_request = read_doubles(file, "/snapshots/requested", 1).data;
    const hsize_t k = r.snapshot_request.size();
    r.snapshot_time = read_table(file, "/snapshots/time", m, static_cast<long long>(k));
    Array<double> v = read_doubles(file, "/snapshots/velocity", 3);
    if (v.dims[0] != m || v.dims[1] != k)
      throw Failure("/snapshots/velocity has shape " + shape_text(v.dims) + ", expected " +
                    std::to_string(m) + "x" + std::to_string(k) + "xN");
    Array<double> d = read_doubles(file, "/snapshots/displacement", 3);
    expect_dims("/snapshots/displacement", d.dims, v.dims);
    r.snapshot_velocity = std::move(v.data);
    r.snapshot_displacement = std::move(d.data);
  }

  if (!has_group(file, "status")) throw Failure("not a chainsim file (no /status)");
  r.status_code = read_vector<int>(file, "/status/code", m, H5T_NATIVE_INT);
  r.status_step = read_vector<std::int64_t>(file, "/status/step", m, H5T_NATIVE_INT64);
  r.status_time = read_vector<double>(file, "/status/time", m, H5T_NATIVE_DOUBLE);
  r.status_message = read_strings(file, "/status/message", m);

  if (has_group(file, "checkpoint")) {
    Checkpoint& c = r.checkpoint;
    c.present = true;
    Handle g = group_handle(H5Gopen2(file, "checkpoint", H5P_DEFAULT), "cannot open /checkpoint");
    Handle a = attribute_handle(H5Aopen(g, "samples_done", H5P_DEFAULT), "cannot open /checkpoint samples_done");
    check(H5Aread(a, H5T_NATIVE_INT64, &c.samples_done), "cannot read /checkpoint samples_done");
    c.energy0 = read_vector<double>(file, "/checkpoint/energy0", m, H5T_NATIVE_DOUBLE);
    c.stopped = read_vector<int>(file, "/checkpoint/stopped", m, H5T_NATIVE_INT);
    hsize_t blob_count = 0;
    {
      Handle dset = open_dataset(file, "/checkpoint/blob_names");
      Handle space = space_handle(H5Dget_space(dset), "cannot read the shape of /checkpoint/blob_names");
      const auto dims = dims_of(space, "/checkpoint/blob_names");
      if (dims.size() != 1) throw Failure("/checkpoint/blob_names is not 1-D");
      blob_count = dims[0];
    }
    c.blob_names = read_strings(file, "/checkpoint/blob_names", blob_count);
    for (std::size_t b = 0; b < c.blob_names.size(); ++b)
      c.blobs.push_back(read_array<unsigned char>(file, "/checkpoint/blobs/" + std::to_string(b), 1, H5T_NATIVE_UCHAR).data);
    verify_checkpoint(g, r);
  }
  check_values(r);
  return r;
}

#if CHAINSIM_ENABLE_MPI
// The data reaches the disk before the rename makes it the file (no empty file under the final
// name after a crash). A file system that cannot fsync (EINVAL, EROFS) is not an error; an I/O
// error or a full disk found by fsync is.
void sync_to_disk(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  const int status = ::fsync(fd), err = errno;
  ::close(fd);
  if (status != 0 && err != EINVAL && err != EROFS && err != ENOTSUP)
    throw Failure(std::string("cannot flush to disk: ") + std::strerror(err));
}
#endif

// The directory entry of a rename reaches the disk too: after a power cut the new name is there.
void sync_directory_of(const std::string& path) {
  const std::string::size_type slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);  // best effort: the file itself is already whole on the disk
  ::close(fd);
}

// Writes `bytes` to `path` (created or truncated) and flushes them to the disk. A full disk, a
// file-size limit or an I/O error is one Failure with the system's reason; `created` says
// whether the file exists by then (the caller removes it).
void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes, bool& created) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw Failure(std::string("cannot create file: ") + std::strerror(errno));
  created = true;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      throw Failure(std::string("cannot write: ") + std::strerror(err));
    }
    done += std::size_t(n);
  }
  const int synced = ::fsync(fd), err = errno;
  if (synced != 0 && err != EINVAL && err != EROFS && err != ENOTSUP) {  // those cannot sync: fine
    ::close(fd);
    throw Failure(std::string("cannot write (fsync): ") + std::strerror(err));
  }
  if (::close(fd) != 0) throw Failure(std::string("cannot write (close): ") + std::strerror(errno));
}

// The serial file: built in memory by HDF5's core driver (no backing store), then written with
// POSIX calls. HDF5 never writes to the disk itself: with it doing so, a write it could not
// finish (a full disk) left the file open inside the library, which retried the flush at exit
// and crashed (H5F__close_cb, SIGSEGV), and the same name could not be created again.
std::vector<unsigned char> serial_image(const RunResults& r, const std::string& label) {
  Handle fapl = plist_handle(H5Pcreate(H5P_FILE_ACCESS), "cannot create file access properties");
  check(H5Pset_fapl_core(fapl, 1 << 20, false), "cannot set the in-memory file driver");
  std::vector<unsigned char> image;
  write_file(r, label, whole(r), fapl, &image);
  return image;
}

#if CHAINSIM_ENABLE_MPI
// ---------------------------------------------------------------------------------------------
// The collective writer (MPI builds)

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

void abort_collective(const std::string& why) {
  const char* staging = g_collective_write;
  std::remove(staging);
  std::fprintf(stderr, "chainsim: error (rank %d): %s: %s; every rank is stopped (a failure inside a collective "
               "write), the last checkpoint is kept\n", world_rank(), staging, why.c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::abort();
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
  const int n = world_size(), me = world_rank();
  long long len = static_cast<long long>(mine.size()), total = 0;
  std::vector<long long> lens(std::size_t(n), 0);
  MPI_Allgather(&len, 1, MPI_LONG_LONG, lens.data(), 1, MPI_LONG_LONG, MPI_COMM_WORLD);
  for (long long l : lens) total += l;
  if (total > INT_MAX) throw Failure("more than 2 GB of strings to collect from the ranks");  // alike on every rank
  std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  for (int r = 0, at = 0; r < n; ++r) counts[r] = int(lens[r]), displs[r] = at, at += counts[r];
  std::string buf(all || me == 0 ? std::size_t(total) : 0, '\0');
  if (all)
    MPI_Allgatherv(mine.data(), int(len), MPI_CHAR, buf.data(), counts.data(), displs.data(), MPI_CHAR, MPI_COMM_WORLD);
  else
    MPI_Gatherv(mine.data(), int(len), MPI_CHAR, buf.data(), counts.data(), displs.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (all || me == 0)
    for (int r = 0; r < n; ++r) out.push_back(buf.substr(std::size_t(displs[r]), std::size_t(counts[r])));
  return out;
}

// This rank's part, checked before anything collective: a bad one fails alike on every rank.
void check_share(const RunResults& r, const FileShare& share) {
  validate(r);
  const std::size_t m = r.member_count();
  if (share.rows.size() != m)
    throw Failure("inconsistent share: " + std::to_string(share.rows.size()) + " rows for " + std::to_string(m) + " members");
  for (std::size_t j = 0; j < m; ++j)
    if (share.rows[j] >= share.members || (j > 0 && share.rows[j] <= share.rows[j - 1]))
      throw Failure("inconsistent share: the rows are not ascending rows of a file of " + std::to_string(share.members));
  auto width = [&](const char* name, const Table& t) {
    if (t.cols != share.grains)
      throw Failure(std::string("inconsistent share: ") + name + " has " + std::to_string(t.cols) +
                    " columns, the file N_max = " + std::to_string(share.grains));
  };
  if (r.has_peaks) width("peak_value", r.peak_value);
  if (r.has_pulse) width("max_compression", r.max_compression);
  if (r.snapshot_velocity.size() != m * r.snapshot_request.size() * share.grains)
    throw Failure("inconsistent share: snapshots are not M*K*N_max with the file's N_max");
  const Checkpoint& c = r.checkpoint;
  if (c.present && (c.energy0.size() != m || c.stopped.size() != m || c.blob_names.size() != c.blobs.size()))
    throw Failure("inconsistent share: the checkpoint does not match the members");
}

// 53 bits of a hash of the text the file takes from one rank (provenance, scene, snapshot times).
double fingerprint(const RunResults& r) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&h](const void* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<const unsigned char*>(p)[i]) * 1099511628211ull;
  };
  for (const std::string* s : {&r.chainsim_version, &r.git_revision, &r.kokkos_version, &r.backend, &r.scene_text})
    mix(s->c_str(), s->size() + 1);
  mix(r.snapshot_request.data(), r.snapshot_request.size() * sizeof(double));
  return double(h >> 11);
}

// Collective: what the file takes from any one rank is the same on all of them.
void check_agreement(const RunResults& r, const FileShare& share) {
  const char* names[] = {"M",          "N_max",        "the observers", "the samples",  "the snapshot times",
                         "complete",   "wall_seconds", "grain_steps",   "a checkpoint", "checkpoint samples_done",
                         "provenance, scene or snapshot times"};
  const double mine[] = {double(share.members),
                         double(share.grains),
                         double(r.has_peaks + 2 * r.has_pulse + 4 * r.has_energy + 8 * r.has_front),
                         double(r.energy_time.cols + r.front_time.cols),
                         double(r.snapshot_request.size()),
                         double(r.complete),
                         r.wall_seconds,
                         r.grain_steps,
                         double(r.checkpoint.present),
                         double(r.checkpoint.samples_done),
                         fingerprint(r)};
  constexpr int n = sizeof mine / sizeof mine[0];
  double lo[n], hi[n];
  MPI_Allreduce(mine, lo, n, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(mine, hi, n, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  for (int i = 0; i < n; ++i)
    if (lo[i] != hi[i]) throw Failure(std::string("the ranks disagree on ") + names[i]);
  long long rows = static_cast<long long>(share.rows.size()), total = 0;
  MPI_Allreduce(&rows, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (total != static_cast<long long>(share.members))
    throw Failure("the ranks hold " + std::to_string(total) + " rows of a file of " + std::to_string(share.members));
}

// Rank 0, after the collective close: the values of the string datasets write_file created.
void write_strings_serially(const std::string& path, const std::vector<std::pair<const char*, const std::vector<std::string>*>>& sets) {
  Handle fapl = file_access_plist();
  Handle file = file_handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl), "cannot reopen the file for its strings");
  Handle type = vlen_string_type();
  for (const auto& [name, values] : sets) {
    if (values->empty()) continue;
    Handle dset = dataset_handle(H5Dopen2(file, name, H5P_DEFAULT), std::string("cannot open ") + name);
    std::vector<const char*> ptrs;
    ptrs.reserve(values->size());
    for (const auto& v : *values) ptrs.push_back(v.c_str());
    check(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()), std::string("cannot write ") + name);
    if (!dset.close()) fail(std::string("cannot close ") + name);
  }
  if (!file.close()) fail("cannot close (flush) the file");
}
#endif

}  // namespace

#if CHAINSIM_ENABLE_MPI
std::string agree(const std::string& error) {
  const int me = world_rank(), n = world_size();
  int mine = error.empty() ? n : me, first = n;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first == n) return {};
  int len = me == first ? int(std::min<std::size_t>(error.size(), 4096)) : 0;
  MPI_Bcast(&len, 1, MPI_INT, first, MPI_COMM_WORLD);
  std::string msg = me == first ? error.substr(0, std::size_t(len)) : std::string(std::size_t(len), '\0');
  MPI_Bcast(msg.data(), len, MPI_CHAR, first, MPI_COMM_WORLD);
  return first == 0 ? msg : msg + " (rank " + std::to_string(first) + ")";
}
#endif

namespace {

// `bytes` at `path`, flushed; on failure nothing of this call's is left there.
void write_whole(const std::string& path, const std::vector<unsigned char>& bytes) {
  bool created = false;  // only a file this call created is removed on failure
  try {
    write_bytes(path, bytes, created);
  } catch (const Failure& e) {
    if (created) std::remove(path.c_str());
    throw FileError(path + ": " + e.what());
  }
}

void move_into_place(const std::string& staging, const std::string& path) {
  if (std::rename(staging.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(staging.c_str());
    throw FileError(path + ": cannot rename " + staging + " to it: " + std::strerror(err));
  }
  sync_directory_of(path);
}

}  // namespace

void write_results_partial(const RunResults& r, const std::string& partial_path) {
  QuietErrors quiet;
  std::vector<unsigned char> image;
  try {
    validate(r);
    image = serial_image(r, partial_path);
  } catch (const Failure& e) {
    throw FileError(partial_path + ": " + e.what());
  } catch (const std::bad_alloc&) {
    throw FileError(partial_path + ": out of memory while writing");
  }
  write_whole(partial_path, image);
}

void write_results(const RunResults& r, const std::string& path, const std::string& staging) {
  write_results_partial(r, staging);
  move_into_place(staging, path);
}

void write_results(const RunResults& r, const std::string& path) { write_results(r, path, path + ".tmp"); }

void replace_file(const std::string& path, const std::string& staging, const std::vector<unsigned char>& bytes) {
  write_whole(staging, bytes);
  move_into_place(staging, path);
}

#if CHAINSIM_ENABLE_MPI
void write_results_collective(const RunResults& r, const FileShare& share, const std::string& path,
                              const std::string& staging) {
  QuietErrors quiet;
  const int me = world_rank(), ranks = world_size();
  auto fail_all = [](const std::string& where, const std::string& error) {
    if (!error.empty()) throw FileError(where + ": " + error);
  };
  // 1. Checks and exchanges, failing alike on every rank; nothing exists yet when one fails.
  fail_all(staging, agree(attempt([&] { check_share(r, share); })));
  std::vector<std::string> strings, blob_lists;
  fail_all(staging, agree(attempt([&] {
    check_agreement(r, share);
    std::string mine, blobs;
    for (std::size_t j = 0; j < share.rows.size(); ++j) {
      put(mine, share.rows[j]);
      for (const std::string* v : {&r.members.method[j], &r.members.precision[j], &r.members.law[j], &r.status_message[j]})
        put(mine, *v);
    }
    strings = collect(mine, false);
    if (r.checkpoint.present)
      for (std::size_t b = 0; b < r.checkpoint.blobs.size(); ++b)
        put(blobs, r.checkpoint.blob_names[b]), put(blobs, r.checkpoint.blobs[b].size()),
            put(blobs, crc_of(r.checkpoint.blobs[b].data(), r.checkpoint.blobs[b].size()));
    blob_lists = collect(blobs, true);
  })));

  Part part;
  part.parallel = true;
  part.lead = me == 0;
  part.members = share.members;
  part.grains = share.grains;
  std::vector<std::vector<std::string>> columns(4);  // rank 0: method, precision, law, message of every member
  std::vector<std::string> blob_names;               // every rank's blobs in rank order
  fail_all(staging, agree(attempt([&] {
    for (int q = 0; q < ranks; ++q)
      for (Unpacker u{blob_lists[std::size_t(q)]}; !u.done();) {
        blob_names.push_back(u.str());
        part.blob_sizes.push_back(u.u64());
        part.blob_crc.push_back(std::uint32_t(u.u64()));
        part.blob_data.push_back(nullptr);
      }
    std::size_t first = 0;  // this rank's first blob in the file
    for (int q = 0; q < me; ++q)
      for (Unpacker u{blob_lists[std::size_t(q)]}; !u.done(); u.str(), u.u64(), u.u64()) ++first;
    for (std::size_t b = 0; b < r.checkpoint.blobs.size() && r.checkpoint.present; ++b)
      part.blob_data[first + b] = r.checkpoint.blobs[b].data();
    // This rank's share of the checksums: its rows, and rank 0 what is not per member.
    if (r.checkpoint.present) part.digest = resume_digest(r, &share.rows, me == 0, blob_names);
    if (me != 0) return;
    for (auto& c : columns) c.resize(share.members);
    for (const std::string& from : strings)
      for (Unpacker u{from}; !u.done();) {
        const std::uint64_t row = u.u64();
        if (row >= share.members) throw Failure("a rank sent a row beyond the file");
        for (auto& c : columns) c[row] = u.str();
      }
    // With POSIX first, as write_results_partial: plain messages for the common failures.
    const int fd = ::open(staging.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (fd < 0) throw Failure(std::string("cannot create file: ") + std::strerror(errno));
    ::close(fd);
  })));

  // The checksums of the whole file, on every rank (the items are in the same order on all).
  if (!part.digest.empty()) {
    std::vector<std::uint64_t> sums;
    for (const auto& item : part.digest) sums.push_back(item.second);
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    for (std::size_t i = 0; i < sums.size(); ++i) part.digest[i].second = sums[i];
  }

  // 2. Every rank writes its part; a failure here may leave other ranks inside a collective call,
  // so it ends the job (the file removed first; see g_collective_write).
  g_collective_write = staging.c_str();
  try {
    Handle fapl = file_access_plist();
    check(H5Pset_fapl_mpio(fapl, MPI_COMM_WORLD, MPI_INFO_NULL), "cannot set MPI-IO file access");
    check(H5Pset_all_coll_metadata_ops(fapl, true), "cannot set collective metadata");
    check(H5Pset_coll_metadata_write(fapl, true), "cannot set collective metadata");
    Handle xfer = plist_handle(H5Pcreate(H5P_DATASET_XFER), "cannot create transfer properties");
    check(H5Pset_dxpl_mpio(xfer, H5FD_MPIO_COLLECTIVE), "cannot set collective transfers");
    part.xfer = xfer;
    const Blocks blocks = make_blocks(share.rows, share.members);
    part.blocks = &blocks;
    write_file(r, staging, part, fapl);
  } catch (const std::exception& e) {
    abort_collective(e.what());
  }
  g_collective_write = nullptr;

  // 3. Rank 0 writes the strings, then renames; every rank learns how that went.
  std::string error = attempt([&] {
    if (me != 0) return;
    write_strings_serially(staging, {{"/members/method", &columns[0]},
                                     {"/members/precision", &columns[1]},
                                     {"/members/law", &columns[2]},
                                     {"/status/message", &columns[3]},
                                     {"/checkpoint/blob_names", &blob_names}});
    sync_to_disk(staging);
  });
  if (me == 0 && !error.empty()) std::remove(staging.c_str());
  fail_all(staging, agree(error));
  if (me == 0 && std::rename(staging.c_str(), path.c_str()) != 0) {
    error = std::string("cannot rename ") + staging + " to it: " + std::strerror(errno);
    std::remove(staging.c_str());
  } else if (me == 0) {
    sync_directory_of(path);
  }
  fail_all(path, agree(error));
}
#endif

namespace {

// ---------------------------------------------------------------------------------------------
// Reading in a child process. libhdf5 trusts a file's metadata: a few flipped bytes can make it
// read through wild pointers (H5HG_read on a damaged global heap, for one) and crash the process,
// which no check before the read can rule out. So the child reads, and the parent gets the
// results as bytes through a pipe (the same binary on both ends: host byte order) or one error.

// Every field of RunResults, for the payload both ways; a new field must be added here.
template <class R, class F>
void each_field(R& r, F&& f) {
  auto& m = r.members;
  f(m.v_i), f(m.p), f(m.eta), f(m.dt), f(m.gravity), f(m.mass), f(m.diameter), f(m.grains), f(m.method);
  f(m.precision), f(m.law);
  f(r.has_peaks), f(r.peak_value), f(r.peak_time), f(r.has_pulse), f(r.max_compression), f(r.pulse_displacement);
  f(r.has_energy), f(r.energy_time), f(r.energy_total), f(r.energy_drift);
  f(r.has_front), f(r.front_time), f(r.front_grain), f(r.window_grains);
  f(r.snapshot_request), f(r.snapshot_time), f(r.snapshot_velocity), f(r.snapshot_displacement);
  f(r.status_code), f(r.status_step), f(r.status_time), f(r.status_message);
  auto& c = r.checkpoint;
  f(c.present), f(c.samples_done), f(c.energy0), f(c.stopped), f(c.blob_names), f(c.blobs), f(c.unchecked);
  f(r.chainsim_version), f(r.git_revision), f(r.kokkos_version), f(r.backend), f(r.scene_text);
  f(r.complete), f(r.wall_seconds), f(r.grain_steps);
}

// Buffered ends of the pipe: the payload streams through (a large file's tables are not copied
// into one buffer first, which made the read of a 130 MB file take twice as long).
struct PipeOut {
  int fd;
  bool ok = true;
  std::vector<char> buf = std::vector<char>(std::size_t(1) << 16);  // larger pieces bypass it
  std::size_t used = 0;
  void raw(const char* p, std::size_t n) {
    while (ok && n > 0) {
      const ssize_t w = ::write(fd, p, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) ok = false;
      else p += w, n -= std::size_t(w);
    }
  }
  void flush() { raw(buf.data(), used), used = 0; }
  void bytes(const void* p, std::size_t n) {
    if (used + n > buf.size()) flush();
    if (n >= buf.size()) return raw(static_cast<const char*>(p), n);
    std::memcpy(buf.data() + used, p, n), used += n;
  }
};

struct Truncated {};

struct PipeIn {
  int fd;
  std::vector<char> buf = std::vector<char>(std::size_t(1) << 16);  // larger pieces bypass it
  std::size_t at = 0, end = 0;
  // Up to n bytes straight from the pipe; 0 at its end.
  std::size_t raw(char* p, std::size_t n) {
    for (;;) {
      const ssize_t r = ::read(fd, p, n);
      if (r < 0 && errno == EINTR) continue;
      return r > 0 ? std::size_t(r) : 0;
    }
  }
  void bytes(void* out, std::size_t n) {
    char* p = static_cast<char*>(out);
    const std::size_t have = std::min(n, end - at);
    std::memcpy(p, buf.data() + at, have), at += have, p += have, n -= have;
    while (n >= buf.size()) {  // large: no detour through the buffer
      const std::size_t r = raw(p, n);
      if (r == 0) throw Truncated{};
      p += r, n -= r;
    }
    while (n > 0) {
      at = 0, end = raw(buf.data(), buf.size());
      if (end == 0) throw Truncated{};
      const std::size_t k = std::min(n, end);
      std::memcpy(p, buf.data(), k), at = k, p += k, n -= k;
    }
  }
  std::string rest() {
    std::string s(buf.data() + at, end - at);
    for (std::size_t r; (r = raw(buf.data(), buf.size())) > 0;) s.append(buf.data(), r);
    return s;
  }
};

template <class Sink>
struct Packer {
  Sink& out;
  template <class T>
  void operator()(const T& x) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.bytes(&x, sizeof x);
  }
  void operator()(const std::string& s) { (*this)(std::uint64_t(s.size())), out.bytes(s.data(), s.size()); }
  void operator()(const Table& t) { (*this)(std::uint64_t(t.rows)), (*this)(std::uint64_t(t.cols)), (*this)(t.data); }
  template <class T>
  void operator()(const std::vector<T>& v) {
    (*this)(std::uint64_t(v.size()));
    if constexpr (std::is_trivially_copyable_v<T>)
      out.bytes(v.data(), v.size() * sizeof(T));
    else
      for (const T& x : v) (*this)(x);
  }
};

// The parent's end; the sizes are the child's own (this binary's), read from an intact stream.
template <class Source>
struct Unpack {
  Source& in;
  std::size_t count() {
    std::uint64_t n = 0;
    in.bytes(&n, sizeof n);
    return std::size_t(n);
  }
  template <class T>
  void operator()(T& x) {
    in.bytes(&x, sizeof x);
  }
  void operator()(std::string& s) {
    s.resize(count());
    in.bytes(s.data(), s.size());
  }
  void operator()(Table& t) {
    std::uint64_t rows = 0, cols = 0;
    in.bytes(&rows, sizeof rows), in.bytes(&cols, sizeof cols);
    t.rows = std::size_t(rows), t.cols = std::size_t(cols);
    (*this)(t.data);
  }
  template <class T>
  void operator()(std::vector<T>& v) {
    v.resize(count());
    if constexpr (std::is_trivially_copyable_v<T>)
      in.bytes(v.data(), v.size() * sizeof(T));
    else
      for (T& x : v) (*this)(x);
  }
};

// The reader's CPU time limit: a damaged file can also send libhdf5 round a loop for ever (4 of
// 500 fuzzed files at 420e20c). Far above any real read (a file reads at well over 100 MB/s; this
// allows 10 MB/s), so only a reader that is stuck meets it.
rlim_t cpu_seconds_for(const std::string& path) {
  struct stat st {};
  const double bytes = ::stat(path.c_str(), &st) == 0 ? double(st.st_size) : 0;
  return rlim_t(2 + bytes / 1e7);
}

// `compute` runs in a forked child; `emit(PipeOut&, value)` sends its value, `absorb(PipeIn&, T&)`
// takes it in the parent. A FileError of `compute` is rethrown here with its message.
template <class T, class Compute, class Emit, class Absorb>
T isolated(const std::string& path, Compute&& compute, Emit&& emit, Absorb&& absorb) {
  int fds[2];
  if (::pipe(fds) != 0) throw FileError(path + ": cannot create a pipe to the reader: " + std::strerror(errno));
#ifdef F_SETPIPE_SZ
  ::fcntl(fds[1], F_SETPIPE_SZ, 1 << 20);  // fewer round trips for a large file (Linux; best effort)
#endif
  const rlim_t cpu = cpu_seconds_for(path);
  std::fflush(nullptr);  // nothing buffered is written twice
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]), ::close(fds[1]);
    throw FileError(path + ": cannot start the reader: " + std::strerror(err));
  }
  if (pid == 0) {  // the child: only HDF5 and the pipe; _exit, so no atexit handler or buffer of the parent's runs
    ::close(fds[0]);
    // libhdf5 prints some findings on a damaged file straight to stderr: the parent's one line says it.
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) ::dup2(null, STDERR_FILENO), ::close(null);
    // A caller's crash handler (a test framework's, say) is not for this child: a crash here is
    // the finding, reported by the parent.
    for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGXCPU}) std::signal(sig, SIG_DFL);
    const rlimit no_core{0, 0}, limit{cpu, cpu + 5};
    ::setrlimit(RLIMIT_CORE, &no_core);
    ::setrlimit(RLIMIT_CPU, &limit);
    PipeOut out{fds[1]};
    std::string error;
    try {
      const auto value = compute();
      out.bytes("+", 1);
      emit(out, value);
    } catch (const FileError& e) {
      error = e.what();
    } catch (const std::bad_alloc&) {
      error = path + ": out of memory while reading";
    } catch (...) {
      error = path + ": the reader failed";
    }
    if (!error.empty()) out.bytes("-", 1), out.bytes(error.data(), error.size());
    out.flush();
    ::close(fds[1]);  // the parent goes on while this process is torn down
    ::_exit(out.ok ? 0 : 3);
  }
  ::close(fds[1]);
  // However the parent leaves, the child is reaped (and ended first if it is still reading).
  struct Child {
    pid_t pid;
    int fd;
    bool reaped = false;
    int status = 0;
    int wait() {
      ::close(fd), fd = -1;
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      reaped = true;
      return status;
    }
    ~Child() {
      if (reaped) return;
      ::kill(pid, SIGKILL);
      wait();
    }
  } child{pid, fds[0]};
  PipeIn in{fds[0]};
  T value{};
  char tag = 0;
  bool truncated = false;
  std::string error;
  try {
    in.bytes(&tag, 1);
    if (tag == '+') absorb(in, value);
    if (tag == '-') error = in.rest();
  } catch (const Truncated&) {
    truncated = true;
  }
  const int status = child.wait();
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    throw FileError(path + (sig == SIGXCPU ? ": corrupt file (the HDF5 library was stuck reading it)"
                            : sig == SIGKILL ? ": the reader was killed (out of memory reading a corrupt file?)"
                                             : ": corrupt file (the HDF5 library crashed reading it)"));
  }
  if (truncated || !WIFEXITED(status) || WEXITSTATUS(status) != 0 || (tag != '+' && tag != '-'))
    throw FileError(path + ": the reader failed");
  if (tag == '-') throw FileError(error);
  return value;
}

}  // namespace

std::string read_isolated(const std::string& path, const std::function<std::string()>& work) {
  return isolated<std::string>(
      path, work, [](PipeOut& out, const std::string& s) { out.bytes(s.data(), s.size()); },
      [](PipeIn& in, std::string& s) { s = in.rest(); });
}

RunResults read_results(const std::string& path) {
  auto read = [&path] {
    QuietErrors quiet;
    try {
      return read_file(path);
    } catch (const Failure& e) {
      throw FileError(path + ": " + e.what());
    } catch (const std::bad_alloc&) {
      throw FileError(path + ": out of memory (corrupt dataset sizes?)");
    } catch (const std::length_error&) {
      throw FileError(path + ": dataset too large (corrupt dataset sizes?)");
    }
  };
  return isolated<RunResults>(
      path, read,
      [](PipeOut& out, const RunResults& r) {
        Packer<PipeOut> p{out};
        each_field(r, p);
      },
      [](PipeIn& in, RunResults& r) {
        Unpack<PipeIn> u{in};
        each_field(r, u);
      });
}

}  // namespace chainsim
