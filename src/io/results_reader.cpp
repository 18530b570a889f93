// The results reader: an HDF5 file to RunResults, dataset by dataset as the schema lists them,
// every shape checked, a checkpoint against its checksums.
#include "io/results_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <type_traits>
#include <variant>

#include "io/checkpoint_digest.hpp"
#include "io/hdf5_handles.hpp"
#include "io/results_schema.hpp"

namespace chainsim {
namespace {

using namespace h5;  // NOLINT: the handle layer is this file's vocabulary
using schema::Dataset;
using schema::Shape;

Handle open_dataset(hid_t file, const std::string& name) {
  if (!link_exists(file, name)) throw Failure("not a chainsim file (no " + name + ")");
  return open_stored_dataset(file, name);
}

template <class T>
struct Array {
  std::vector<hsize_t> dims;
  std::vector<T> data;
};

template <class T>
hid_t native_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, int>) return H5T_NATIVE_INT;
  if constexpr (std::is_same_v<T, unsigned char>) return H5T_NATIVE_UCHAR;
}

// A numeric dataset of the given rank, converted by HDF5 to T's native type.
template <class T>
Array<T> read_array(hid_t file, const std::string& name, std::size_t rank) {
  Handle dset = open_dataset(file, name);
  Handle type = type_handle(H5Dget_type(dset), "cannot read the type of " + name);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw Failure(name + " is not numeric");
  Handle space = space_handle(H5Dget_space(dset), "cannot read the shape of " + name);
  Array<T> a;
  a.dims = dims_of(space, name);
  if (a.dims.size() != rank)
    throw Failure(name + " has shape " + shape_text(a.dims) + ", expected " + std::to_string(rank) + "-D");
  a.data.resize(std::size_t(element_count(a.dims)));
  if (!a.data.empty())
    check(H5Dread(dset, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()), "cannot read " + name);
  return a;
}

// The extents found so far: M by the first dataset, K by /snapshots/requested, B by the blob
// names, N and S by the first dataset of each group that has them.
struct Found {
  hsize_t m = 0, k = 0, b = 0, g = 0, t = 0;  // g: by /series/grains, t: by /series/time
  long long n = -1, s = -1;  // of the group being read; -1: not yet
};

// `expected` with -1 for an extent not yet known ("N"); throws unless dims match it.
void expect_dims(const std::string& name, const std::vector<hsize_t>& dims, const std::vector<long long>& expected) {
  bool ok = dims.size() == expected.size();
  std::string text;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    ok = ok && (expected[i] < 0 || dims[i] == hsize_t(expected[i]));
    text += (i ? "x" : "") +
            (expected[i] >= 0 ? std::to_string(expected[i]) : std::string(i == 1 && expected.size() == 3 ? "K" : "N"));
  }
  if (!ok) throw Failure(name + " has shape " + shape_text(dims) + ", expected " + text);
}

// The expected dimensions of d (-1: free, bound by this dataset).
std::vector<long long> expected_dims(const Dataset& d, const Found& f) {
  const long long m = (long long)f.m, k = (long long)f.k;
  switch (d.shape) {
    case Shape::M: return {m};
    case Shape::MxN: return {m, f.n};
    case Shape::MxS: return {m, f.s};
    case Shape::MxK: return {m, k};
    case Shape::MxKxN: return {m, k, f.n};
    case Shape::K:
    case Shape::B:
    case Shape::Blobs:
    case Shape::G:
      return {-1};
    case Shape::MxT:
      return {m, -1};
    case Shape::MxTxG:
      return {m, (long long)f.t, (long long)f.g};
  }
  return {};
}

// The extents dataset d's dims fix (not named `bind`: a call with a std::vector argument finds
// std::bind by ADL wherever <functional> is in the unit, and the exact template wins).
void learn_extents(const Dataset& d, const std::vector<hsize_t>& dims, Found& f) {
  switch (d.shape) {
    case Shape::M: f.m = dims[0]; break;
    case Shape::MxN: f.n = (long long)dims[1]; break;
    case Shape::MxS: f.s = (long long)dims[1]; break;
    case Shape::MxKxN: f.n = (long long)dims[2]; break;
    case Shape::K: f.k = dims[0]; break;
    case Shape::B: f.b = dims[0]; break;
    case Shape::G:
      f.g = dims[0];
      break;
    case Shape::MxT:
      f.t = dims[1];
      break;
    case Shape::MxK:
    case Shape::Blobs:
    case Shape::MxTxG:
      break;
  }
}

std::vector<std::string> read_strings(hid_t file, const std::string& name, Found& f, const Dataset& d) {
  Handle dset = open_dataset(file, name);
  {
    Handle space = space_handle(H5Dget_space(dset), "cannot read the shape of " + name);
    const std::vector<hsize_t> dims = dims_of(space, name);
    if (d.shape == Shape::B && dims.size() != 1) throw Failure(name + " is not 1-D");
    expect_dims(name, dims, d.shape == Shape::B ? std::vector<long long>{-1} : expected_dims(d, f));
    learn_extents(d, dims, f);
  }
  return read_string_values(dset, false, name);
}

// One dataset into its field (a file without the first dataset of its group binds M from it).
void read_dataset(hid_t file, const Dataset& d, RunResults& r, Found& f) {
  const std::string path = d.path;
  const bool first = path == schema::datasets().front().path;
  std::visit(
      [&](auto* field) {
        using F = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_same_v<F, std::vector<std::string>>) {
          *field = read_strings(file, path, f, d);
        } else if constexpr (std::is_same_v<F, std::vector<std::vector<unsigned char>>>) {
          for (hsize_t b = 0; b < f.b; ++b)
            field->push_back(read_array<unsigned char>(file, path + "/" + std::to_string(b), 1).data);
        } else if constexpr (std::is_same_v<F, Table>) {
          Array<double> a = read_array<double>(file, path, 2);
          expect_dims(path, a.dims, expected_dims(d, f));
          learn_extents(d, a.dims, f);
          field->rows = a.dims[0], field->cols = a.dims[1], field->data = std::move(a.data);
        } else {
          Array<typename F::value_type> a = read_array<typename F::value_type>(file, path, std::size_t(d.rank()));
          if (!first) expect_dims(path, a.dims, expected_dims(d, f));
          learn_extents(d, a.dims, f);
          *field = std::move(a.data);
        }
      },
      d.of(r));
}

Handle open_attribute(hid_t loc, const std::string& group, const char* name) {
  if (H5Aexists(loc, name) <= 0)
    throw Failure(group == "/" ? std::string("not a chainsim file (no root attribute ") + name + ")"
                               : "not a chainsim file (no attribute " + std::string(name) + " of " + group + ")");
  return attribute_handle(H5Aopen(loc, name, H5P_DEFAULT), std::string("cannot open attribute ") + name);
}

// The scalar attributes of `group` (schema::attributes).
void read_attributes(hid_t loc, const std::string& group, RunResults& r) {
  for (const schema::Attribute& a : schema::attributes()) {
    if (group != a.group) continue;
    Handle attr = open_attribute(loc, group, a.name);
    const std::string what = (group == "/" ? std::string("attribute ") : group + " attribute ") + a.name;
    std::visit(
        [&](auto* v) {
          using T = std::remove_pointer_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::string>) {
            std::vector<std::string> s = read_string_values(attr, true, what);
            if (s.size() != 1) throw Failure(what + " is not a single string");
            *v = std::move(s[0]);
          } else if constexpr (std::is_same_v<T, bool>) {
            *v = read_scalar_attribute<int>(attr, H5T_NATIVE_INT, what) != 0;
          } else {
            *v = read_scalar_attribute<T>(attr, native_type<T>(), what);
          }
        },
        a.of(r));
  }
}

// Whether a group exists; a link of that name that is not a group is an error.
bool has_group(hid_t file, const std::string& path) {
  if (!link_exists(file, path)) return false;
  Handle obj = checked(H5Oopen(file, path.c_str(), H5P_DEFAULT), H5Oclose, "cannot open " + path);
  if (H5Iget_type(obj) != H5I_GROUP) throw Failure("not a chainsim file (" + path + " is not a group)");
  return true;
}

// A checkpoint is resumed only as it was written: every blob against its crc32, everything else a
// resume takes against its digest. A file from before checksums is marked unchecked.
void verify_checkpoint(hid_t file, RunResults& r) {
  Handle g = group_handle(H5Gopen2(file, "checkpoint", H5P_DEFAULT), "cannot open /checkpoint");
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
    Handle attr =
        attribute_handle(H5Aopen(g, "checksummed", H5P_DEFAULT), "cannot open /checkpoint attribute checksummed");
    names = read_string_values(attr, true, "/checkpoint attribute checksummed");
  }
  const auto sums =
      read_integer_array_attribute<std::uint64_t>(g, "checksums", H5T_NATIVE_UINT64, "/checkpoint attribute checksums");
  const auto crcs = read_integer_array_attribute<std::uint32_t>(g, "blob_crc32", H5T_NATIVE_UINT32,
                                                                "/checkpoint attribute blob_crc32");
  if (names.size() != sums.size()) throw Failure("the checkpoint's checksum list" + damaged);
  if (crcs.size() != c.blobs.size()) throw Failure("the checkpoint's blob checksums" + damaged);
  for (const auto& [name, sum] : resume_digest(r, nullptr, true, c.blob_names)) {
    const auto at = std::find(names.begin(), names.end(), name);
    if (at == names.end())
      throw Failure("the checkpoint has no checksum of " + name + ": the file is damaged; rerun with --overwrite");
    if (sums[std::size_t(at - names.begin())] != sum) throw Failure("checkpoint data " + name + damaged);
  }
  for (std::size_t b = 0; b < c.blobs.size(); ++b)
    if (crc_of(c.blobs[b].data(), c.blobs[b].size()) != crcs[b])
      throw Failure("checkpoint blob " + c.blob_names[b] + damaged);
}

// Plain file checks first, so the common mistakes get plain messages.
void check_readable(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw Failure(err == ENOENT ? std::string("no such file") : std::string("cannot access: ") + std::strerror(err));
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
  const schema::Extents e = schema::extents_of(r);
  const MemberTable& mt = r.members;
  for (std::size_t j = 0; j < e.m; ++j) {
    const std::int64_t g = mt.grains[j];
    bool fits = g >= 2;
    for (const auto& [group, n] : e.n) fits = fits && (n == 0 || std::size_t(g) <= n);
    if (!fits)
      throw Failure("damaged values: /members/grains[" + std::to_string(j) + "] = " + std::to_string(g) +
                    " does not fit the per-grain tables");
  }
}

Handle open_file(const std::string& path) {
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
    const std::string why = h5::detail();
    const bool truncated = why.find("truncated") != std::string::npos;
    throw Failure(std::string(truncated ? "truncated HDF5 file" : "cannot open HDF5 file") +
                  (why.empty() ? "" : " (" + why + ")"));
  }
  return Handle(id, H5Fclose);
}

}  // namespace

// Group by group in schema order; the root attributes after /members (whose absence says "not a
// chainsim file" first). A required group is one whose datasets are always present.
RunResults read_file(const std::string& path) {
  Handle file = open_file(path);
  RunResults r;
  Found found;
  for (const std::string& group : schema::groups()) {
    const auto& all = schema::datasets();
    const auto first = std::find_if(all.begin(), all.end(), [&](const Dataset& d) { return d.group() == group; });
    const schema::Presence& presence = *first->presence;
    if (!has_group(file, group)) {
      if (!presence.present) throw Failure("not a chainsim file (no " + group + ")");
      continue;
    }
    if (presence.mark) presence.mark(r);
    if (group != "/") {
      Handle g = group_handle(H5Gopen2(file, group.c_str(), H5P_DEFAULT), "cannot open " + group);
      read_attributes(g, group, r);
    }
    found.n = found.s = -1;
    for (auto d = first; d != all.end(); ++d) {
      if (d->group() != group) continue;
      // A dataset of its own presence inside another's group (/snapshots/acceleration): where it is.
      if (d->presence != &presence) {
        if (!link_exists(file, d->path)) continue;
        if (d->presence->mark) d->presence->mark(r);
      }
      read_dataset(file, *d, r, found);
    }
    if (first == all.begin()) read_attributes(file, "/", r);
  }
  if (r.checkpoint.present) verify_checkpoint(file, r);
  check_values(r);
  return r;
}

}  // namespace chainsim
