// Nothing lost, round three: no name chainsim writes is followed as a link or written through; no
// file it reads may be a FIFO, a device or a directory (none may hang it), nor lead it to other
// files; no input is ever an output; a resume takes the inputs its checkpoint ran with; analyze
// reads and rewrites under one lock and keeps the file's mode and owner. Every case runs the
// chainsim binary as a user would; CHAINSIM_TEST_BINARY runs them against another build.
#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "ensemble/results.hpp"
#include "hdf5_helpers.hpp"
#include "helpers.hpp"
#include "io/hdf5_file.hpp"
#include "io/posix_files.hpp"

using namespace chainsim;
using chainsim::test::Outcome;
using chainsim::test::TempDir;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using chainsim::test::write_datasets;
using chainsim::test::wait_for;

namespace {

Outcome run(const std::string& args, std::chrono::seconds limit = 60s) {
  return chainsim::test::run_cli(args, "", limit);
}

std::string slurp(const std::string& p) { return chainsim::test::slurp(p); }

void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// A scene of a few milliseconds' work: 50 grains, ten steps.
const std::string tiny = chainsim::test::minimal_scene;

// A scene that runs for seconds, with periodic checkpoints (2000 grains, so a profile fits).
const std::string slow = R"(
[chain]
grains = 2000
[kick]
v_i = [0.01, 1.0]
[integrator]
dt = 2.5e-4
[run]
t_end = 20.0
sample_every = 0.1
checkpoint_every = 0.5
)";

// The kinds of thing a user (or an attacker) can leave where chainsim expects its own file.
enum class Thing { LinkToVictim, DanglingLink, LinkToDevNull, HardLinkToVictim, Fifo, Directory };
const std::vector<std::pair<Thing, const char*>> things = {
    {Thing::LinkToVictim, "a symbolic link to a victim file"},
    {Thing::DanglingLink, "a dangling symbolic link"},
    {Thing::LinkToDevNull, "a symbolic link to /dev/null"},
    {Thing::HardLinkToVictim, "a hard link to a victim file"},
    {Thing::Fifo, "a FIFO"},
    {Thing::Directory, "a directory"},
};

void plant(Thing t, const std::string& name, const std::string& victim) {
  switch (t) {
    case Thing::LinkToVictim:
      REQUIRE(::symlink(victim.c_str(), name.c_str()) == 0);
      break;
    case Thing::DanglingLink:
      REQUIRE(::symlink((victim + ".nowhere").c_str(), name.c_str()) == 0);
      break;
    case Thing::LinkToDevNull:
      REQUIRE(::symlink("/dev/null", name.c_str()) == 0);
      break;
    case Thing::HardLinkToVictim:
      REQUIRE(::link(victim.c_str(), name.c_str()) == 0);
      break;
    case Thing::Fifo:
      REQUIRE(::mkfifo(name.c_str(), 0644) == 0);
      break;
    case Thing::Directory:
      REQUIRE(fs::create_directory(name));
      break;
  }
}

// What is at `name` now, by lstat: the planted thing must still be there as it was.
bool still_planted(Thing t, const std::string& name) {
  struct stat st {};
  if (::lstat(name.c_str(), &st) != 0) return false;
  switch (t) {
    case Thing::LinkToVictim:
    case Thing::DanglingLink:
    case Thing::LinkToDevNull:
      return S_ISLNK(st.st_mode);
    case Thing::HardLinkToVictim:
      return S_ISREG(st.st_mode) && st.st_nlink == 2;
    case Thing::Fifo:
      return S_ISFIFO(st.st_mode);
    case Thing::Directory:
      return S_ISDIR(st.st_mode);
  }
  return false;
}

std::vector<double> masses(int n, double scale_from_1501 = 1.0) {
  std::vector<double> m(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) m[std::size_t(i)] = (1.0 + 1e-4 * i) * (i >= 1500 ? scale_from_1501 : 1.0);
  return m;
}

std::string profile_scene(const std::string& base, const std::string& file) {
  return base + "\n[chain.profile]\nfile = \"" + file + "\"\n";
}

}  // namespace

TEST_CASE("no name a run writes is followed as a link or written through", "[links]") {
  for (const char* suffix : {"", ".tmp", ".partial", ".lock"})
    for (const auto& [thing, what] : things) {
      // A rename replaces a hard-linked name without touching its other names: only the names
      // chainsim opens for writing (PATH.tmp, PATH.lock) must refuse one.
      if (thing == Thing::HardLinkToVictim && (std::string(suffix).empty() || std::string(suffix) == ".partial"))
        continue;
      DYNAMIC_SECTION("out.h5" << suffix << " is " << what) {
        TempDir dir("links");
        const std::string scene = dir.file("s.toml"), out = dir.file("out.h5"), victim = dir.file("precious.h5");
        write_text(scene, tiny);
        write_text(victim, "precious data\n");
        plant(thing, out + suffix, victim);
        const Outcome o = run("run " + scene + " -o " + out + " --overwrite");
        INFO(o.err);
        CHECK(o.status == 2);
        CHECK(chainsim::test::lines(o.err) == 1);
        CHECK(slurp(victim) == "precious data\n");
        CHECK(still_planted(thing, out + suffix));
        CHECK_FALSE(fs::exists(dir.file("precious.h5.nowhere")));
      }
    }
}

TEST_CASE("analyze follows no link it writes and never rewrites a file through one", "[links][analyze]") {
  TempDir dir("analyze-links");
  const std::string scene = dir.file("s.toml"), out = dir.file("out.h5"), victim = dir.file("precious.h5");
  write_text(scene, tiny);
  REQUIRE(run("run " + scene + " -o " + out).status == 0);
  const std::string before = slurp(out);
  for (const char* suffix : {".tmp", ".lock"})
    for (const auto& [thing, what] : things) DYNAMIC_SECTION("out.h5" << suffix << " is " << what) {
        write_text(victim, "precious data\n");
        plant(thing, out + suffix, victim);
        const Outcome o = run("analyze " + out);
        INFO(o.err);
        CHECK(o.status != 0);
        CHECK(chainsim::test::lines(o.err) == 1);
        CHECK(slurp(victim) == "precious data\n");
        CHECK(still_planted(thing, out + suffix));
        CHECK(name_kind(out) == NameKind::Regular);
        CHECK(slurp(out) == before);
        fs::remove_all(out + suffix);
        fs::remove(victim);
      }
  SECTION("the results file itself is a symbolic link: refused, unless --no-write") {
    const std::string link = dir.file("link.h5");
    REQUIRE(::symlink(out.c_str(), link.c_str()) == 0);
    const Outcome o = run("analyze " + link);
    INFO(o.err);
    CHECK(o.status == 2);
    CHECK_THAT(o.err, Contains("symbolic link"));
    CHECK(name_kind(link) == NameKind::Link);
    CHECK(slurp(out) == before);
    CHECK(run("analyze --no-write " + link).status == 0);
  }
}

TEST_CASE("every file chainsim reads is checked to be a regular file before it is read", "[inputs]") {
  TempDir dir("input-kinds");
  const std::string scene = dir.file("s.toml"), out = dir.file("out.h5");
  write_text(scene, tiny);
  REQUIRE(run("run " + scene + " -o " + out).status == 0);
  struct Reader {
    const char* what;
    std::function<std::string(const std::string&)> args;  // the command line reading PATH
  };
  const std::vector<Reader> readers = {
      {"the scene file", [&](const std::string& p) { return "run " + p + " -o " + dir.file("r.h5"); }},
      {"chain.profile.file",
       [&](const std::string& p) {
         write_text(dir.file("p.toml"), profile_scene(tiny, p));
         return "run " + dir.file("p.toml") + " -o " + dir.file("r.h5");
       }},
      {"initial.file",
       [&](const std::string& p) {
         write_text(dir.file("i.toml"), tiny + "\n[initial]\nfile = \"" + p + "\"\n");
         return "run " + dir.file("i.toml") + " -o " + dir.file("r.h5");
       }},
      {"info", [](const std::string& p) { return "info " + p; }},
      {"analyze", [](const std::string& p) { return "analyze " + p; }},
      {"analyze --no-write", [](const std::string& p) { return "analyze --no-write " + p; }},
  };
  const std::string fifo = dir.file("fifo"), subdir = dir.file("folder");
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  fs::create_directory(subdir);
  for (const Reader& reader : readers)
    for (const auto& [kind, path] : std::vector<std::pair<const char*, std::string>>{
             {"a FIFO", fifo}, {"a device", "/dev/zero"}, {"a directory", subdir}})
      DYNAMIC_SECTION(reader.what << " is " << kind) {
        const Outcome o = run(reader.args(path), 20s);  // a hang fails here
        INFO(o.err);
        CHECK_FALSE(o.timed_out);
        CHECK(o.status != 0);
        CHECK(chainsim::test::lines(o.err) == 1);
        CHECK_FALSE(fs::exists(dir.file("r.h5")));
      }
  SECTION("a symbolic link to a results file is read as that file") {
    const std::string link = dir.file("link.h5");
    REQUIRE(::symlink(out.c_str(), link.c_str()) == 0);
    CHECK(run("info " + link).status == 0);
  }
  SECTION("a FIFO at PATH.tmp does not block analyze, and stays") {
    REQUIRE(::mkfifo((out + ".tmp").c_str(), 0644) == 0);
    const Outcome o = run("analyze " + out, 20s);
    INFO(o.err);
    CHECK_FALSE(o.timed_out);
    CHECK(o.status != 0);
    struct stat st {};
    CHECK((::lstat((out + ".tmp").c_str(), &st) == 0 && S_ISFIFO(st.st_mode)));
  }
}

TEST_CASE("a profile file leads chainsim to no other file", "[inputs][profile]") {
  TempDir dir("profile-elsewhere");
  const std::string secret = dir.file("secret.txt"), other = dir.file("other.h5"), prof = dir.file("prof.h5");
  write_text(secret, std::string(400, 'S'));
  write_datasets(other, {{"/mass", masses(50)}});
  SECTION("an external link") {
    const hid_t f = H5Fcreate(prof.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(H5Lcreate_external(other.c_str(), "/mass", f, "/mass", H5P_DEFAULT, H5P_DEFAULT) >= 0);
    H5Fclose(f);
  }
  SECTION("external raw storage") {
    const hid_t f = H5Fcreate(prof.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    REQUIRE(H5Pset_external(dcpl, secret.c_str(), 0, 400) >= 0);
    const hsize_t n = 50;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    H5Dclose(H5Dcreate2(f, "/mass", H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT));
    H5Sclose(space), H5Pclose(dcpl), H5Fclose(f);
  }
  SECTION("a virtual dataset whose source is missing") {
    const hid_t f = H5Fcreate(prof.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t n = 50;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const double fill = 50.0;
    H5Pset_fill_value(dcpl, H5T_NATIVE_DOUBLE, &fill);
    REQUIRE(H5Pset_virtual(dcpl, space, dir.file("missing.h5").c_str(), "/radius", space) >= 0);
    H5Dclose(H5Dcreate2(f, "/radius", H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT));
    H5Sclose(space), H5Pclose(dcpl), H5Fclose(f);
  }
  const std::string scene = dir.file("s.toml");
  write_text(scene, profile_scene(tiny, prof));
  const Outcome o = run("run " + scene + " -o " + dir.file("out.h5"));
  INFO(o.err);
  CHECK(o.status == 2);
  CHECK(chainsim::test::lines(o.err) == 1);
  CHECK_THAT(o.err, Contains("chain.profile.file") && Contains("stored in the file itself"));
  CHECK_FALSE(fs::exists(dir.file("out.h5")));
}

TEST_CASE("no file a scene reads can be its output", "[inputs]") {
  TempDir dir("input-output");
  const std::string prof = dir.file("prof.h5"), init = dir.file("init.h5");
  write_datasets(prof, {{"/mass", masses(50)}});
  write_text(dir.file("snap.toml"), tiny + "\n[observe]\nsnapshots = [0.01]\n");
  REQUIRE(run("run " + dir.file("snap.toml") + " -o " + init).status == 0);
  // The scene reads `input`; -o names it, or names the output whose checkpoint it is.
  struct Case {
    const char* key;
    std::string input, o_path;
  };
  const std::vector<Case> cases = {{"chain.profile.file", prof, prof},
                                   {"initial.file", init, init},
                                   {"chain.profile.file", dir.file("x.h5.partial"), dir.file("x.h5")},
                                   {"initial.file", dir.file("y.h5.partial"), dir.file("y.h5")}};
  fs::copy_file(prof, dir.file("x.h5.partial"));
  fs::copy_file(init, dir.file("y.h5.partial"));
  for (const Case& c : cases)
    DYNAMIC_SECTION(c.key << " = " << fs::path(c.input).filename() << ", -o " << fs::path(c.o_path).filename()) {
      const std::string key = c.key;
      write_text(dir.file("s.toml"), key == "initial.file" ? tiny + "\n[initial]\nfile = \"" + c.input + "\"\n"
                                                           : profile_scene(tiny, c.input));
      const std::string before = slurp(c.input);
      const Outcome o = run("run " + dir.file("s.toml") + " -o " + c.o_path + " --overwrite");
      INFO(o.err);
      CHECK(o.status == 2);
      CHECK(chainsim::test::lines(o.err) == 1);
      CHECK_THAT(o.err, Contains(key));
      CHECK(slurp(c.input) == before);
    }
}

TEST_CASE("a resume takes the profile its checkpoint ran with, or refuses", "[resume][inputs]") {
  TempDir dir("resume-inputs");
  const std::string prof = dir.file("prof.h5"), scene = dir.file("s.toml"), out = dir.file("out.h5");
  write_datasets(prof, {{"/mass", masses(2000)}});
  write_text(scene, profile_scene(slow, prof));
  const pid_t pid = chainsim::test::start_cli("run " + scene + " -o " + out);
  REQUIRE(wait_for([&] { return fs::exists(out + ".partial"); }));
  ::kill(pid, SIGTERM);
  const Outcome stopped = chainsim::test::finish_cli(pid, 60s);
  REQUIRE(stopped.status == 128 + SIGTERM);
  REQUIRE_FALSE(read_results(out).complete);

  write_datasets(prof, {{"/mass", masses(2000, 1.01)}});  // grains 1501-2000 1% heavier
  const Outcome mixed = run("run " + scene + " -o " + out + " --resume");
  INFO(mixed.err);
  CHECK(mixed.status == 2);
  CHECK_THAT(mixed.err, Contains("grain 1501") && Contains("chain.profile"));
  CHECK_FALSE(read_results(out).complete);

  write_datasets(prof, {{"/mass", masses(2000)}});  // restored: the resume goes on
  const Outcome resumed = run("run " + scene + " -o " + out + " --resume");
  INFO(resumed.err);
  CHECK(resumed.status == 0);
  CHECK(read_results(out).complete);
}

TEST_CASE("analyze reads and rewrites under the run's lock, and leaves a run's checkpoint as the run wrote it",
          "[analyze]") {
  TempDir dir("analyze-lock");
  const std::string scene = dir.file("s.toml"), out = dir.file("out.h5");
  write_text(scene, slow);
  SECTION("a run holds the lock: refused before anything is read or printed") {
    write_text(dir.file("t.toml"), tiny);
    REQUIRE(run("run " + dir.file("t.toml") + " -o " + out).status == 0);
    const pid_t pid = chainsim::test::start_cli("run " + scene + " -o " + out + " --overwrite");
    REQUIRE(wait_for([&] { return fs::exists(out + ".partial"); }));
    const std::string printed = dir.file("printed.txt");
    const int status = chainsim::test::exit_status(chainsim::test::cli_binary() + " analyze " + out + " > " + printed +
                                                   " 2> " + dir.file("err.txt"));
    const std::string err = slurp(dir.file("err.txt"));
    ::kill(pid, SIGKILL);
    chainsim::test::finish_cli(pid, 60s);
    INFO(err);
    CHECK(status == 2);
    CHECK(slurp(printed).empty());
    CHECK_THAT(err, Contains("another chainsim run is writing it"));
    CHECK_THAT(err, !Contains("another -o"));  // the run's advice, not analyze's (a path may hold "-o")
  }
  SECTION("analyze PATH.partial leaves the checkpoint as the run wrote it") {
    const pid_t pid = chainsim::test::start_cli("run " + scene + " -o " + out);
    REQUIRE(wait_for([&] { return fs::exists(out + ".partial"); }));
    ::kill(pid, SIGKILL);  // as a crash would: the checkpoint stays
    chainsim::test::finish_cli(pid, 60s);
    const std::string before = slurp(out + ".partial");
    const Outcome o = run("analyze " + out + ".partial");
    INFO(o.err);
    CHECK(o.status == 0);
    CHECK(slurp(out + ".partial") == before);
    CHECK_FALSE(fs::exists(out + ".partial.lock"));
    CHECK_FALSE(fs::exists(out + ".partial.tmp"));
  }
}

TEST_CASE("analyze keeps the file's mode and owner", "[analyze]") {
  TempDir dir("analyze-mode");
  const std::string scene = dir.file("s.toml"), out = dir.file("out.h5");
  write_text(scene, tiny);
  REQUIRE(run("run " + scene + " -o " + out).status == 0);
  SECTION("mode 0600") {
    REQUIRE(::chmod(out.c_str(), 0600) == 0);
    REQUIRE(run("analyze " + out).status == 0);
    struct stat st {};
    REQUIRE(::stat(out.c_str(), &st) == 0);
    CHECK((st.st_mode & 07777) == 0600);
  }
  SECTION("another owner's 0444 file (as root)") {
    if (::geteuid() != 0) {
      WARN("not root: cannot give the file another owner");
      return;
    }
    REQUIRE(::chown(out.c_str(), 65534, 65534) == 0);
    REQUIRE(::chmod(out.c_str(), 0444) == 0);
    REQUIRE(run("analyze " + out).status == 0);
    struct stat st {};
    REQUIRE(::stat(out.c_str(), &st) == 0);
    CHECK((st.st_mode & 07777) == 0444);
    CHECK(st.st_uid == 65534);
    CHECK(st.st_gid == 65534);
  }
}

TEST_CASE("a staging file a killed collective writer left (zeros) never blocks a run", "[links]") {
  TempDir dir("staging-zeros");
  const std::string scene = dir.file("s.toml"), out = dir.file("out.h5");
  write_text(scene, tiny);
  write_text(out + ".tmp", std::string(4096, '\0'));
  const Outcome o = run("run " + scene + " -o " + out);
  INFO(o.err);
  CHECK(o.status == 0);
  CHECK(read_results(out).complete);
}

TEST_CASE("a free bottom end is not checked against a floor that is not there", "[free-bottom]") {
  TempDir dir("free-bottom");
  const std::string out = dir.file("toda.h5");
  // docs/models.md's Toda scene, shortened: the bottom grain leaves by more than a diameter.
  const Outcome o = run("run " + std::string(CHAINSIM_SOURCE_DIR) +
                        "/runs/models/toda.toml --set chain.grains=50 "
                        "--set run.t_end=200 -o " +
                        out);
  INFO(o.err);
  REQUIRE(o.status == 0);
  const RunResults r = read_results(out);
  for (std::size_t m = 0; m < r.member_count(); ++m) {
    INFO("member " << m << ": " << r.status_message[m]);
    CHECK(r.status_code[m] == int(Status::Ok));
    CHECK(r.status_time[m] == Approx(200.0));
  }
}

TEST_CASE("a file chainsim wrote is never refused by the reader's guard against stuck reads", "[reader-allowance]") {
  // 300 000 grains x 60 snapshots x 2 tables: 288 MB declared, a few MB deflated (the signal has
  // moved only a few grains; the rest are zeros). A CPU allowance from the size on the disk
  // (2 s + 10 MB/s) starved the reading of such a file.
  TempDir dir("reader-allowance");
  std::string times;
  for (int k = 1; k <= 60; ++k) times += (k > 1 ? ", " : "") + std::to_string(0.01 * k);
  const std::string scene = dir.file("s.toml"), out = dir.file("big.h5");
  write_text(scene,
             "[chain]\ngrains = 300000\ngravity = 0.0\n[kick]\nv_i = 1.0\n[integrator]\ndt = 1e-3\n"
             "[run]\nt_end = 0.6\nsample_every = 0.6\n[observe]\nsnapshots = [" +
                 times + "]\n");
  REQUIRE(run("run " + scene + " -o " + out, 300s).status == 0);
  REQUIRE(fs::file_size(out) < 50'000'000);  // the case is about a file far smaller than it holds
  // Three readers of the whole file, each in its child: info, analyze and a scene's initial.file.
  const Outcome info = run("info " + out, 300s);
  INFO(info.err);
  CHECK(info.status == 0);
  const Outcome analyzed = run("analyze --no-write " + out, 300s);
  INFO(analyzed.err);
  CHECK(analyzed.status == 0);
  write_text(dir.file("i.toml"),
             "[chain]\ngrains = 300000\ngravity = 0.0\n[integrator]\ndt = 1e-3\n[run]\nt_end = 0.002\n"
             "[initial]\nfile = \"" +
                 out + "\"\n");
  const Outcome initial = run("run " + dir.file("i.toml") + " -o " + dir.file("again.h5"), 300s);
  INFO(initial.err);
  CHECK(initial.status == 0);
}

TEST_CASE("a scene's [[drive]] refusals exit 2 with one line naming the key", "[inputs][drives]") {
  chainsim::test::TempDir dir("drives");
  const std::string chain =
      "[chain]\ngrains = 20\ngravity = 0.0\npotential = \"fput\"\ntop = \"wall\"\n[chain.fput]\nk1 = 1.0\n"
      "[integrator]\ndt = 0.01\n[run]\nt_end = 1.0\n";
  const std::string top = "[[drive]]\nwall = \"top\"\namplitude = 0.1\nperiod = 2.0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {top + top, "drive[2].wall"},
      {top + "size = 3\n", "drive[1].size"},
      {top + "phase = \"late\"\n", "drive[1].phase"},
  };
  for (const auto& [drives, key] : cases) {
    INFO(drives);
    const std::string scene = dir.file("scene.toml");
    std::ofstream(scene) << chain << drives;
    const chainsim::test::Outcome o = chainsim::test::run_cli("run " + scene + " -q -o " + dir.file("out.h5"));
    CHECK(o.status == 2);
    const std::vector<std::string> lines = o.err_lines();
    REQUIRE(lines.size() == 1);
    CHECK_THAT(lines[0], Catch::Contains(key));
  }
}
