#include "io/profile_file.hpp"

#include <cstring>

#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"

namespace chainsim {

namespace {

using h5::Handle;

std::vector<double> read_vector(hid_t file, const std::string& name) {
  if (!h5::link_exists(file, name)) return {};
  Handle set = h5::open_stored_dataset(file, name);
  Handle type = h5::type_handle(H5Dget_type(set), "cannot read the type of " + name);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw h5::Failure(name + " is not numeric");
  Handle space = h5::space_handle(H5Dget_space(set), "cannot read the shape of " + name);
  const std::vector<hsize_t> dims = h5::dims_of(space, name);
  if (dims.size() != 1) throw h5::Failure(name + " has shape " + h5::shape_text(dims) + ": one value per grain (1-D)");
  if (dims[0] > 100000000)
    throw h5::Failure(name + " has " + std::to_string(dims[0]) + " values: more than 1e8 grains");
  std::vector<double> out(dims[0]);
  if (!out.empty())
    h5::check(H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "cannot read " + name);
  return out;
}

// memcpy, but not for 0 bytes: an empty vector's data() may be null, which memcpy must not see
// (UBSan stops the reading child there: "the reader failed" for a file with only /radius).
void copy_bytes(void* to, const void* from, std::size_t n) {
  if (n > 0) std::memcpy(to, from, n);
}

// The child hands the arrays back as bytes: the radius count, then both arrays.
std::string pack(const ProfileArrays& a) {
  const std::size_t n = a.radius.size();
  std::string out(sizeof n + (a.mass.size() + n) * sizeof(double), '\0');
  std::memcpy(out.data(), &n, sizeof n);
  copy_bytes(out.data() + sizeof n, a.radius.data(), n * sizeof(double));
  copy_bytes(out.data() + sizeof n + n * sizeof(double), a.mass.data(), a.mass.size() * sizeof(double));
  return out;
}

ProfileArrays unpack(const std::string& bytes) {
  std::size_t n = 0;
  std::memcpy(&n, bytes.data(), sizeof n);
  ProfileArrays a;
  a.radius.resize(n);
  a.mass.resize((bytes.size() - sizeof n) / sizeof(double) - n);
  copy_bytes(a.radius.data(), bytes.data() + sizeof n, n * sizeof(double));
  copy_bytes(a.mass.data(), bytes.data() + sizeof n + n * sizeof(double), a.mass.size() * sizeof(double));
  return a;
}

}  // namespace

ProfileArrays read_profile_file(const std::string& path) {
  return unpack(read_isolated(path, [&] {
    try {
      h5::QuietErrors quiet;
      Handle fapl = h5::file_access_plist();
      const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
      if (id < 0) {
        const std::string why = h5::detail();  // before any other HDF5 call clears it
        throw h5::Failure("cannot open as HDF5" + (why.empty() ? "" : " (" + why + ")"));
      }
      Handle file(id, H5Fclose);
      ProfileArrays a;
      a.mass = read_vector(file, "/mass");
      a.radius = read_vector(file, "/radius");
      if (a.mass.empty() && a.radius.empty()) throw h5::Failure("holds neither /mass nor /radius");
      return pack(a);
    } catch (const h5::Failure& e) {
      throw FileError(path + ": " + e.what());
    }
  }));
}

}  // namespace chainsim
