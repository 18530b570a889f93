// Nothing lost: checkpoints, resume (bitwise), interruption by signals and by kill -9.
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <thread>

#include "io/hdf5_file.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::require_same;
using chainsim::test::scene_from;
namespace fs = std::filesystem;

namespace {

const char* resume_scene = R"(
[chain]
grains = 400
[kick]
v_i = [0.05, 4.0]
[integrator]
method = ["gear4", "verlet"]
dt = 5e-4
[run]
t_end = 4.0
sample_every = 0.25
[observe]
energy = true
front = true
pulse = true
snapshots = [1.0, 3.3]
)";

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("chainsim-resume-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

// Starts `chainsim args`, waits until `ready` exists (its first checkpoint), then `after` more,
// sends `sig`, returns the exit status (128 + n if killed). Waiting for the checkpoint rather
// than a fixed time keeps the test honest on a loaded machine.
int run_and_signal(const std::string& args, const fs::path& ready, std::chrono::milliseconds after, int sig) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", (std::string("exec ") + CHAINSIM_BINARY + " " + args + " 2>/dev/null").c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int waited = 0; waited < 60000 && !fs::exists(ready); waited += 5)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(after);
  ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// A stopped run `part` resumed through the file, as a user's --resume goes: written to file_name
// (in the scratch folder), read back, and run on from there.
RunResults resumed_through_file(const Scene& scene, const RunResults& part, const char* file_name) {
  const fs::path file = scratch(file_name);
  write_results(part, file.string());
  const RunResults back = read_results(file.string());
  RunOptions resume;
  resume.resume = &back;
  return run_scene(scene, resume);
}

// The scene stopped after each sample but the last, written, read back and resumed: each equals
// the run not stopped, bitwise (through file_name, in the scratch folder).
void require_resumes_after_every_sample(const Scene& scene, const char* file_name) {
  const RunResults whole = run_scene(scene);
  REQUIRE(whole.complete);
  const std::size_t samples = sample_times(scene).size();
  for (std::size_t stop_after = 1; stop_after + 1 < samples; ++stop_after) {
    INFO("stopped after sample " << stop_after);
    std::size_t seen = 0;
    RunOptions stop;
    stop.on_sample = [&](const RunProgress&) { return ++seen < stop_after; };
    const RunResults part = run_scene(scene, stop);
    REQUIRE(part.checkpoint.present);
    require_same(whole, resumed_through_file(scene, part, file_name));
  }
  fs::remove_all(scratch("").parent_path());
}

}  // namespace

// The same with every observer of issue 28: the grains' series (every 700 steps, so stops fall
// inside samples and a stop mid-sample lands between them) and snapshot accelerations.
const char* series_extra = R"(
snapshot_acceleration = true
[observe.series]
grains = { first = 1, last = 40 }
every_steps = 700
)";

TEST_CASE("a resumed run equals the uninterrupted one, bitwise, wherever it stopped", "[resume]") {
  const bool series = GENERATE(false, true);
  INFO((series ? "with" : "without") << " observe.series");
  const Scene scene = scene_from(std::string(resume_scene) + (series ? series_extra : ""));
  REQUIRE(scene.observe.series.any() == series);
  const RunResults whole = run_scene(scene);
  REQUIRE(whole.complete);
  std::mt19937 rng(20261213);
  const std::size_t samples = sample_times(scene).size();
  for (int trial = 0; trial < 4; ++trial) {
    const std::size_t stop_after = 1 + rng() % (samples - 2);
    INFO("stopped after sample " << stop_after);
    std::size_t seen = 0;
    RunOptions stop;
    stop.on_sample = [&](const RunProgress&) { return ++seen < stop_after; };
    const RunResults part = run_scene(scene, stop);
    REQUIRE_FALSE(part.complete);
    REQUIRE(part.checkpoint.present);
    CHECK(part.checkpoint.samples_done == std::int64_t(stop_after));
    const RunResults rest = resumed_through_file(scene, part, "part.h5");
    CHECK(rest.complete);
    require_same(whole, rest);
    if (series) CHECK(rest.series_velocity.size() == whole.series_velocity.size());
  }
  fs::remove_all(scratch("").parent_path());
}

TEST_CASE("a run stopped between launches, mid-sample, resumes bitwise with its series", "[resume][series]") {
  // stop_requested is asked between launches: with every_steps the launches end at the series'
  // stops, so the stop lands inside a sample with some of its stops recorded, others not.
  const Scene scene = scene_from(std::string(resume_scene) + series_extra);
  const RunResults whole = run_scene(scene);
  for (int launches : {3, 11}) {
    INFO("stopped after launch " << launches);
    int asked = 0;
    RunOptions stop;
    stop.stop_requested = [&] { return ++asked >= launches; };
    const RunResults part = run_scene(scene, stop);
    REQUIRE(part.checkpoint.present);
    require_same(whole, resumed_through_file(scene, part, "mid.h5"));
  }
  fs::remove_all(scratch("").parent_path());
}

TEST_CASE("a run resumed where its drive switches equals the one not stopped, bitwise", "[resume][drive]") {
  // The cosine switches on at 0.5 and off at 1.25, each at a sample (a checkpoint there holds the
  // history after the jump: Batch::switch_drive), and the force on every grain off between them.
  const Scene scene = scene_from(R"(
[chain]
grains = 24
gravity = 0.0
potential = "fput"
[chain.fput]
k1 = 1.0
k3 = 0.5
[drive]
grains = [2, 9]
amplitude = 0.1
period = 0.8
shape = "cosine"
start = 0.5
end = [1.25, 1.1]
[integrator]
method = ["gear6", "verlet"]
dt = 0.005
[run]
t_end = 2.0
sample_every = 0.25
[observe]
energy = true
snapshots = [1.0, 2.0]
)");
  require_resumes_after_every_sample(scene, "drive.h5");
}

TEST_CASE("a run with several drives resumed anywhere equals the one not stopped, bitwise", "[resume][drive][drives]") {
  // Two forces (a cosine switched on and off at samples, grain 9 under both), a top wall that
  // stops at speed, a floor from t = 0.25: every drive's switches and work slots in the checkpoint.
  const Scene scene = scene_from(R"(
[chain]
grains = 24
gravity = 0.0
potential = "fput"
top = "wall"
bottom = "wall"
[chain.fput]
k1 = 1.0
k3 = 0.5
[[drive]]
grains = [2, 9]
amplitude = 0.1
period = 0.8
shape = "cosine"
start = 0.5
end = 1.25
[[drive]]
grains = [9, 15]
amplitude = 0.05
period = 0.6
phase = "absolute"
start = 0.25
ramp = 0.1
[[drive]]
wall = "top"
amplitude = 0.02
period = 1.1
end = 1.5
[[drive]]
wall = "bottom"
amplitude = 0.01
period = 0.9
start = 0.25
[integrator]
method = ["gear6", "verlet", "gear4"]
dt = 0.005
[run]
t_end = 2.0
sample_every = 0.25
[observe]
energy = true
snapshots = [1.0, 2.0]
)");
  require_resumes_after_every_sample(scene, "drives.h5");
}

const char* signal_scene = R"(
[chain]
grains = 2000
[kick]
v_i = [0.01, 1.0, 6.0, 10.0]
[integrator]
dt = 2.5e-4
[run]
t_end = 40.0
sample_every = 0.1
checkpoint_every = 0.5
[observe]
energy = true
)";

// The uninterrupted run of the signal cases, made once per process: Catch runs the test case once
// per SECTION, and this run was most of its time (three times 4 s of a 13 s case).
const RunResults& signal_reference() {
  static const RunResults made = [] {
    const fs::path dir = fs::temp_directory_path() / ("chainsim-signal-reference-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream(dir / "scene.toml") << signal_scene;
    const fs::path ref = dir / "ref.h5";
    const bool ran =
        chainsim::test::chainsim_exit("run " + (dir / "scene.toml").string() + " -q -o " + ref.string()) == 0;
    RunResults r = ran ? read_results(ref.string()) : RunResults{};
    fs::remove_all(dir);
    return r;
  }();
  return made;
}

TEST_CASE("SIGINT leaves a readable incomplete file that --resume completes, kill -9 keeps the checkpoint",
          "[resume][signals]") {
  const fs::path scene = scratch("long.toml"), out = scratch("long.h5");
  std::ofstream(scene) << signal_scene;
  const RunResults& reference = signal_reference();
  REQUIRE(reference.complete);
  const auto wall = std::chrono::milliseconds(int(1000 * reference.wall_seconds));
  const fs::path partial = out.string() + ".partial";
  fs::remove(out);
  fs::remove(partial);
  INFO("uninterrupted run took " << reference.wall_seconds << " s");

  SECTION("SIGINT") {
    const int status = run_and_signal("run " + scene.string() + " -q -o " + out.string(), partial, wall / 10, SIGINT);
    CHECK(status == 130);
    REQUIRE(fs::exists(out));
    const RunResults partial = read_results(out.string());
    CHECK_FALSE(partial.complete);
    CHECK(partial.checkpoint.present);
    CHECK(chainsim::test::chainsim_exit("info " + out.string()) == 0);
    CHECK(chainsim::test::chainsim_exit("run " + scene.string() + " -q --resume -o " + out.string()) == 0);
    const RunResults resumed = read_results(out.string());
    CHECK(resumed.complete);
    CHECK_FALSE(resumed.checkpoint.present);
    require_same(reference, resumed);
  }
  SECTION("SIGTERM") {
    CHECK(run_and_signal("run " + scene.string() + " -q -o " + out.string(), partial, wall / 10, SIGTERM) == 143);
    CHECK(chainsim::test::chainsim_exit("run " + scene.string() + " -q --resume -o " + out.string()) == 0);
    require_same(reference, read_results(out.string()));
  }
  SECTION("kill -9") {
    CHECK(run_and_signal("run " + scene.string() + " -q -o " + out.string(), partial, wall / 10, SIGKILL) == 128 + 9);
    CHECK_FALSE(fs::exists(out));
    REQUIRE(fs::exists(out.string() + ".partial"));
    const RunResults last = read_results(out.string() + ".partial");
    CHECK(last.checkpoint.present);
    CHECK(chainsim::test::chainsim_exit("info " + out.string() + ".partial") == 0);
    CHECK(chainsim::test::chainsim_exit("run " + scene.string() + " -q --resume -o " + out.string()) == 0);
    CHECK_FALSE(fs::exists(out.string() + ".partial"));
    require_same(reference, read_results(out.string()));
  }
  fs::remove_all(scene.parent_path());
}

namespace {

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Flips one bit of a dataset's stored values (as a damaged disk or a bad copy would), in place.
void flip_bit(const fs::path& file, const std::string& dataset, std::size_t byte, int bit) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  REQUIRE(d >= 0);
  const hid_t type = H5Dget_type(d), space = H5Dget_space(d);
  std::vector<unsigned char> raw(std::size_t(H5Sget_simple_extent_npoints(space)) * H5Tget_size(type));
  REQUIRE(byte < raw.size());
  REQUIRE(H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) >= 0);
  raw[byte] ^= static_cast<unsigned char>(1u << bit);
  REQUIRE(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) >= 0);
  H5Tclose(type), H5Sclose(space), H5Dclose(d);
  REQUIRE(H5Fclose(f) >= 0);
}

void set_samples_done(const fs::path& file, std::int64_t value) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t g = H5Gopen2(f, "/checkpoint", H5P_DEFAULT);
  REQUIRE(g >= 0);
  const hid_t a = H5Aopen(g, "samples_done", H5P_DEFAULT);
  REQUIRE(a >= 0);
  REQUIRE(H5Awrite(a, H5T_NATIVE_INT64, &value) >= 0);
  H5Aclose(a), H5Gclose(g);
  REQUIRE(H5Fclose(f) >= 0);
}

void drop_checksums(const fs::path& file) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  for (const char* name : {"checksums", "checksummed", "blob_crc32"})
    REQUIRE(H5Adelete_by_name(f, "/checkpoint", name, H5P_DEFAULT) >= 0);
  REQUIRE(H5Fclose(f) >= 0);
}

// `chainsim run SCENE -q -o FILE --resume` with this build's binary or CHAINSIM_TEST_BINARY (the
// same cases against another build): the exit status and the non-empty lines of stderr.
std::pair<int, int> resume_cli(const fs::path& scene, const fs::path& file) {
  const char* other = std::getenv("CHAINSIM_TEST_BINARY");
  const std::string binary = other && *other ? other : CHAINSIM_BINARY;
  const fs::path err = file.string() + ".err";
  const int status = chainsim::test::exit_status("OMP_NUM_THREADS=1 " + binary + " run " + scene.string() + " -q -o " +
                                                 file.string() + " --resume > /dev/null 2> " + err.string());
  std::ifstream in(err);
  int lines = 0;
  for (std::string line; std::getline(in, line);) lines += line.find_first_not_of(" \t") != std::string::npos;
  fs::remove(err);
  return {status, lines};
}

const char* damage_scene = R"(
[chain]
grains = 200
[kick]
v_i = [0.05, 4.0]
[integrator]
method = ["gear4", "verlet"]
dt = 1e-3
[run]
t_end = 2.0
sample_every = 0.25
[observe]
energy = true
front = true
pulse = true
snapshots = [1.0]
)";

}  // namespace

// Item 11 of issue 16: a checkpoint was trusted blindly, so flipped bits or an out-of-range
// samples_done resumed into a "complete" file of wrong or NaN data. Fails on 420e20c (every
// damaged copy resumes with exit 0); now each refuses with one line and leaves the file as it was.
TEST_CASE("a damaged checkpoint refuses to resume, with one line, and the file is left untouched", "[resume][damage]") {
  const fs::path scene_file = scratch("damage.toml"), checkpoint = scratch("damage.h5");
  std::ofstream(scene_file) << damage_scene;
  const Scene scene = load_scene(scene_file.string(), {}, scene_file_readers());
  const std::size_t samples = sample_times(scene).size();
  std::size_t seen = 0;
  RunOptions stop;
  stop.on_sample = [&](const RunProgress&) { return ++seen < 3; };
  const RunResults part = run_scene(scene, stop);
  REQUIRE(part.checkpoint.present);
  write_results(part, checkpoint.string());  // what an interrupted `chainsim run` leaves at PATH

  struct Damage {
    std::string what;
    std::function<void(const fs::path&)> apply;
  };
  const std::vector<Damage> damages = {
      {"a bit of a blob", [](const fs::path& f) { flip_bit(f, "/checkpoint/blobs/0", 17, 3); }},
      {"a bit of the last blob",
       [&](const fs::path& f) {
         flip_bit(f, "/checkpoint/blobs/" + std::to_string(part.checkpoint.blobs.size() - 1), 0, 0);
       }},
      {"a bit of /members/v_i", [](const fs::path& f) { flip_bit(f, "/members/v_i", 3, 5); }},
      {"a bit of /checkpoint/energy0", [](const fs::path& f) { flip_bit(f, "/checkpoint/energy0", 8 + 6, 1); }},
      {"a bit of /checkpoint/stopped", [](const fs::path& f) { flip_bit(f, "/checkpoint/stopped", 0, 0); }},
      {"a bit of /peaks/value", [](const fs::path& f) { flip_bit(f, "/peaks/value", 8 * 5 + 2, 7); }},
      {"a bit of /energy/total", [](const fs::path& f) { flip_bit(f, "/energy/total", 8 + 7, 4); }},
      {"a bit of /status/step", [](const fs::path& f) { flip_bit(f, "/status/step", 0, 2); }},
      {"a bit of /snapshots/velocity", [](const fs::path& f) { flip_bit(f, "/snapshots/velocity", 100, 6); }},
      {"samples_done = 0", [](const fs::path& f) { set_samples_done(f, 0); }},
      {"samples_done = -1", [](const fs::path& f) { set_samples_done(f, -1); }},
      {"samples_done = the sample count", [&](const fs::path& f) { set_samples_done(f, std::int64_t(samples)); }},
      {"no checksums (a checkpoint of 420e20c)", [](const fs::path& f) { drop_checksums(f); }},
  };
  const fs::path copy = scratch("damaged.h5");
  for (const Damage& d : damages) {
    INFO(d.what);
    fs::copy_file(checkpoint, copy, fs::copy_options::overwrite_existing);
    d.apply(copy);
    const std::string before = bytes_of(copy);
    const auto [status, lines] = resume_cli(scene_file, copy);
    CHECK((status == 1 || status == 2));
    CHECK(lines == 1);
    const bool untouched = bytes_of(copy) == before;  // not CHECK(a == b): no binary dump on failure
    CHECK(untouched);
    CHECK_FALSE(fs::exists(copy.string() + ".partial"));
  }
  // The undamaged checkpoint resumes (through the CLI: its checksums hold).
  fs::copy_file(checkpoint, copy, fs::copy_options::overwrite_existing);
  CHECK(resume_cli(scene_file, copy) == std::pair<int, int>{0, 0});
  CHECK(read_results(copy.string()).complete);
  fs::remove_all(scratch("").parent_path());
}

// 0 is valid: a stop between launches inside the first sample (tests/cli/test_output_files.cpp).
TEST_CASE("resume refuses a samples_done outside [0, samples - 1] even where the checksums hold", "[resume][damage]") {
  const Scene scene = scene_from(damage_scene);
  const std::int64_t samples = std::int64_t(sample_times(scene).size());
  std::size_t seen = 0;
  RunOptions stop;
  stop.on_sample = [&](const RunProgress&) { return ++seen < 2; };
  const RunResults part = run_scene(scene, stop);
  REQUIRE(part.checkpoint.present);
  for (std::int64_t bad : {std::int64_t(-1), std::int64_t(-7), samples, samples + 5}) {
    INFO("samples_done = " << bad);
    RunResults from = part;
    from.checkpoint.samples_done = bad;
    RunOptions resume;
    resume.resume = &from;
    CHECK_THROWS_AS(run_scene(scene, resume), std::invalid_argument);
  }
  RunResults from = part;
  from.members.v_i[1] = 4.5;  // a member table that is not the scene's
  RunOptions resume;
  resume.resume = &from;
  CHECK_THROWS_AS(run_scene(scene, resume), std::invalid_argument);
}
