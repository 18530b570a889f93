// HDF5 persistence: a full round trip, the empty and partial cases, and every way a file can be
// wrong producing a FileError with a clear message.
#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "analysis/analysis.hpp"
#include "analysis/info.hpp"
#include "helpers.hpp"
#include "io/hdf5_file.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using chainsim::FileError;
using chainsim::RunResults;
using chainsim::Table;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A fresh directory under /tmp, removed with everything in it.
struct H5Dir : chainsim::test::TempDir {
  H5Dir() : chainsim::test::TempDir("h5") {}
};

// Distinct values everywhere, so a swapped or transposed dataset shows.
Table make_table(std::size_t rows, std::size_t cols, double base) {
  Table t(rows, cols, 0.0);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) t(r, c) = base + 100.0 * r + c + 0.25;
  return t;
}

// Three members of 5, 3 and 4 grains (N_max = 5), every observer on, NaNs where values are missing.
RunResults make_results() {
  RunResults r;
  auto& m = r.members;
  m.v_i = {1e-3, 2.5e-3, 1e-2};
  m.p = {1.5, 1.5, 2.0};
  m.eta = {0.0, 0.1, kNaN};
  m.dt = {1e-5, 2e-5, 5e-6};
  m.gravity = {0.0, 9.81, 0.0};
  m.mass = {1.0, 2.0, 0.5};
  m.diameter = {1.0, 1.0, 0.25};
  m.grains = {5, 3, 4};
  m.method = {"gear5", "velocity verlet", "gear5"};
  m.precision = {"double", "float", "double"};
  m.law = {"hertz", "power law p=2", "Hertz–Mindlin (μ)"};  // UTF-8

  const std::size_t n = 5, s = 7, k = 2;
  r.has_peaks = true;
  r.peak_value = make_table(3, n, 1.0);
  r.peak_time = make_table(3, n, 2.0);
  for (std::size_t g = 3; g < n; ++g) r.peak_value(1, g) = r.peak_time(1, g) = kNaN;  // 3 grains
  r.peak_value(2, 4) = r.peak_time(2, 4) = kNaN;                                      // 4 grains
  r.peak_value(0, 2) = kNaN;                                                          // not found

  r.has_pulse = true;
  r.max_compression = make_table(3, n, 7.0);
  r.pulse_displacement = make_table(3, n, -8.0);
  r.max_compression(1, 4) = r.pulse_displacement(1, 4) = kNaN;

  r.has_energy = true;
  r.energy_time = make_table(3, s, 3.0);
  r.energy_total = make_table(3, s, 4.0);
  r.energy_drift = make_table(3, s, -1e-9);
  r.energy_drift(1, 6) = kNaN;

  r.has_front = true;
  r.front_time = make_table(3, s, 5.0);
  r.front_grain = make_table(3, s, 0.0);
  r.window_grains = make_table(3, s, 6.0);
  r.front_grain(2, 6) = kNaN;

  r.snapshot_request = {0.5, 1.25};
  r.snapshot_time = make_table(3, k, 0.5);
  r.snapshot_velocity.resize(3 * k * n);
  r.snapshot_displacement.resize(3 * k * n);
  for (std::size_t i = 0; i < r.snapshot_velocity.size(); ++i) {
    r.snapshot_velocity[i] = 0.5 * i;
    r.snapshot_displacement[i] = -0.125 * i;
  }
  r.snapshot_velocity[7] = kNaN;

  r.status_code = {0, 2, 5};
  r.status_step = {100000, 1234, std::int64_t{1} << 40};
  r.status_time = {1.0, 0.02468, kNaN};
  r.status_message = {"", "velocity of grain 3 is NaN", "interrupted by SIGINT (checkpoint)"};

  r.chainsim_version = "0.1.0";
  r.git_revision = "1a2b3c4 dirty";
  r.kokkos_version = "4.2.0";
  r.backend = "OpenMP";
  r.scene_text = "[chain]\ngrains = [5, 3, 4]\n# a comment with spaces\n";
  r.scene_text += std::string(100000, 'x') + "\n";  // more than an attribute header can hold
  r.complete = true;
  r.wall_seconds = 12.75;
  r.grain_steps = 3.5e9;
  return r;
}

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void require_equal(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("index " << i << ": " << a[i] << " vs " << b[i]);
    REQUIRE(same(a[i], b[i]));
  }
}

void require_equal(const Table& a, const Table& b) {
  REQUIRE(a.rows == b.rows);
  REQUIRE(a.cols == b.cols);
  require_equal(a.data, b.data);
}

void require_equal(const RunResults& a, const RunResults& b) {
  require_equal(a.members.v_i, b.members.v_i);
  require_equal(a.members.p, b.members.p);
  require_equal(a.members.eta, b.members.eta);
  require_equal(a.members.dt, b.members.dt);
  require_equal(a.members.gravity, b.members.gravity);
  require_equal(a.members.mass, b.members.mass);
  require_equal(a.members.diameter, b.members.diameter);
  REQUIRE(a.members.grains == b.members.grains);
  REQUIRE(a.members.method == b.members.method);
  REQUIRE(a.members.precision == b.members.precision);
  REQUIRE(a.members.law == b.members.law);

  REQUIRE(a.has_peaks == b.has_peaks);
  require_equal(a.peak_value, b.peak_value);
  require_equal(a.peak_time, b.peak_time);
  REQUIRE(a.has_pulse == b.has_pulse);
  require_equal(a.max_compression, b.max_compression);
  require_equal(a.pulse_displacement, b.pulse_displacement);
  REQUIRE(a.has_energy == b.has_energy);
  require_equal(a.energy_time, b.energy_time);
  require_equal(a.energy_total, b.energy_total);
  require_equal(a.energy_drift, b.energy_drift);
  REQUIRE(a.has_front == b.has_front);
  require_equal(a.front_time, b.front_time);
  require_equal(a.front_grain, b.front_grain);
  require_equal(a.window_grains, b.window_grains);
  require_equal(a.snapshot_request, b.snapshot_request);
  require_equal(a.snapshot_time, b.snapshot_time);
  require_equal(a.snapshot_velocity, b.snapshot_velocity);
  require_equal(a.snapshot_displacement, b.snapshot_displacement);

  REQUIRE(a.status_code == b.status_code);
  REQUIRE(a.status_step == b.status_step);
  require_equal(a.status_time, b.status_time);
  REQUIRE(a.status_message == b.status_message);

  REQUIRE(a.chainsim_version == b.chainsim_version);
  REQUIRE(a.git_revision == b.git_revision);
  REQUIRE(a.kokkos_version == b.kokkos_version);
  REQUIRE(a.backend == b.backend);
  REQUIRE(a.scene_text == b.scene_text);
  REQUIRE(a.complete == b.complete);
  REQUIRE(a.wall_seconds == b.wall_seconds);
  REQUIRE(a.grain_steps == b.grain_steps);
}

// Three members and nothing but the required groups.
RunResults make_plain_results() {
  RunResults r = make_results();
  r.has_peaks = r.has_pulse = r.has_energy = r.has_front = false;
  r.peak_value = r.peak_time = Table{};
  r.max_compression = r.pulse_displacement = Table{};
  r.energy_time = r.energy_total = r.energy_drift = Table{};
  r.front_time = r.front_grain = r.window_grains = Table{};
  r.snapshot_request.clear();
  r.snapshot_time = Table{};
  r.snapshot_velocity.clear();
  r.snapshot_displacement.clear();
  return r;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  REQUIRE(out.good());
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

TEST_CASE("results survive a write and a read unchanged", "[hdf5]") {
  H5Dir dir;
  const std::string path = dir.file("run.h5");
  const RunResults written = make_results();
  chainsim::write_results(written, path);
  REQUIRE(fs::exists(path));
  REQUIRE_FALSE(fs::exists(path + ".partial"));

  const RunResults read = chainsim::read_results(path);
  require_equal(written, read);
  CHECK(read.max_grains() == 5);
}

TEST_CASE("a file without observers reads back without them", "[hdf5]") {
  H5Dir dir;
  const std::string path = dir.file("plain.h5");
  const RunResults written = make_plain_results();
  chainsim::write_results(written, path);
  const RunResults read = chainsim::read_results(path);
  CHECK_FALSE(read.has_peaks);
  CHECK_FALSE(read.has_pulse);
  CHECK_FALSE(read.has_energy);
  CHECK_FALSE(read.has_front);
  CHECK(read.snapshot_request.empty());
  require_equal(written, read);
}

TEST_CASE("zero-size dimensions are written and read back", "[hdf5]") {
  H5Dir dir;
  SECTION("no members, every observer on") {
    RunResults r;
    r.has_peaks = r.has_pulse = r.has_energy = r.has_front = true;
    r.peak_value = r.peak_time = Table(0, 5, 0.0);
    r.max_compression = r.pulse_displacement = Table(0, 5, 0.0);
    r.energy_time = r.energy_total = r.energy_drift = Table(0, 4, 0.0);
    r.front_time = r.front_grain = r.window_grains = Table(0, 0, 0.0);
    r.snapshot_request = {1.0, 2.0};
    r.snapshot_time = Table(0, 2, 0.0);
    const std::string path = dir.file("empty.h5");
    chainsim::write_results(r, path);
    const RunResults read = chainsim::read_results(path);
    CHECK(read.member_count() == 0);
    CHECK(read.has_peaks);
    CHECK(read.has_pulse);
    CHECK(read.has_energy);
    CHECK(read.has_front);
    require_equal(r, read);
  }
  SECTION("members, but no samples yet") {
    RunResults r = make_plain_results();
    r.has_energy = r.has_front = true;
    r.energy_time = r.energy_total = r.energy_drift = Table(3, 0, 0.0);
    r.front_time = r.front_grain = r.window_grains = Table(3, 0, 0.0);
    const std::string path = dir.file("nosamples.h5");
    chainsim::write_results(r, path);
    const RunResults read = chainsim::read_results(path);
    CHECK(read.energy_time.rows == 3);
    CHECK(read.energy_time.cols == 0);
    require_equal(r, read);
  }
}

TEST_CASE("a checkpoint is written in place and marked incomplete", "[hdf5]") {
  H5Dir dir;
  RunResults r = make_results();
  r.complete = false;
  r.status_code = {1, 1, 1};
  const std::string partial = dir.file("run.h5.partial");
  chainsim::write_results_partial(r, partial);
  REQUIRE(fs::exists(partial));
  REQUIRE_FALSE(fs::exists(dir.file("run.h5")));
  const RunResults read = chainsim::read_results(partial);
  CHECK_FALSE(read.complete);
  require_equal(r, read);

  // Overwriting a checkpoint works; finishing beside it leaves it alone (the run removes it
  // only once the file is whole on the disk: RunFiles::write_final).
  r.wall_seconds = 99.0;
  chainsim::write_results_partial(r, partial);
  CHECK(chainsim::read_results(partial).wall_seconds == 99.0);
  r.complete = true;
  chainsim::write_results(r, dir.file("run.h5"));
  CHECK(fs::exists(partial));
  CHECK(chainsim::read_results(dir.file("run.h5")).complete);
}

TEST_CASE("a checkpoint keeps its checksums through a write and a read, and a flipped blob bit fails them",
          "[hdf5][checksums]") {
  H5Dir dir;
  RunResults r = make_results();
  r.complete = false;
  auto& c = r.checkpoint;
  c.present = true;
  c.samples_done = 4;
  c.energy0 = {1.0, 2.0, kNaN};
  c.stopped = {0, 1, 0};
  c.blob_names = {"batch0/r0", "batch0/step", "batch1/r0"};
  c.blobs = {std::vector<unsigned char>(1000, 3), std::vector<unsigned char>(8, 0), std::vector<unsigned char>(40, 9)};
  const std::string path = dir.file("ckpt.h5");
  chainsim::write_results_partial(r, path);
  const RunResults back = chainsim::read_results(path);
  require_equal(r, back);
  CHECK(back.checkpoint.blobs == c.blobs);
  CHECK(back.checkpoint.blob_names == c.blob_names);
  CHECK_FALSE(back.checkpoint.unchecked);

  // A checkpoint without blobs (blob_crc32 has a null dataspace) verifies too.
  RunResults bare = r;
  bare.checkpoint.blob_names.clear(), bare.checkpoint.blobs.clear();
  chainsim::write_results_partial(bare, dir.file("bare.h5"));
  CHECK(chainsim::read_results(dir.file("bare.h5")).checkpoint.blobs.empty());

  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, "/checkpoint/blobs/2", H5P_DEFAULT);
  std::vector<unsigned char> blob(40);
  REQUIRE(H5Dread(d, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, blob.data()) >= 0);
  blob[39] ^= 0x10;
  REQUIRE(H5Dwrite(d, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, blob.data()) >= 0);
  H5Dclose(d);
  H5Fclose(f);
  REQUIRE_THROWS_WITH(
      chainsim::read_results(path),
      path + ": checkpoint blob batch1/r0 fails its checksum: the file is damaged; rerun with --overwrite");
}

TEST_CASE("complete files carry no checksums", "[hdf5][checksums]") {
  H5Dir dir;
  chainsim::write_results(make_results(), dir.file("done.h5"));
  const hid_t f = H5Fopen(dir.file("done.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  CHECK(H5Lexists(f, "checkpoint", H5P_DEFAULT) == 0);
  H5Fclose(f);
}

TEST_CASE("write_results replaces an existing file and leaves no partial file", "[hdf5]") {
  H5Dir dir;
  const std::string path = dir.file("run.h5");
  write_text(path, "an older file\n");
  RunResults r = make_results();
  chainsim::write_results(r, path);
  CHECK_FALSE(fs::exists(path + ".partial"));
  r.git_revision = "second";
  chainsim::write_results(r, path);
  CHECK_FALSE(fs::exists(path + ".partial"));
  CHECK(chainsim::read_results(path).git_revision == "second");
  CHECK(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator{}) == 1);
}

TEST_CASE("the same results give the same bytes", "[hdf5]") {
  H5Dir dir;
  chainsim::write_results(make_results(), dir.file("a.h5"));
  chainsim::write_results(make_results(), dir.file("b.h5"));
  CHECK(read_bytes(dir.file("a.h5")) == read_bytes(dir.file("b.h5")));
}

TEST_CASE("bad files give a FileError naming the problem", "[hdf5]") {
  H5Dir dir;

  SECTION("missing file") {
    const std::string path = dir.file("missing.h5");
    REQUIRE_THROWS_AS(chainsim::read_results(path), FileError);
    REQUIRE_THROWS_WITH(chainsim::read_results(path), Contains(path) && Contains("no such file"));
  }
  SECTION("a directory") {
    REQUIRE_THROWS_WITH(chainsim::read_results(dir.path.string()), Contains("is a directory"));
  }
  SECTION("a text file named .h5") {
    const std::string path = dir.file("text.h5");
    write_text(path, "this is not HDF5\n");
    REQUIRE_THROWS_AS(chainsim::read_results(path), FileError);
    REQUIRE_THROWS_WITH(chainsim::read_results(path), Contains(path + ": not an HDF5 file"));
  }
  SECTION("an empty file") {
    const std::string path = dir.file("empty.h5");
    write_text(path, "");
    REQUIRE_THROWS_WITH(chainsim::read_results(path), Contains("not an HDF5 file"));
  }
  SECTION("a truncated file") {
    const std::string full = dir.file("full.h5");
    chainsim::write_results(make_results(), full);
    const std::string bytes = read_bytes(full);
    REQUIRE(bytes.size() > 1000);
    const std::string path = dir.file("truncated.h5");
    write_text(path, bytes.substr(0, 1000));
    REQUIRE_THROWS_AS(chainsim::read_results(path), FileError);
    REQUIRE_THROWS_WITH(chainsim::read_results(path), Contains(path + ": truncated"));
  }
  SECTION("an HDF5 file without /members") {
    const std::string path = dir.file("other.h5");
    const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const hid_t g = H5Gcreate2(f, "something_else", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(g >= 0);
    H5Gclose(g);
    H5Fclose(f);
    REQUIRE_THROWS_AS(chainsim::read_results(path), FileError);
    REQUIRE_THROWS_WITH(chainsim::read_results(path),
                        Contains(path + ": not a chainsim file (no /members)"));
  }
  SECTION("an HDF5 file with /members but no datasets in it") {
    const std::string path = dir.file("hollow.h5");
    const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const hid_t g = H5Gcreate2(f, "members", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(g >= 0);
    H5Gclose(g);
    H5Fclose(f);
    REQUIRE_THROWS_WITH(chainsim::read_results(path), Contains("no /members/v_i"));
  }
}

TEST_CASE("a failed write throws FileError and leaves nothing", "[hdf5]") {
  SECTION("a directory that does not exist") {
    const std::string path = "/nonexistent-dir/x.h5";
    REQUIRE_THROWS_AS(chainsim::write_results(make_results(), path), FileError);
    REQUIRE_THROWS_WITH(chainsim::write_results(make_results(), path),
                        Contains(path + ".tmp: cannot create file"));
    CHECK_FALSE(fs::exists(path));
    CHECK_FALSE(fs::exists(path + ".tmp"));
  }
  SECTION("inconsistent results") {
    H5Dir dir;
    RunResults r = make_results();
    r.peak_time = Table(3, 4, 0.0);
    const std::string path = dir.file("bad.h5");
    REQUIRE_THROWS_WITH(chainsim::write_results(r, path), Contains("peak_time is 3x4"));
    r = make_results();
    r.status_message.pop_back();
    REQUIRE_THROWS_WITH(chainsim::write_results(r, path), Contains("status_message has 2 entries"));
    r = make_results();
    r.snapshot_velocity.pop_back();
    REQUIRE_THROWS_AS(chainsim::write_results(r, path), FileError);
    CHECK(fs::is_empty(dir.path));
  }
}

TEST_CASE("the caller's HDF5 error printing is restored", "[hdf5]") {
  H5E_auto2_t before = nullptr;
  void* before_data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &before, &before_data);
  CHECK_THROWS_AS(chainsim::read_results("/nonexistent-dir/x.h5"), FileError);
  H5E_auto2_t after = nullptr;
  void* after_data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &after, &after_data);
  CHECK(before == after);
  CHECK(before_data == after_data);
}

TEST_CASE("print_info summarises members, observers and status", "[hdf5][info]") {
  std::ostringstream os;
  chainsim::print_info(make_results(), os);
  const std::string text = os.str();
  INFO(text);
  CHECK_THAT(text, Contains("chainsim 0.1.0 (git 1a2b3c4 dirty)"));
  CHECK_THAT(text, Contains("Kokkos 4.2.0, backend OpenMP: complete"));
  CHECK_THAT(text, Contains("3 members: 1 ok, 1 non-finite, 1 interrupted"));
  CHECK_THAT(text, Contains("peaks (5 grains)"));
  CHECK_THAT(text, Contains("pulse (5 grains)"));
  CHECK_THAT(text, Contains("max compr."));
  CHECK_THAT(text, Contains("energy (7 samples)"));
  CHECK_THAT(text, Contains("snapshots at t = 0.5, 1.25"));
  CHECK_THAT(text, Contains("velocity verlet"));
  CHECK_THAT(text, Contains("non-finite: velocity of grain 3 is NaN"));
  CHECK_THAT(text, Contains("4/5"));  // member 0: the peak of grain 3 was not found
  CHECK_THAT(text, Contains("3/3"));
  CHECK_THAT(text, Contains(" 1.5 "));

  // A lattice member's p and eta belong to no law of its own: shown as "-".
  RunResults lattice = make_results();
  lattice.members.law = {"toda", "fput", "lennard_jones"};
  std::ostringstream lattice_text;
  chainsim::print_info(lattice, lattice_text);
  CHECK_THAT(lattice_text.str(), !Contains(" 1.5 "));

  RunResults r = make_plain_results();
  r.complete = false;
  std::ostringstream plain;
  chainsim::print_info(r, plain);
  CHECK_THAT(plain.str(), Contains("INCOMPLETE"));
  CHECK_THAT(plain.str(), Contains("observers: none"));
  CHECK_THAT(plain.str(), !Contains("checkpoint:"));

  r.checkpoint.present = true;
  r.checkpoint.samples_done = 7;
  r.checkpoint.blobs.resize(2);
  std::ostringstream with;
  chainsim::print_info(r, with);
  CHECK_THAT(with.str(), Contains("checkpoint: after sample 7, 2 state blobs; checksums hold"));
  r.checkpoint.unchecked = true;
  std::ostringstream old;
  chainsim::print_info(r, old);
  CHECK_THAT(old.str(), Contains("no checksums (written by an older chainsim): --resume refuses it"));
}

// Status names: tests/kernels/test_observers.cpp reaches each stop on purpose and checks its name.

namespace {

using chainsim::test::Outcome;

// `chainsim ARGS`, one OpenMP thread (150 cases in a row), stdout discarded, stderr to `err_file`.
pid_t start_cli(const std::string& args, const std::string& err_file) {
  return chainsim::test::start_cli(args, "2> " + err_file + " > /dev/null", "OMP_NUM_THREADS=1 exec");
}

Outcome finish_cli(pid_t pid, const std::string& err_file, std::chrono::milliseconds timeout) {
  return chainsim::test::finish_cli(pid, timeout, err_file);
}

Outcome run_cli(const std::string& args, const std::string& err_file, std::chrono::milliseconds timeout) {
  return finish_cli(start_cli(args, err_file), err_file, timeout);
}

// What is wrong with an outcome; empty when it succeeded or failed as it must (exit 1, one line).
std::string judge(const Outcome& o) {
  if (o.timed_out) return "hang";
  if (o.signal) return "signal " + std::to_string(o.signal);
  if (o.status == 0) return {};
  if (o.status == 1 && o.err_lines().size() == 1) return {};
  return "exit " + std::to_string(o.status) + " with " + std::to_string(o.err_lines().size()) + " lines";
}

}  // namespace

// Item 8 of issue 16: three byte flips in the first 40 KB of an output crashed info and analyze
// (7 of 150, in H5HG_read). Fails on 420e20c (signals); with the reader in a child process none.
// What the commands do with a file that reads (info's summary, the analysis) runs here too, on
// every case: under the sanitizers (asan-host) this process is the instrumented one that looks.
// The commands themselves run on every case here and on every fifth under the sanitizers, where
// 300 instrumented processes took 107 s of the stage's 140 (their one-line contract holds the
// same there; the code they run is this process's).
TEST_CASE("corrupt files: info, analyze and read_results fail with one line, never a signal or a hang",
          "[hdf5][corrupt]") {
  H5Dir dir;
  const std::string scene = dir.file("small.toml"), original = dir.file("small.h5");
  write_text(scene, R"(
[chain]
grains = 300
[kick]
v_i = [0.01, 1.0, 4.0]
[integrator]
dt = 1e-3
[run]
t_end = 2.0
sample_every = 0.1
[observe]
energy = true
front = true
pulse = true
snapshots = [1.0]
)");
  {
    const Outcome made = run_cli("run " + scene + " -q -o " + original, dir.file("run.err"), std::chrono::seconds(120));
    REQUIRE(judge(made).empty());
    REQUIRE(made.status == 0);
    CHECK(run_cli("analyze " + original, dir.file("a.err"), std::chrono::seconds(60)).status ==
          0);  // an old /analysis too
  }
  const std::string bytes = read_bytes(original);
  const std::size_t span = std::min<std::size_t>(bytes.size(), 40 * 1024);
  std::mt19937 rng(20261216);
  constexpr int kCases = 150;
  const int commands_every = chainsim::test::address_sanitizer ? 5 : 1;
  const auto limit =
      std::chrono::seconds(15);  // wall time: a stuck reader ends at 2 s of CPU, later on a loaded machine
  int ok[3] = {0, 0, 0}, analysed = 0;
  std::vector<std::string> bad;
  const std::string path = dir.file("corrupt.h5");
  const char* commands[] = {"info", "analyze"};
  for (int c = 0; c < kCases; ++c) {
    std::string copy = bytes;
    for (int f = 0; f < 3; ++f) copy[rng() % span] ^= char(1 + rng() % 255);
    const std::string name = "case " + std::to_string(c) + ": ";
    // info and analyze on copies of their own, at the same time as read_results here.
    const bool commands_run = c % commands_every == 0;
    pid_t pids[2] = {-1, -1};
    for (int k = 0; k < 2 && commands_run; ++k) {
      write_text(dir.file(commands[k]) + ".h5", copy);
      pids[k] =
          start_cli(std::string(commands[k]) + " " + dir.file(commands[k]) + ".h5", dir.file(commands[k]) + ".err");
    }
    write_text(path, copy);
    const auto start = std::chrono::steady_clock::now();
    std::optional<RunResults> read;
    try {
      read = chainsim::read_results(path);
      ++ok[2];
    } catch (const FileError& e) {
      const std::string what = e.what();
      if (what.rfind(path + ": ", 0) != 0 || what.find('\n') != std::string::npos)
        bad.push_back(name + "read_results: FileError not one line naming the file: " + what);
    } catch (const std::exception& e) {
      bad.push_back(name + "read_results threw something else than FileError: " + e.what());
    }
    if (std::chrono::steady_clock::now() - start > limit) bad.push_back(name + "read_results took over 15 s");
    if (read) {  // as info and analyze go on: a refusal is one line (their exit 1), never a crash
      try {
        std::ostringstream sink;
        chainsim::print_info(*read, sink);
        const chainsim::Analysis a = chainsim::analyze(*read);
        chainsim::print_analysis(a, sink);
        sink << chainsim::analysis_json(a);
        ++analysed;
      } catch (const std::exception& e) {
        if (std::string(e.what()).find('\n') != std::string::npos)
          bad.push_back(name + "info or analyze on what was read: not one line: " + e.what());
      }
    }
    for (int k = 0; k < 2 && commands_run; ++k) {
      const Outcome o = finish_cli(pids[k], dir.file(commands[k]) + ".err", limit);
      const std::string wrong = judge(o);
      if (!wrong.empty()) bad.push_back(name + commands[k] + ": " + wrong);
      ok[k] += o.status == 0;
    }
  }
  INFO("read fine (the flips hit unread bytes): info "
       << ok[0] << ", analyze " << ok[1] << " of " << kCases / commands_every << ", read_results " << ok[2] << " of "
       << kCases << " (analysed here: " << analysed << ")");
  std::string listing;
  for (const auto& b : bad) listing += b + "\n";
  INFO(listing);
  CHECK(bad.empty());
  CHECK(analysed > 0);  // the in-process path ran: half the flips hit bytes no reader looks at
}
