// Nothing lost, round two: the output path and its companions (PATH.lock, PATH.partial, PATH.tmp),
// concurrent runs, full disks and size limits, signals, step and memory bounds. Every case runs
// the chainsim binary as a user would. (All of these failed on 420e20c: it truncated the last
// checkpoint at the final write, let two runs share an output, deleted files it had not made,
// checked paths only after the work, and honoured a signal only at the next sample.)
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "io/hdf5_file.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::count_differences;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

fs::path scratch(const std::string& name = "") {
  const fs::path d = fs::temp_directory_path() / ("chainsim-output-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return name.empty() ? d : d / name;
}

std::string slurp(const fs::path& p) { return chainsim::test::slurp(p.string()); }

using chainsim::test::lines;
using chainsim::test::Outcome;
using chainsim::test::require_same;
using chainsim::test::run_cli;
using chainsim::test::start_cli;
using chainsim::test::wait_for;

int finish(pid_t pid) { return chainsim::test::finish_cli(pid).status; }

// Each test case starts and ends with an empty scratch folder, also when a REQUIRE stops it.
struct FreshScratch {
  FreshScratch() { fs::remove_all(scratch()); }
  ~FreshScratch() { fs::remove_all(scratch()); }
};

// A run that takes a few seconds on 2 cores, with periodic checkpoints.
const char* long_scene = R"(
[chain]
grains = 2000
[kick]
v_i = [0.01, 1.0, 6.0]
[integrator]
dt = 2.5e-4
[run]
t_end = 20.0
sample_every = 0.1
checkpoint_every = 1.0
[observe]
energy = true
)";

fs::path write_scene(const std::string& name, const std::string& text) {
  const fs::path p = scratch(name);
  std::ofstream(p) << text;
  return p;
}

// A small file system the test can fill: a tmpfs where it may mount one (root), else none.
struct SmallDisk {
  fs::path dir;
  bool mounted = false;
  explicit SmallDisk(const std::string& size) : dir(scratch("disk")) {
    fs::create_directories(dir);
    mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

}  // namespace

TEST_CASE("the output path is checked whole before any work and nothing of the user's is touched", "[output]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene);
  const std::string s = scene.string();
  auto refused = [](const Outcome& o, const std::string& text) {
    INFO(o.err);
    CHECK(o.status == 2);
    CHECK(lines(o.err) == 1);
    CHECK_THAT(o.err, Contains(text));
    CHECK(o.seconds < 10);  // the long scene takes longer: refused before the work
  };
  SECTION("a NUL byte in output.path") {
    refused(run_cli("run " + s + " --set 'output.path=\"a\\u0000b.h5\"'"), "contains a NUL byte");
    CHECK_FALSE(fs::exists("a"));
  }
  SECTION("a FIFO, even with --overwrite") {
    const fs::path fifo = scratch("fifo.h5");
    REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
    refused(run_cli("run " + s + " -o " + fifo.string() + " --overwrite"), "is not a regular file");
    CHECK(fs::is_fifo(fifo));
  }
  SECTION("PATH.partial is a directory") {
    fs::create_directories(scratch("d.h5.partial"));
    refused(run_cli("run " + s + " -o " + scratch("d.h5").string()), "d.h5.partial is a directory");
    CHECK(fs::is_directory(scratch("d.h5.partial")));
  }
  SECTION("the scene is PATH.partial") {
    const fs::path sneaky = write_scene("r.h5.partial", long_scene);
    refused(run_cli("run " + sneaky.string() + " -o " + scratch("r.h5").string() + " --overwrite"),
            "is the scene file itself");
    CHECK(slurp(sneaky) == long_scene);
    refused(run_cli("run " + sneaky.string() + " -o " + sneaky.string() + " --overwrite"), "is the scene file itself");
    CHECK(slurp(sneaky) == long_scene);
  }
  SECTION("a user's files beside the output are not chainsim's") {
    const fs::path out = scratch("o.h5");
    std::ofstream(out.string() + ".probe") << "mine";
    std::ofstream(out.string() + ".tmp") << "also mine";
    refused(run_cli("run " + s + " -o " + out.string()), "o.h5.tmp exists and is not a chainsim file");
    CHECK(slurp(out.string() + ".tmp") == "also mine");
    fs::remove(out.string() + ".tmp");
    std::ofstream(out.string() + ".lock") << "my notes";
    refused(run_cli("run " + s + " -o " + out.string()), "o.h5.lock exists and is not a chainsim lock file");
    CHECK(slurp(out.string() + ".lock") == "my notes");
    fs::remove(out.string() + ".lock");
    const Outcome ok = run_cli("run " + s + " -q -o " + out.string() + " --set run.t_end=0.5");
    CHECK(ok.status == 0);
    CHECK(slurp(out.string() + ".probe") == "mine");
    CHECK_FALSE(fs::exists(out.string() + ".lock"));
    CHECK_FALSE(fs::exists(out.string() + ".tmp"));
  }
}

TEST_CASE("a checkpoint left by kill -9 is neither replaced by a new run nor lost", "[output][signals]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene), out = scratch("k.h5"), ref = scratch("ref.h5");
  const std::string partial = out.string() + ".partial";
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  const pid_t pid = start_cli("run " + scene.string() + " -q -o " + out.string());
  REQUIRE(wait_for([&] { return fs::exists(partial); }));
  std::this_thread::sleep_for(300ms);
  ::kill(pid, SIGKILL);
  CHECK(finish(pid) == 128 + SIGKILL);
  REQUIRE(fs::exists(partial));
  CHECK(fs::exists(out.string() + ".lock"));  // stale: its holder is gone
  const std::string before = slurp(partial);

  const Outcome again = run_cli("run " + scene.string() + " -q -o " + out.string());
  INFO(again.err);
  CHECK(again.status == 2);
  CHECK_THAT(again.err, Contains("a checkpoint exists"));
  CHECK_THAT(again.err, Contains("--resume to continue it, or --overwrite to discard it"));
  CHECK(slurp(partial) == before);

  // The aftermath of a kill -9 during the final write: a half-written PATH.tmp beside the
  // checkpoint. --resume takes the checkpoint, replaces the leftover, and ends bitwise equal.
  std::ofstream(out.string() + ".tmp", std::ios::binary) << before.substr(0, before.size() / 2);
  const Outcome resumed = run_cli("run " + scene.string() + " -o " + out.string() + " --resume");
  INFO(resumed.err);
  CHECK(resumed.status == 0);
  CHECK_THAT(resumed.err, Contains("resuming from " + partial));
  require_same(read_results(ref.string()), read_results(out.string()));
  CHECK_FALSE(fs::exists(partial));
  CHECK_FALSE(fs::exists(out.string() + ".tmp"));
  CHECK_FALSE(fs::exists(out.string() + ".lock"));
}

TEST_CASE("kill -9 during the final write keeps the last checkpoint and resume completes bitwise",
          "[output][signals]") {
  const FreshScratch fresh;
  // Large snapshots at the end make the final file (and its write) big, so that the kill lands
  // inside it: the run is killed the moment PATH.tmp appears after the last checkpoint.
  const fs::path scene = write_scene("big.toml", R"(
[chain]
grains = 20000
[kick]
v_i = [0.5, 6.0, 9.0]
[integrator]
dt = 1e-3
[run]
t_end = 2.0
sample_every = 0.5
checkpoint_every = 1.0
active_window = false
[observe]
snapshots = [1.9, 1.91, 1.92, 1.93, 1.94, 1.95, 1.96, 1.97, 1.98, 1.99, 2.0]
)");
  const fs::path ref = scratch("ref.h5");
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  const RunResults reference = read_results(ref.string());
  // The window (PATH.tmp being written) is short: try until a kill lands in it, and hold the
  // invariant at every try: the file is complete, or the checkpoint resumes bitwise.
  int inside = 0;
  for (int attempt = 0; attempt < 8 && inside < 2; ++attempt) {
    const fs::path out = scratch("f" + std::to_string(attempt) + ".h5");
    const std::string partial = out.string() + ".partial", tmp = out.string() + ".tmp";
    const pid_t pid = start_cli("run " + scene.string() + " -q -o " + out.string());
    REQUIRE(wait_for([&] { return fs::exists(partial); }));  // the checkpoint at t = 1
    struct stat st {};
    while (::stat(tmp.c_str(), &st) != 0 && ::stat(out.c_str(), &st) != 0) {
    }  // busy: the final write has begun (or ended)
    ::kill(pid, SIGKILL);
    CHECK(finish(pid) == 128 + SIGKILL);
    if (fs::exists(out)) {  // too late: the rename was done
      CHECK(read_results(out.string()).complete);
      continue;
    }
    ++inside;
    REQUIRE(fs::exists(partial));
    CHECK(read_results(partial).checkpoint.present);
    const Outcome resumed = run_cli("run " + scene.string() + " -q -o " + out.string() + " --resume");
    INFO(resumed.err);
    CHECK(resumed.status == 0);
    require_same(reference, read_results(out.string()));
  }
  CHECK(inside >= 1);
}

TEST_CASE("a second run on the same output refuses at start and the first finishes untouched", "[output]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene), out = scratch("c.h5"), ref = scratch("ref.h5");
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  const pid_t first = start_cli("run " + scene.string() + " -q -o " + out.string());
  REQUIRE(wait_for([&] { return !slurp(out.string() + ".lock").empty(); }));
  for (const char* flags : {"", " --overwrite", " --resume"}) {
    const Outcome second = run_cli("run " + scene.string() + " -q -o " + out.string() + std::string(flags));
    INFO(second.err);
    CHECK(second.status == 2);
    CHECK(lines(second.err) == 1);
    CHECK_THAT(second.err, Contains("another chainsim run is writing it (pid " + std::to_string(first)));
  }
  CHECK(finish(first) == 0);
  require_same(read_results(ref.string()), read_results(out.string()));
  CHECK_FALSE(fs::exists(out.string() + ".lock"));
}

TEST_CASE("resume takes the newest checkpoint of PATH and PATH.partial", "[output][signals]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene), out = scratch("n.h5"), ref = scratch("ref.h5");
  const std::string partial = out.string() + ".partial";
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  // An early SIGINT leaves PATH (interrupted), a resumed run killed later leaves a newer PATH.partial.
  pid_t pid = start_cli("run " + scene.string() + " -q -o " + out.string());
  REQUIRE(wait_for([&] { return fs::exists(partial); }));
  ::kill(pid, SIGINT);
  CHECK(finish(pid) == 130);
  const double t_path = read_results(out.string()).status_time[0];
  pid = start_cli("run " + scene.string() + " -q --resume -o " + out.string());
  REQUIRE(wait_for([&] { return fs::exists(partial) && read_results(partial).status_time[0] > t_path + 2; }));
  ::kill(pid, SIGKILL);
  finish(pid);
  const Outcome resumed = run_cli("run " + scene.string() + " -o " + out.string() + " --resume");
  INFO(resumed.err);
  CHECK(resumed.status == 0);
  CHECK_THAT(resumed.err, Contains("resuming from " + partial));
  CHECK_THAT(resumed.err, Contains(out.string() + " holds an older checkpoint"));
  require_same(read_results(ref.string()), read_results(out.string()));
}

TEST_CASE("a full disk or a size limit at a write gives one line and exit 1 and keeps the checkpoint", "[output]") {
  const FreshScratch fresh;
  // The final file is much larger than the checkpoints: its 81 snapshots are taken at the end
  // (the checkpoints hold them as NaN, which compresses away).
  std::string snapshots;
  for (int k = 0; k <= 80; ++k) snapshots += (k ? ", " : "") + std::to_string(18.0 + 0.025 * k);
  const fs::path scene = write_scene("grow.toml", std::string(R"(
[chain]
grains = 4000
[kick]
v_i = [0.5, 6.0]
[integrator]
dt = 5e-4
precision = "float"
[run]
t_end = 20.0
sample_every = 2.5
checkpoint_every = 5.0
[observe]
snapshots = [)") + snapshots + "]\n");
  const fs::path ref = scratch("ref.h5");
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  const RunResults reference = read_results(ref.string());
  const auto whole = fs::file_size(ref), half = whole / 2;  // half: more than a checkpoint

  auto check_kept = [&](const Outcome& o, const fs::path& out, const std::string& reason) {
    INFO(o.err);
    CHECK(o.status == 1);
    CHECK(lines(o.err) == 1);
    CHECK_THAT(o.err, Contains(reason));
    CHECK_THAT(o.err, Contains("the last checkpoint is kept in " + out.string() + ".partial"));
    CHECK_FALSE(fs::exists(out));
    CHECK_FALSE(fs::exists(out.string() + ".tmp"));
    REQUIRE(fs::exists(out.string() + ".partial"));
    CHECK(fs::file_size(out.string() + ".partial") < half);
    // Where there is room again, --resume completes it, bitwise.
    const fs::path moved = scratch("moved-" + out.filename().string());
    fs::copy_file(out.string() + ".partial", moved.string() + ".partial");
    const Outcome resumed = run_cli("run " + scene.string() + " -q --resume -o " + moved.string());
    CHECK(resumed.status == 0);
    require_same(reference, read_results(moved.string()));
  };
  SECTION("file-size limit (ulimit -f, SIGXFSZ ignored): EFBIG at the final write") {
    const fs::path out = scratch("limit.h5");
    const std::string blocks = std::to_string(half / 512);  // dash counts 512-byte blocks
    check_kept(
        run_cli("run " + scene.string() + " -q -o " + out.string(), "trap '' XFSZ; ulimit -f " + blocks + "; exec"),
        out, "File too large");
  }
  SECTION("file-size limit at the periodic writes too: warned, the run goes on, nothing half-written") {
    const fs::path out = scratch("tiny-limit.h5");
    const Outcome o = run_cli("run " + scene.string() + " -q -o " + out.string(), "trap '' XFSZ; ulimit -f 16; exec");
    INFO(o.err);
    CHECK(o.status == 1);
    CHECK_THAT(o.err, Contains("chainsim: warning: checkpoint at t = 5 not written"));
    CHECK_THAT(o.err, Contains("File too large"));
    CHECK_THAT(o.err, Contains("the run goes on"));
    CHECK_THAT(o.err, Contains("chainsim: error: " + out.string() + ".tmp"));
    CHECK_FALSE(fs::exists(out));
    CHECK_FALSE(fs::exists(out.string() + ".tmp"));
    CHECK_FALSE(fs::exists(out.string() + ".partial"));
  }
  SECTION("a full disk (tmpfs), where this test may mount one") {
    SmallDisk disk(std::to_string(whole));  // room for two checkpoints, not a checkpoint and the file
    if (!disk.mounted) {
      chainsim::test::skip("cannot mount a tmpfs here (not root?): the full disk is not tested");
    } else {
      const fs::path out = disk.dir / "full.h5";
      check_kept(run_cli("run " + scene.string() + " -q -o " + out.string()), out, "No space left on device");
    }
  }
}

TEST_CASE("one timeout expiry is one request: 20 runs each leave a file that resumes bitwise", "[output][signals]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene), ref = scratch("ref.h5");
  const Outcome whole = run_cli("run " + scene.string() + " -q -o " + ref.string() + " --set run.t_end=5.0");
  REQUIRE(whole.status == 0);
  const RunResults reference = read_results(ref.string());
  // The signal lands while the run steps: after the start-up (the scene, Kokkos, the output's
  // creation), as long as a run of one sample takes; the sanitizer build starts slower than 0.1 s.
  const Outcome start =
      run_cli("run " + scene.string() + " -q -o " + scratch("start.h5").string() + " --set run.t_end=0.1");
  REQUIRE(start.status == 0);
  std::mt19937 rng(20261216);
  for (int trial = 0; trial < 20; ++trial) {
    const fs::path out = scratch("timeout-" + std::to_string(trial) + ".h5");
    // coreutils' timeout signals the child, then its process group: two SIGTERMs at once.
    const double at =
        start.seconds + std::uniform_real_distribution<double>(0, 0.9)(rng) * (whole.seconds - start.seconds);
    const Outcome o = run_cli("run " + scene.string() + " -q -o " + out.string() + " --set run.t_end=5.0",
                              "exec timeout -s TERM " + std::to_string(at));
    INFO("trial " << trial << " at " << at << " s: " << o.err);
    CHECK((o.status == 0 || o.status == 124));
    REQUIRE(fs::exists(out));
    CHECK_FALSE(fs::exists(out.string() + ".partial"));
    if (!read_results(out.string()).complete)
      CHECK(run_cli("run " + scene.string() + " -q --resume -o " + out.string() + " --set run.t_end=5.0").status == 0);
    require_same(reference, read_results(out.string()));
  }
}

TEST_CASE("a signal is honoured mid-sample whatever dt and resumes bitwise", "[output][signals]") {
  const FreshScratch fresh;
  // Its one sample is 4e6 steps, seconds of work; the stop comes between launches of ~0.1 s.
  const fs::path scene = write_scene("tiny-dt.toml", R"(
[chain]
grains = 2000
[kick]
v_i = [0.01, 6.0]
[integrator]
dt = 1e-6
[run]
t_end = 4.0
sample_every = 4.0
[observe]
pulse = true
energy = true
)");
  const fs::path out = scratch("tiny.h5"), ref = scratch("ref.h5");
  REQUIRE(run_cli("run " + scene.string() + " -q -o " + ref.string()).status == 0);
  const pid_t pid = start_cli("run " + scene.string() + " -q -o " + out.string());
  REQUIRE(wait_for([&] { return !slurp(out.string() + ".lock").empty(); }));
  std::this_thread::sleep_for(700ms);
  ::kill(pid, SIGTERM);
  CHECK(finish(pid) == 143);
  // Counted, not timed (the latency itself is the bench's): the stop came inside the one sample
  // of 4e6 steps, so between launches, not at a sample's end.
  const RunResults part = read_results(out.string());
  CHECK_FALSE(part.complete);
  CHECK(part.checkpoint.samples_done == 0);  // stopped inside the first sample
  CHECK(run_cli("run " + scene.string() + " -q --resume -o " + out.string()).status == 0);
  require_same(read_results(ref.string()), read_results(out.string()));
}

TEST_CASE("step counts beyond the bound need --force and memory beyond the machine is refused", "[output]") {
  const FreshScratch fresh;
  const fs::path scene = write_scene("long.toml", long_scene), out = scratch("b.h5");
  const Outcome steps = run_cli("run " + scene.string() + " -o " + out.string() + " --set integrator.dt=1e-9");
  INFO(steps.err);
  CHECK(steps.status == 2);
  CHECK(lines(steps.err) == 1);
  CHECK_THAT(steps.err, Contains("integrator.dt = 1e-09: 2e+10 steps"));
  CHECK_THAT(steps.err, Contains("--force"));
  // 10^4 members x 5 10^5 samples of energy and front tables: about 480 GB.
  const Outcome memory = run_cli("run " + scene.string() + " -o " + out.string() +
                                 " --set 'kick.v_i={ linear = [0.1, 1.0], count = 10000 }' --set run.t_end=1000.0"
                                 " --set run.sample_every=0.002 --set observe.front=true --set integrator.dt=1e-3");
  INFO(memory.err);
  CHECK(memory.status == 2);
  CHECK(lines(memory.err) == 1);
  CHECK_THAT(memory.err, Contains("the scene needs about"));
  CHECK(memory.seconds < 10);
  // The same where the address space is limited (ulimit -v, batch systems): 64 members of 10^6
  // grains need ~20 GB; with 3 GB of address space it is refused before work, not a bad_alloc.
  if (chainsim::test::address_sanitizer) {
    chainsim::test::skip("ASan maps terabytes of shadow memory: a binary built with it cannot start under ulimit -v");
  } else {
    const Outcome limited =
        run_cli("run " + scene.string() + " -o " + out.string() +
                    " --set chain.grains=1000000 --set 'kick.v_i={ linear = [0.1, 1.0], count = 64 }'",
                "ulimit -v 3000000; exec");
    INFO(limited.err);
    CHECK(limited.status == 2);
    CHECK(lines(limited.err) == 1);
    CHECK_THAT(limited.err, Contains("the scene needs about"));
  }
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("tradeoff refuses factors that are no multiple of a time step", "[output][cli]") {
  // 420e20c ran --factors -1 and recommended a negative dt.
  for (const char* f : {"-1", "0", "nan", "inf", "1e9", "abc"}) {
    const Outcome o = run_cli(std::string("tradeoff ") + CHAINSIM_SOURCE_DIR + "/runs/tradeoff.toml --factors " + f);
    INFO(o.err);
    CHECK(o.status == 2);
    CHECK(lines(o.err) == 1);
    CHECK_THAT(o.err, Contains(std::string("--factors: each factor must be a number in (0, 1000], not ") + f));
  }
}
