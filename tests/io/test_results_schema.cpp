// The results schema: every descriptor agrees with its field, round-trips through a file, is
// validated, read back strictly and covered by the checkpoint checksums; nothing is written that
// the schema does not list.
#include <hdf5.h>
#include <stdlib.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "helpers.hpp"
#include "io/hdf5_file.hpp"
#include "io/results_schema.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using chainsim::RunResults;
using chainsim::Table;
namespace schema = chainsim::schema;

namespace {

// A fresh directory under /tmp, removed with everything in it.
struct SchemaDir : chainsim::test::TempDir {
  SchemaDir() : chainsim::test::TempDir("schema") {}
};

// Distinct values in every field the schema lists (M = 3, N = 4, S = 5, K = 2, B = 2, T = 6, G = 3), every
// group present, a checkpoint included: each value a function of (dataset, index).
RunResults full_results() {
  const std::size_t m = 3, n = 4, s = 5, k = 2, t = 6, g = 3;
  RunResults r;
  for (const schema::Presence* p : schema::presences())  // every optional group, a new one too
    if (p->mark) p->mark(r);
  r.snapshot_request = {0.5, 1.5};
  r.checkpoint.present = true;
  r.checkpoint.blobs = {std::vector<unsigned char>(17, 5), std::vector<unsigned char>(3, 9)};
  double base = 1;
  for (const schema::Dataset& d : schema::datasets()) {
    base += 1000;
    std::visit(
        [&](auto* f) {
          using F = std::remove_pointer_t<decltype(f)>;
          if constexpr (std::is_same_v<F, Table>) {
            const std::size_t cols = d.shape == schema::Shape::MxS   ? s
                                     : d.shape == schema::Shape::MxK ? k
                                     : d.shape == schema::Shape::MxT ? t
                                                                     : n;
            *f = Table(m, cols, 0.0);
            for (std::size_t i = 0; i < f->data.size(); ++i) f->data[i] = base + 0.25 * double(i);
          } else if constexpr (std::is_same_v<F, std::vector<std::string>>) {
            const std::size_t count = d.shape == schema::Shape::B ? 2 : m;
            for (std::size_t i = 0; i < count; ++i) f->push_back(std::string(d.field) + "#" + std::to_string(i));
          } else if constexpr (std::is_same_v<F, std::vector<double>>) {
            if (d.shape == schema::Shape::K) return;  // the snapshot times, above
            const std::size_t count = d.shape == schema::Shape::MxKxN   ? m * k * n
                                      : d.shape == schema::Shape::MxTxG ? m * t * g
                                                                        : m;
            for (std::size_t i = 0; i < count; ++i) f->push_back(base + 0.5 * double(i));
          } else if constexpr (std::is_same_v<F, std::vector<std::int64_t>> || std::is_same_v<F, std::vector<int>>) {
            for (std::size_t i = 0; i < (d.shape == schema::Shape::G ? g : m); ++i)
              f->push_back(typename F::value_type(base) + typename F::value_type(2 + i));
          }
        },
        d.of(r));
  }
  r.members.grains = {2, 3, 4};  // within N = 4 (the reader checks it)
  r.chainsim_version = "0.1.0", r.git_revision = "abc", r.kokkos_version = "3.4.1", r.backend = "Serial";
  r.scene_text = "[chain]\n";
  r.wall_seconds = 2.5, r.grain_steps = 1e6, r.checkpoint.samples_done = 3;
  return r;
}

// The field of `d` in a and b hold the same bytes.
bool same_field(const schema::Dataset& d, const RunResults& a, const RunResults& b) {
  return std::visit(
      [](auto* x, auto* y) -> bool {
        using X = std::remove_pointer_t<decltype(x)>;
        if constexpr (!std::is_same_v<X, std::remove_pointer_t<decltype(y)>>) {
          return false;
        } else if constexpr (std::is_same_v<X, Table>) {
          return x->rows == y->rows && x->cols == y->cols && x->data.size() == y->data.size() &&
                 std::memcmp(x->data.data(), y->data.data(), x->data.size() * sizeof(double)) == 0;
        } else {
          return *x == *y;
        }
      },
      d.of(a), d.of(b));
}

// Every dataset path in an HDF5 file.
std::set<std::string> datasets_in(const std::string& path) {
  std::set<std::string> out;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  H5Ovisit(
      f, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        if (info->type == H5O_TYPE_DATASET) static_cast<std::set<std::string>*>(data)->insert(std::string("/") + name);
        return 0;
      },
      &out);
  H5Fclose(f);
  return out;
}

// Adds `delta` to element `at` of a numeric dataset of the file, in place.
void nudge(const std::string& path, const std::string& dataset, std::size_t at) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  REQUIRE(d >= 0);
  const hid_t space = H5Dget_space(d);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  REQUIRE(n > hssize_t(at));
  std::vector<double> v(static_cast<std::size_t>(n));
  REQUIRE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) >= 0);
  v[at] += 1;
  REQUIRE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) >= 0);
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
}

}  // namespace

TEST_CASE("each schema entry's element, shape and split agree with its field", "[schema]") {
  std::set<std::string> paths;
  for (const schema::Dataset& d : schema::datasets()) {
    INFO(d.path);
    CHECK(paths.insert(d.path).second);
    CHECK(d.path[0] == '/');
    CHECK(d.group().size() > 1);
    RunResults r;
    const schema::Field f = d.of(r);
    const schema::Element e = d.element;
    std::visit(
        [&](auto* p) {
          using F = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<F, Table>) {
            CHECK(e == schema::Element::F64);
            CHECK(d.rank() == 2);
          } else if constexpr (std::is_same_v<F, std::vector<double>>) {
            CHECK(e == schema::Element::F64);
          } else if constexpr (std::is_same_v<F, std::vector<std::int64_t>>) {
            CHECK(e == schema::Element::I64);
          } else if constexpr (std::is_same_v<F, std::vector<int>>) {
            CHECK(e == schema::Element::I32);
          } else if constexpr (std::is_same_v<F, std::vector<std::string>>) {
            CHECK(e == schema::Element::String);
          } else {
            CHECK(e == schema::Element::Bytes);
            CHECK(d.shape == schema::Shape::Blobs);
          }
        },
        f);
    // Per-member rows are what MPI ranks split; what has no M is the lead's or the ranks' blobs.
    CHECK(d.per_member() == schema::has_extent(d.shape, 'M'));
    CHECK((d.split == schema::Split::RankBlobs) == (d.shape == schema::Shape::B || d.shape == schema::Shape::Blobs));
  }
  // The datasets of a group are contiguous in the table (a group is created once, in order).
  std::vector<std::string> seen;
  for (const schema::Dataset& d : schema::datasets())
    if (seen.empty() || seen.back() != d.group()) {
      CHECK(std::find(seen.begin(), seen.end(), d.group()) == seen.end());
      seen.push_back(d.group());
    }
  CHECK(seen == schema::groups());
}

TEST_CASE("every schema entry round-trips through a file, and the file holds nothing else", "[schema][hdf5]") {
  SchemaDir dir;
  const RunResults written = full_results();
  const std::string path = dir.file("full.h5");
  chainsim::write_results_partial(written, path);
  const RunResults read = chainsim::read_results(path);
  std::set<std::string> expected;
  for (const schema::Dataset& d : schema::datasets()) {
    INFO(d.path);
    CHECK(same_field(d, written, read));
    if (d.shape == schema::Shape::Blobs)
      for (std::size_t b = 0; b < written.checkpoint.blobs.size(); ++b)
        expected.insert(std::string(d.path) + "/" + std::to_string(b));
    else
      expected.insert(d.path);
  }
  for (const schema::Attribute& a : schema::attributes()) {
    INFO(a.name);
    CHECK(std::visit(
        [](auto* x, auto* y) {
          if constexpr (std::is_same_v<decltype(x), decltype(y)>)
            return *x == *y;
          else
            return false;
        },
        a.of(written), a.of(read)));
  }
  for (const schema::Presence* p : schema::presences())
    if (p->present) CHECK(p->present(read));
  CHECK(read.checkpoint.present);
  CHECK_FALSE(read.checkpoint.unchecked);
  CHECK(datasets_in(path) == expected);
}

TEST_CASE("a file missing a dataset of the schema does not read, naming it", "[schema][hdf5]") {
  SchemaDir dir;
  for (const schema::Dataset& d : schema::datasets()) {
    if (d.shape == schema::Shape::Blobs) continue;
    INFO(d.path);
    const std::string path = dir.file("missing.h5");
    chainsim::write_results_partial(full_results(), path);
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    REQUIRE(f >= 0);
    REQUIRE(H5Ldelete(f, d.path, H5P_DEFAULT) >= 0);
    H5Fclose(f);
    // A dataset of its own presence inside another's group (/snapshots/acceleration) is optional
    // there: the file reads without it.
    const auto& all = schema::datasets();
    const auto first = std::find_if(all.begin(), all.end(), [&](const auto& e) { return e.group() == d.group(); });
    if (first->presence != d.presence) {
      CHECK_FALSE(d.present(chainsim::read_results(path)));
      continue;
    }
    CHECK_THROWS_WITH(chainsim::read_results(path), Contains(std::string("no ") + d.path));
  }
}

TEST_CASE("a field whose size does not fit its shape is refused before writing, naming it", "[schema][hdf5]") {
  SchemaDir dir;
  for (const schema::Dataset& d : schema::datasets()) {
    INFO(d.path);
    RunResults r = full_results();
    std::visit(
        [](auto* f) {
          using F = std::remove_pointer_t<decltype(f)>;
          if constexpr (std::is_same_v<F, Table>)
            *f = Table(f->rows + 1, f->cols, 0.0);  // more columns would rebind its group's N
          else
            f->pop_back();
        },
        d.of(r));
    // Fewer snapshot times or series grains: the other shapes are wrong then.
    if (d.shape == schema::Shape::K || d.shape == schema::Shape::G) continue;
    if (d.shape == schema::Shape::Blobs) {
      CHECK_THROWS_WITH(chainsim::write_results_partial(r, dir.file("bad.h5")), Contains("checkpoint.blob_names"));
      continue;
    }
    if (d.path == schema::datasets().front().path) {  // it sets M: every other field is wrong then
      CHECK_THROWS_AS(chainsim::write_results_partial(r, dir.file("bad.h5")), chainsim::FileError);
      continue;
    }
    CHECK_THROWS_WITH(chainsim::write_results_partial(r, dir.file("bad.h5")), Contains(d.field));
  }
  CHECK(fs::is_empty(dir.path));
}

TEST_CASE("the checkpoint checksums cover every numeric dataset of the schema", "[schema][hdf5][checksums]") {
  SchemaDir dir;
  for (const schema::Dataset& d : schema::datasets()) {
    if (d.element == schema::Element::String || d.shape == schema::Shape::Blobs) continue;
    INFO(d.path);
    const std::string path = dir.file("nudged.h5");
    chainsim::write_results_partial(full_results(), path);
    nudge(path, d.path, 1);
    CHECK_THROWS_WITH(chainsim::read_results(path),
                      Contains(std::string("checkpoint data ") + d.path + " fails its checksum"));
  }
}
