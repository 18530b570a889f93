// The one HDF5 handle layer (see hdf5_handles.hpp).
#include "io/hdf5_handles.hpp"

#include <algorithm>
#include <cstring>

namespace chainsim::h5 {
namespace {
FailureHandler g_failure_handler = nullptr;
}  // namespace

std::string detail() {
  std::string text;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
      },
      &text);
  // System errors come as a multi-line dump of the write call ("... errno = 28, error message =
  // 'No space left on device', buf = 0x..."): the user gets the reason, on one line.
  const std::string::size_type at = text.find("error message = '");
  if (at != std::string::npos) {
    const std::string::size_type from = at + 17, to = text.find('\'', from);
    const std::string::size_type what = text.find_first_of(":,(");
    text = text.substr(0, std::min(what, at)) + ": " + text.substr(from, to == std::string::npos ? to : to - from);
  }
  std::replace_if(text.begin(), text.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
  return text;
}

void fail(const std::string& what) {
  const std::string why = detail();
  const std::string message = why.empty() ? what : what + " (" + why + ")";
  if (g_failure_handler) g_failure_handler(message);
  throw Failure(message);
}

FailureHandler set_failure_handler(FailureHandler handler) { return std::exchange(g_failure_handler, handler); }

QuietErrors::QuietErrors() {
  H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}
QuietErrors::~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

Handle checked(hid_t id, Handle::Closer closer, const std::string& what) {
  if (id < 0) fail(what);
  return Handle(id, closer);
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s;
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? "x" : "") + std::to_string(dims[i]);
  return dims.empty() ? "scalar" : s;
}

hsize_t element_count(const std::vector<hsize_t>& dims) {
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  return n;
}

Handle vlen_string_type() {
  Handle t = type_handle(H5Tcopy(H5T_C_S1), "cannot create string type");
  check(H5Tset_size(t, H5T_VARIABLE), "cannot create string type");
  check(H5Tset_cset(t, H5T_CSET_UTF8), "cannot create string type");
  return t;
}

Handle fixed_string_type(std::size_t width, H5T_cset_t cset, H5T_str_t pad) {
  Handle t = type_handle(H5Tcopy(H5T_C_S1), "cannot create string type");
  check(H5Tset_size(t, std::max<std::size_t>(width, 1)), "cannot create string type");
  if (pad != H5T_STR_NULLTERM) check(H5Tset_strpad(t, pad), "cannot create string type");
  if (cset != H5T_CSET_ASCII) check(H5Tset_cset(t, cset), "cannot create string type");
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

Handle in_memory_file_access() {
  Handle fapl = plist_handle(H5Pcreate(H5P_FILE_ACCESS), "cannot create file access properties");
  check(H5Pset_fapl_core(fapl, 1 << 20, false), "cannot set the in-memory file driver");
  return fapl;
}

std::vector<unsigned char> file_image(hid_t file) {
  check(H5Fflush(file, H5F_SCOPE_GLOBAL), "cannot flush the file");
  const ssize_t size = H5Fget_file_image(file, nullptr, 0);
  if (size < 0) fail("cannot take the file's image");
  std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
  if (H5Fget_file_image(file, bytes.data(), bytes.size()) != size) fail("cannot take the file's image");
  return bytes;
}

Handle create_group(hid_t loc, const std::string& name, bool track_times) {
  if (track_times)
    return group_handle(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                        "cannot create group " + name);
  Handle gcpl = plist_handle(H5Pcreate(H5P_GROUP_CREATE), "cannot create group properties");
  check(H5Pset_obj_track_times(gcpl, false), "cannot set group properties");
  return group_handle(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), "cannot create /" + name);
}

bool link_exists(hid_t loc, const std::string& name) {
  if (name.find_first_not_of('/') == std::string::npos) return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0;
  // Component by component: H5Lexists on "a/b" would follow an external link "a" into its file.
  for (std::string::size_type at = name.find_first_not_of('/'); at != std::string::npos;) {
    const std::string::size_type end = name.find('/', at);
    const std::string prefix = name.substr(0, end);
    at = end == std::string::npos ? end : name.find_first_not_of('/', end);
    if (H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    H5L_info_t info{};
    if (H5Lget_info(loc, prefix.c_str(), &info, H5P_DEFAULT) < 0) fail("cannot read the link " + prefix);
    if (info.type != H5L_TYPE_HARD)
      throw Failure(prefix + " is " + (info.type == H5L_TYPE_SOFT ? "a soft" : "an external") +
                    " link: chainsim reads only what is stored in the file itself");
  }
  return true;
}

void require_stored_inside(hid_t dataset, const std::string& name) {
  Handle dcpl = plist_handle(H5Dget_create_plist(dataset), "cannot read the storage of " + name);
  const H5D_layout_t layout = H5Pget_layout(dcpl);
  if (layout < 0) fail("cannot read the layout of " + name);
  if (layout == H5D_VIRTUAL)
    throw Failure(name + " is a virtual dataset: chainsim reads only what is stored in the file itself");
  const int external = H5Pget_external_count(dcpl);
  if (external < 0) fail("cannot read the storage of " + name);
  if (external > 0)
    throw Failure(name + " keeps its data in external files: chainsim reads only what is stored in the file itself");
}

Handle open_stored_dataset(hid_t loc, const std::string& name) {
  Handle set = dataset_handle(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "cannot open " + name);
  require_stored_inside(set, name);
  return set;
}

std::vector<hsize_t> dims_of(hid_t space, const std::string& name) {
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail("cannot read the shape of " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space, dims.data(), nullptr) < 0) fail("cannot read the shape of " + name);
  return dims;
}

void write_string_attribute(hid_t loc, const char* name, const std::string& value) {
  Handle type = vlen_string_type();
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create scalar dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  const char* ptr = value.c_str();
  check(H5Awrite(attr, type, &ptr), std::string("cannot write attribute ") + name);
}

void write_array_attribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, hsize_t n, const void* data) {
  Handle space = space_handle(n ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_NULL), "cannot create dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  if (n) check(H5Awrite(attr, mem_type, data), std::string("cannot write attribute ") + name);
}

std::vector<std::string> read_string_values(hid_t obj, bool is_attribute, const std::string& name) {
  Handle type = type_handle(is_attribute ? H5Aget_type(obj) : H5Dget_type(obj), "cannot read the type of " + name);
  if (H5Tget_class(type) != H5T_STRING) throw Failure(name + " is not a string");
  Handle space = space_handle(is_attribute ? H5Aget_space(obj) : H5Dget_space(obj), "cannot read the shape of " + name);
  const hssize_t npoints = H5Sget_simple_extent_npoints(space);
  if (npoints < 0) fail("cannot read the shape of " + name);
  const std::size_t n = static_cast<std::size_t>(npoints);
  std::vector<std::string> out;
  if (n == 0) return out;
  out.reserve(n);
  auto read = [&](hid_t mem_type, void* buf) {
    check(is_attribute ? H5Aread(obj, mem_type, buf) : H5Dread(obj, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf),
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

}  // namespace chainsim::h5
