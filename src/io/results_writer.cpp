// The results writer: RunResults to an HDF5 file, dataset by dataset as the schema lists them.
#include "io/results_writer.hpp"

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>
#include <type_traits>
#include <variant>

#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"
#include "io/posix_files.hpp"

namespace chainsim {
namespace {

using namespace h5;  // NOLINT: the handle layer is this file's vocabulary
using schema::Dataset;
using schema::Element;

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

hid_t file_type(Element e) {
  switch (e) {
    case Element::F64: return H5T_IEEE_F64LE;
    case Element::I64: return H5T_STD_I64LE;
    case Element::I32: return H5T_STD_I32LE;
    case Element::Bytes: return H5T_STD_U8LE;
    case Element::String: break;
  }
  return H5I_INVALID_HID;
}

hid_t memory_type(Element e) {
  switch (e) {
    case Element::F64: return H5T_NATIVE_DOUBLE;
    case Element::I64: return H5T_NATIVE_INT64;
    case Element::I32: return H5T_NATIVE_INT;
    case Element::Bytes: return H5T_NATIVE_UCHAR;
    case Element::String: break;
  }
  return H5I_INVALID_HID;
}

// Which elements of a dataset this process writes (parallel only; the serial writer writes all).
enum class Mine { All, None, Rows };

void write_dataset(hid_t loc, const std::string& name, const std::vector<hsize_t>& dims, hid_t type, hid_t mem_type,
                   const void* data, const Part& part, Mine mine) {
  Handle space = space_handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                              "cannot create dataspace for " + name);
  Handle dcpl = dataset_create_plist(dims);
  Handle dset = dataset_handle(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                               "cannot create " + name);
  const hsize_t n = element_count(dims);
  if (n > 0 && !part.parallel) {
    check(H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write " + name);
  } else if (n > 0 && mine == Mine::Rows) {
    part.write_rows(dset, space, dims, mem_type, data, name);
  } else if (n > 0) {
    check(H5Sselect_none(space), "cannot select in " + name);
    if (mine == Mine::All) check(H5Sselect_all(space), "cannot select in " + name);
    const hsize_t count = mine == Mine::All ? n : 0;
    // Memory shaped as the selection: HDF5 1.10 maps any other shape to chunks element by element.
    write_selected(dset, space, count ? dims : std::vector<hsize_t>{1}, count, mem_type, data, part.xfer, name);
  }
  if (!dset.close()) fail("cannot close " + name);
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

// The checksums of a checkpoint (see checkpoint_digest.cpp). The item names are fixed-length
// strings: nothing a reader checks against lives in the global heap.
void write_checksums(hid_t g, const Part& part) {
  std::size_t width = 1;
  for (const auto& [name, sum] : part.digest) width = std::max(width, name.size() + 1);
  std::vector<char> names(part.digest.size() * width, '\0');
  std::vector<std::uint64_t> sums;
  for (std::size_t i = 0; i < part.digest.size(); ++i) {
    std::memcpy(names.data() + i * width, part.digest[i].first.data(), part.digest[i].first.size());
    sums.push_back(part.digest[i].second);
  }
  Handle type = fixed_string_type(width);
  write_array_attribute(g, "checksummed", type, type, part.digest.size(), names.data());
  write_array_attribute(g, "checksums", H5T_STD_U64LE, H5T_NATIVE_UINT64, sums.size(), sums.data());
  write_array_attribute(g, "blob_crc32", H5T_STD_U32LE, H5T_NATIVE_UINT32, part.blob_crc.size(), part.blob_crc.data());
}

// The scalar attributes of `group` (schema::attributes): the same value from every process.
void write_attributes(hid_t loc, const std::string& group, const RunResults& r) {
  for (const schema::Attribute& a : schema::attributes()) {
    if (group != a.group) continue;
    std::visit(
        [&](auto* v) {
          using T = std::remove_pointer_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::string>)
            write_string_attribute(loc, a.name, *v);
          else if constexpr (std::is_same_v<T, bool>)
            write_scalar_attribute<int>(loc, a.name, file_type(a.element), memory_type(a.element), *v ? 1 : 0);
          else
            write_scalar_attribute<T>(loc, a.name, file_type(a.element), memory_type(a.element), *v);
        },
        a.of(r));
  }
}

// Opens a group of the file: created, with its attributes (and a checkpoint's checksums) first.
Handle start_group(hid_t file, const std::string& group, const RunResults& r, const Part& part) {
  Handle g = create_group(file, group.substr(1));
  write_attributes(g, group, r);
  if (group == "/checkpoint") write_checksums(g, part);
  return g;
}

// The checkpoint blobs, /checkpoint/blobs/0..B-1: each written where this process holds it.
void write_blobs(hid_t checkpoint, const Dataset& d, const Part& part) {
  Handle blobs = create_group(checkpoint, d.name());
  for (std::size_t b = 0; b < part.blob_sizes.size(); ++b)
    write_dataset(blobs, std::to_string(b), {part.blob_sizes[b]}, file_type(d.element), memory_type(d.element),
                  part.blob_data[b], part, part.blob_data[b] ? Mine::All : Mine::None);
}

void write_one(hid_t g, const Dataset& d, const RunResults& r, const Part& part) {
  const std::vector<std::size_t> x = schema::dims(d, part.extents);
  const std::vector<hsize_t> dims(x.begin(), x.end());
  const schema::Field f = d.of(r);
  if (d.shape == schema::Shape::Blobs) return write_blobs(g, d, part);
  if (const auto* strings = std::get_if<std::vector<std::string>*>(&f))
    return write_strings(g, d.name(), dims[0], **strings, part);
  const Mine mine = d.split == schema::Split::Rows ? Mine::Rows : part.lead ? Mine::All : Mine::None;
  write_dataset(g, d.name(), dims, file_type(d.element), memory_type(d.element), schema::data_of(f), part, mine);
}

// The serial writer's Part: every row and blob of `r`.
Part whole(const RunResults& r) {
  Part part;
  part.extents = schema::extents_of(r);
  for (const auto& b : r.checkpoint.blobs) {
    part.blob_sizes.push_back(b.size()), part.blob_data.push_back(b.data());
    part.blob_crc.push_back(crc_of(b.data(), b.size()));
  }
  if (r.checkpoint.present) part.digest = resume_digest(r, nullptr, true, r.checkpoint.blob_names);
  return part;
}

// The serial file: built in memory by HDF5's core driver (no backing store), then written with
// POSIX calls. HDF5 never writes to the disk itself: with it doing so, a write it could not
// finish (a full disk) left the file open inside the library, which retried the flush at exit
// and crashed (H5F__close_cb, SIGSEGV), and the same name could not be created again.
std::vector<unsigned char> serial_image(const RunResults& r, const std::string& label) {
  Handle fapl = in_memory_file_access();
  std::vector<unsigned char> image;
  write_file(r, label, whole(r), fapl, &image);
  return image;
}

}  // namespace

void write_selected(hid_t dset, hid_t space, const std::vector<hsize_t>& mem_dims, hsize_t count, hid_t mem_type,
                    const void* data, hid_t xfer, const std::string& name) {
  Handle mem = space_handle(H5Screate_simple(int(mem_dims.size()), mem_dims.data(), nullptr),
                            "cannot create dataspace for " + name);
  if (count == 0) check(H5Sselect_none(mem), "cannot select in " + name);
  static const double nothing = 0;
  check(H5Dwrite(dset, mem_type, mem, space, xfer, count ? data : &nothing), "cannot write " + name);
}

// `image`: the serial writer builds the file in memory (core driver) and takes its bytes here
// before closing it. No persistent free-space manager: an image taken before the close lacks
// what the close would settle, and reads back as corrupt (`chainsim analyze` rewrites the whole
// file instead of reusing space in place).
void write_file(const RunResults& r, const std::string& path, const Part& part, hid_t fapl,
                std::vector<unsigned char>* image) {
  Handle file = file_handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), "cannot create HDF5 file");
  write_attributes(file, "/", r);
  Handle group;
  std::string open;
  for (const Dataset& d : schema::datasets()) {
    if (!d.present(r)) continue;
    if (d.group() != open) {
      group.close();
      group = start_group(file, d.group(), r, part);
      open = d.group();
    }
    write_one(group, d, r, part);
  }
  group.close();
  if (image) *image = file_image(file);
  if (!file.close()) fail("cannot close (flush) the file");
}

void write_results_partial(const RunResults& r, const std::string& partial_path) {
  QuietErrors quiet;
  std::vector<unsigned char> image;
  try {
    schema::validate(r);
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
  const std::string refusal = replace_refusal(path);
  if (!refusal.empty()) throw FileError(path + ": " + refusal);
  struct stat old {};
  const bool existed = ::lstat(path.c_str(), &old) == 0;
  if (existed && ::access(path.c_str(), W_OK) != 0)
    throw FileError(path + ": is read-only (mode " + fmt::format("{:04o}", old.st_mode & 07777) +
                    "): chainsim replaces only files it may write");
  write_whole(staging, bytes);
  // The replacement is the same file to its owner: same mode, same owner and group.
  if (existed) {
    const bool same_owner = old.st_uid == ::geteuid() && old.st_gid == ::getegid();
    if (::chmod(staging.c_str(), old.st_mode & 07777) != 0 ||
        (!same_owner && ::chown(staging.c_str(), old.st_uid, old.st_gid) != 0)) {
      const int err = errno;
      std::remove(staging.c_str());
      throw FileError(path + ": cannot give the new file the old one's mode and owner (" + std::strerror(err) +
                      "); it is left as it was");
    }
  }
  move_into_place(staging, path);
}

}  // namespace chainsim
