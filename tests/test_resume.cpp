// Nothing lost: checkpoints, resume (bitwise), interruption by signals and by kill -9.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "hdf5_file.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::count_differences;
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

void require_same(const RunResults& a, const RunResults& b) {
  CHECK(count_differences(a.peak_value.data, b.peak_value.data) == 0);
  CHECK(count_differences(a.peak_time.data, b.peak_time.data) == 0);
  CHECK(count_differences(a.max_compression.data, b.max_compression.data) == 0);
  CHECK(count_differences(a.pulse_displacement.data, b.pulse_displacement.data) == 0);
  CHECK(count_differences(a.energy_total.data, b.energy_total.data) == 0);
  CHECK(count_differences(a.front_grain.data, b.front_grain.data) == 0);
  CHECK(count_differences(a.snapshot_velocity, b.snapshot_velocity) == 0);
  CHECK(a.status_code == b.status_code);
  CHECK(a.status_step == b.status_step);
}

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


}  // namespace

TEST_CASE("a resumed run equals the uninterrupted one, bitwise, wherever it stopped", "[resume]") {
  const Scene scene = scene_from(resume_scene);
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
    // Through the file, as a user's --resume goes.
    const fs::path file = scratch("part.h5");
    write_results(part, file.string());
    const RunResults back = read_results(file.string());
    RunOptions resume;
    resume.resume = &back;
    const RunResults rest = run_scene(scene, resume);
    CHECK(rest.complete);
    require_same(whole, rest);
  }
  fs::remove_all(scratch("").parent_path());
}

TEST_CASE("SIGINT leaves a readable incomplete file that --resume completes, kill -9 keeps the checkpoint", "[resume][signals]") {
  const fs::path scene = scratch("long.toml"), out = scratch("long.h5"), ref = scratch("ref.h5");
  std::ofstream(scene) << R"(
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
  REQUIRE(chainsim::test::chainsim_exit("run " + scene.string() + " -q -o " + ref.string()) == 0);
  const RunResults reference = read_results(ref.string());
  const auto wall = std::chrono::milliseconds(int(1000 * reference.wall_seconds));
  const fs::path partial = out.string() + ".partial";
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
