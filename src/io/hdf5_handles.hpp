// The one HDF5 handle layer: owned ids, silenced error stacks, one-line failures, typed helpers.
// Everything in chainsim that calls libhdf5 (results writer and reader, the collective writer,
// the /analysis writer) goes through it.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace chainsim::h5 {

// An HDF5 or layout failure inside src/io; the public functions prefix the path and rethrow it as
// FileError.
struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The description of the innermost entry of HDF5's error stack, on one line (e.g. "truncated
// file: eof = 1000, ..."). Must run before any other HDF5 call, which clears it.
std::string detail();

// Throws Failure("what (detail)"), or hands the message to the failure handler if one is set.
[[noreturn]] void fail(const std::string& what);

// Called by fail() instead of throwing, while set; must not return. For the collective writer,
// where a failure must not unwind (see collective_writer.cpp). Returns the previous handler.
using FailureHandler = void (*)(const std::string& message);
FailureHandler set_failure_handler(FailureHandler handler);

// Silences HDF5's automatic printing of its error stack for one scope, and restores the caller's
// handler afterwards: a caller may have its own.
class QuietErrors {
 public:
  QuietErrors();
  ~QuietErrors();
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

// A handle for `id`, or fail(what) when it is negative.
Handle checked(hid_t id, Handle::Closer closer, const std::string& what);
inline Handle file_handle(hid_t id, const std::string& what) { return checked(id, H5Fclose, what); }
inline Handle group_handle(hid_t id, const std::string& what) { return checked(id, H5Gclose, what); }
inline Handle dataset_handle(hid_t id, const std::string& what) { return checked(id, H5Dclose, what); }
inline Handle attribute_handle(hid_t id, const std::string& what) { return checked(id, H5Aclose, what); }
inline Handle space_handle(hid_t id, const std::string& what) { return checked(id, H5Sclose, what); }
inline Handle type_handle(hid_t id, const std::string& what) { return checked(id, H5Tclose, what); }
inline Handle plist_handle(hid_t id, const std::string& what) { return checked(id, H5Pclose, what); }

inline void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}

// "3x5", or "scalar" for no dimensions.
std::string shape_text(const std::vector<hsize_t>& dims);
hsize_t element_count(const std::vector<hsize_t>& dims);

// Variable-length UTF-8 strings: no length limit, and an attribute's value lives in the global
// heap, so a long scene text does not hit the 64 KiB object-header limit.
Handle vlen_string_type();
// Fixed-length strings of `width` bytes (at least 1).
Handle fixed_string_type(std::size_t width, H5T_cset_t cset = H5T_CSET_ASCII, H5T_str_t pad = H5T_STR_NULLTERM);

// File access with locking where the file system can, none where it cannot (NFS, Lustre).
Handle file_access_plist();
// File access by the in-memory (core) driver with no backing store: the file is built in memory.
Handle in_memory_file_access();
// The bytes of an (in-memory) file, flushed first.
std::vector<unsigned char> file_image(hid_t file);

// A group; `track_times` false: no modification times, so the same results give the same bytes.
Handle create_group(hid_t loc, const std::string& name, bool track_times = false);

// Whether `name` exists under `loc`. Each of its components must be a hard link: a soft or
// external link is a Failure (a file chainsim reads must not lead it to another file or object).
bool link_exists(hid_t loc, const std::string& name);
// A dataset whose values are stored in this file: a virtual dataset or external raw storage
// (which would read other files, or fill values for missing ones) is a Failure.
void require_stored_inside(hid_t dataset, const std::string& name);
Handle open_stored_dataset(hid_t loc, const std::string& name);  // H5Dopen2, then the check above
// The dimensions of a simple dataspace.
std::vector<hsize_t> dims_of(hid_t space, const std::string& name);

// Attributes of `loc`, written.
void write_string_attribute(hid_t loc, const char* name, const std::string& value);  // variable-length
void write_array_attribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, hsize_t n,
                           const void* data);  // 1-D, a null dataspace when n = 0
template <class T>
void write_scalar_attribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, T value) {
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create scalar dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  check(H5Awrite(attr, mem_type, &value), std::string("cannot write attribute ") + name);
}

// The values of a string dataset or attribute, fixed- or variable-length.
std::vector<std::string> read_string_values(hid_t obj, bool is_attribute, const std::string& name);

// One numeric value of attribute `name` of `loc`, converted to mem_type; `what` names it in errors.
template <class T>
T read_scalar_attribute(hid_t attr, hid_t mem_type, const std::string& what) {
  Handle type = type_handle(H5Aget_type(attr), "cannot read the type of " + what);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw Failure(what + " is not numeric");
  Handle space = space_handle(H5Aget_space(attr), "cannot read the shape of " + what);
  if (H5Sget_simple_extent_npoints(space) != 1) throw Failure(what + " is not a single value");
  T value{};
  check(H5Aread(attr, mem_type, &value), "cannot read " + what);
  return value;
}

// The values of a 1-D integer attribute (none for a null dataspace).
template <class T>
std::vector<T> read_integer_array_attribute(hid_t loc, const char* name, hid_t mem_type, const std::string& what) {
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

}  // namespace chainsim::h5
