#include "cli/cli.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <time.h>

#include <atomic>
#include <csignal>
#include <memory>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "analysis/info.hpp"
#include "chainsim_config.hpp"
#include "cli/commands.hpp"
#include "cli/plots.hpp"
#include "cli/kokkos_start.hpp"
#include "common/process.hpp"
#include "ensemble/footprint.hpp"
#include "io/hdf5_file.hpp"
#include "io/output_files.hpp"
#include "io/scene_files.hpp"
#include "common/revision.hpp"
#include "ensemble/run.hpp"
#include "model/scene.hpp"
#if CHAINSIM_ENABLE_MPI
#include <algorithm>
#include <optional>

#include "io/collective_writer.hpp"
#include "parallel/mpi_run.hpp"
#endif

namespace chainsim {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_signal = 0;
std::atomic<long long> g_signal_ns{0};  // when the first one came (CLOCK_MONOTONIC)
static_assert(std::atomic<long long>::is_always_lock_free);

// Repeats of the first signal within this time are the same request: coreutils' timeout sends
// SIGTERM to the child and then to its process group, and a user's Ctrl-C may bounce.
constexpr long long kRepeatWindowNs = 2'000'000'000;

long long monotonic_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<long long>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

// The first SIGINT/SIGTERM asks the run to stop (checked between launches: within about a
// second) and write everything, checkpoint included. Repeats within kRepeatWindowNs are
// ignored; a later one kills at once (the last periodic checkpoint in PATH.partial survives).
extern "C" void on_signal(int sig) {
  const long long now = monotonic_ns();  // clock_gettime is async-signal-safe
  if (g_signal) {
    if (now - g_signal_ns.load() < kRepeatWindowNs) return;
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal_ns.store(now);
  g_signal = sig;
}

void listen_for_stop() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

int g_rank = 0, g_ranks = 1;  // MPI_COMM_WORLD under mpirun (set once MPI is up)

// One error line. Bad input is found alike on every MPI rank: rank 0 alone says it.
int say(const std::string& what, int status) {
  if (g_ranks > 1) std::cerr << "chainsim: error (rank " << g_rank << "): " << what << "\n";
  else std::cerr << "chainsim: error: " << what << "\n";
  return status;
}
// Under mpirun the ranks then meet before they exit: a rank that exited first (non-zero) would
// have mpirun kill rank 0 before its line is out. An error only some ranks have (they would
// never meet) ends the job after a few seconds instead of hanging.
int say_agreed(const std::string& what, int status) {
  if (g_rank == 0) std::cerr << "chainsim: error: " << what << "\n" << std::flush;
#if CHAINSIM_ENABLE_MPI
  if (g_ranks > 1 && !mpi::barrier_within(5.0)) mpi::abort(status);
#endif
  return status;
}

// Members taking more steps than this need --force: about 3 hours of one core for 1000 grains
// (a typo in dt or t_end is the usual cause). Step counts that do not fit are refused anyway.
constexpr double kMaxStepsWithoutForce = 1e10;

std::string default_output(const std::string& scene_path) {
  return (fs::path("out") / fs::path(scene_path).stem()).string() + ".h5";
}

#if CHAINSIM_ENABLE_MPI
// MPI: rank 0 checks the output and takes its lock; every rank learns the outcome (one line,
// printed once) before any work.
std::unique_ptr<RunFiles> claim_files(const std::string& path, const RunFiles::Inputs& inputs, bool overwrite,
                                      bool resume, int rank, int ranks) {
  std::unique_ptr<RunFiles> files;
  std::string error;
  try {
    files = std::make_unique<RunFiles>(path, inputs, overwrite, resume, rank == 0);
  } catch (const OutputRefused& e) {
    error = e.what();
  }
  if (ranks > 1) error = mpi::agree(error);  // only rank 0 checks: no rank suffix
  if (!error.empty()) throw OutputRefused(error);
  return files;
}
#endif

// Refuses a scene that cannot be run as asked: a member of more steps than kMaxStepsWithoutForce
// without --force, or more memory than 80% of what is available. Returns the memory estimate.
double check_feasible(const Scene& scene, bool force) {
  for (const auto& m : scene.members)
    if (!force && scene.run.t_end / m.dt > kMaxStepsWithoutForce)
      throw UsageError(
          fmt::format("integrator.dt = {}: {:.3g} steps to run.t_end = {} for one member, more than {:.0e} "
                      "(pass --force to run it anyway)",
                      m.dt, scene.run.t_end / m.dt, scene.run.t_end, kMaxStepsWithoutForce));
  const double need = estimated_bytes(scene);
  const long have = available_memory_bytes();
  if (have >= 0 && need > 0.8 * double(have))
    throw UsageError(
        fmt::format("the scene needs about {:.3g} GB, more than 80% of the {:.3g} GB available "
                    "(fewer members, samples or snapshots, or observe less)",
                    need / 1e9, double(have) / 1e9));
  return need;
}

// The progress line after a sample (a terminal: rewritten in place 5 times a second; a log: a
// line every 5 s); false once a signal asks the run to stop.
struct ProgressLine {
  bool quiet = false, tty = false;
  double last_print = -1e9;

  bool operator()(const RunProgress& p) {
    const bool last = p.time >= p.t_end;
    if (!quiet && (last || p.wall_seconds - last_print >= (tty ? 0.2 : 5.0))) {
      last_print = p.wall_seconds;
      const double rate = p.wall_seconds > 0 ? p.grain_steps / p.wall_seconds : 0;
      const double eta = p.time > 0 ? p.wall_seconds * (p.t_end - p.time) / p.time : 0;
      const std::string line =
          fmt::format("t = {:.4g}/{:.4g} ({:3.0f}%)  {:.3g} grain-steps/s  ETA {:.1f} s  failed {}", p.time, p.t_end,
                      100 * p.time / p.t_end, rate, eta, p.failed);
      if (tty)
        print_or_drop(stderr, "\r{}\033[K{}", line, last ? "\n" : "");
      else
        print_or_drop(stderr, "{}\n", line);
    }
    return g_signal == 0;
  }
};

// Periodic checkpoints: PATH.tmp renamed over PATH.partial, so a kill at any moment leaves the
// previous one whole. One that cannot be written (a full disk) is reported and the run goes on:
// the previous checkpoint stays, and the next one tries again.
struct CheckpointBook {
  const RunFiles& files;
  bool talks = false;           // this process prints (rank 0)
  bool newline_first = false;   // a progress line is open on the terminal
  double last = -1;             // simulated time of the last checkpoint written (-1: none)

  void written(double t) { last = t; }
  void failed(const FileError& e, double t) const {
    if (talks)
      print_or_drop(stderr, "{}chainsim: warning: checkpoint at t = {:.6g} not written: {}; the run goes on{}\n",
                    newline_first ? "\n" : "", t, e.what(),
                    last >= 0 ? fmt::format(" (the last one, t = {:.6g}, is kept)", last) : "");
  }
  // The final write failing keeps PATH.partial: say so, and how to go on.
  FileError final_failed(const FileError& e, bool resumed) const {
    std::string kept;
    if (fs::exists(files.partial()))
      kept = fmt::format("; the last checkpoint is kept in {}: free space, then --resume", files.partial());
    else if (resumed && fs::exists(files.path()))
      kept = fmt::format("; {} still holds the checkpoint this run resumed from", files.path());
    return FileError(std::string(e.what()) + kept);
  }
};

// What the summary line reports (under MPI, of every rank).
struct RunSummary {
  std::size_t members = 0;
  int failed = 0;
  bool complete = false;
  double wall_seconds = 0, grain_steps = 0;

  void take(const RunResults& r) {
    members = r.member_count();
    for (int c : r.status_code) failed += c != int(Status::Ok) && c != int(Status::Interrupted);
    complete = r.complete, wall_seconds = r.wall_seconds, grain_steps = r.grain_steps;
  }
  void print(const std::string& path) const {
    print_or_drop(stderr, "{} {} members in {:.2f} s, {:.3g} grain-steps/s{}; wrote {}\n",
                  complete ? "ran" : "interrupted:", members, wall_seconds,
                  wall_seconds > 0 ? grain_steps / wall_seconds : 0.0,
                  failed ? fmt::format(", {} members unstable (see info)", failed) : "", path);
  }
};

#if CHAINSIM_ENABLE_MPI
// Under mpirun -np K (K > 1): every rank runs its share and writes its members' rows of the
// checkpoints and of the file (parallel HDF5). Returns the exit status for ranks other than 0
// and for failures, or -1 when rank 0 goes on to print the summary.
int run_on_ranks(const Scene& scene, RunOptions& options, CheckpointBook& book, RunResults& resume_from,
                 bool resumed, bool report, int rank, RunSummary& summary) {
  const RunFiles& files = book.files;
  auto write_checkpoint = [&](const RunResults& local, const FileShare& share) {
    try {
      write_results_collective(local, share, files.partial(), files.staging(), MPI_COMM_WORLD);
      book.written(checkpoint_time(local));
    } catch (const FileError& e) {  // agreed: every rank has it
      book.failed(e, checkpoint_time(local));
    }
  };
  try {
    mpi::RankResults out = mpi::run_scene_ranks(scene, options, write_checkpoint, report);
    resume_from = RunResults{};
    try {
      write_results_collective(out.local, out.share, files.path(), files.staging(), MPI_COMM_WORLD);
    } catch (const FileError& e) {
      throw book.final_failed(e, resumed);
    }
    if (rank == 0) files.final_written();
    summary.take(out.local);
    summary.members = out.share.members, summary.failed = out.failed;
  } catch (const std::invalid_argument& e) {
    // Bad input (a checkpoint of another rank count...), found alike on every rank before any work.
    if (rank == 0) std::cerr << "chainsim: error: " << e.what() << "\n";
    return 2;
  } catch (const FileError& e) {
    // The collective writer's failures are agreed: every rank throws it, the file is removed.
    if (rank == 0) std::cerr << "chainsim: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    // One rank failing would leave the others waiting in a collective: stop them all.
    std::cerr << "chainsim: error (rank " << rank << "): " << e.what() << "\n";
    mpi::abort(1);
  }
  if (rank != 0) return g_signal && !summary.complete ? 128 + g_signal : 0;
  return -1;
}
#endif

// The run's options: its progress line, a stop on a signal (one process: MPI ranks stop at an
// agreed sample), where it resumes from, and its checkpoints, written into `files` and booked.
RunOptions run_options(const Scene& scene, const RunFiles& files, CheckpointBook& book, bool quiet, bool tty, int ranks,
                       const RunResults* resume_from) {
  RunOptions options;
  options.on_sample = ProgressLine{quiet, tty};
  if (ranks == 1) options.stop_requested = [] { return g_signal != 0; };
  options.resume = resume_from;
  options.checkpoint_every = scene.run.checkpoint_every;
  options.checkpoint_wall_seconds = scene.run.checkpoint_wall_seconds;
  options.on_checkpoint = [&files, &book](const RunResults& r) {
    try {
      files.write_checkpoint(r);
      book.written(checkpoint_time(r));
    } catch (const FileError& e) {
      book.failed(e, checkpoint_time(r));
    }
  };
  return options;
}

int run_command(const std::string& scene_path, const std::string& output, const std::vector<std::string>& sets,
                bool overwrite, bool quiet, bool resume, bool force, std::string& complete_file) {
#if CHAINSIM_ENABLE_MPI
  // Under mpirun -np K (K > 1) the ranks share the members and write the file together; rank 0 talks.
  const int ranks = mpi::size(), rank = mpi::rank();
#else
  const int ranks = 1, rank = 0;
#endif
  const bool report = !quiet;
  quiet = quiet || rank != 0;
  Scene scene = load_scene(scene_path, sets, scene_file_readers());
  if (rank == 0)
    for (const auto& w : scene.warnings) print_or_drop(stderr, "chainsim: warning: {}\n", w);
  const std::string path = !output.empty() ? output : !scene.output_path.empty() ? scene.output_path
                                                                                 : default_output(scene_path);
  const double need = check_feasible(scene, force);
  RunFiles::Inputs inputs{{"scene", scene_path}};
  inputs.insert(inputs.end(), scene.input_files.begin(), scene.input_files.end());
#if CHAINSIM_ENABLE_MPI
  const std::unique_ptr<RunFiles> claimed = claim_files(path, inputs, overwrite, resume, rank, ranks);
  const RunFiles& files = *claimed;
#else
  const RunFiles files(path, inputs, overwrite, resume);
#endif
  RunResults resume_from;
  std::string resumed_from;
  if (resume) resume_from = files.newest_checkpoint(resumed_from);
#if CHAINSIM_ENABLE_MPI
  const auto& names = resume_from.checkpoint.blob_names;
  if (resume && ranks == 1 && std::find(names.begin(), names.end(), "mpi/ranks") != names.end())
    throw UsageError(
        fmt::format("--resume: {} holds the checkpoint of an MPI run; resume it with mpirun and the same -np", path));
#endif

  if (!g_signal) listen_for_stop();  // again: MPI or Kokkos may have set their own since
  const bool tty = isatty(STDERR_FILENO);
  if (!quiet)
    print_or_drop(stderr, "chainsim {}: {} members ({}), t_end = {}, backend {}, ~{:.3g} MB -> {}\n", CHAINSIM_VERSION,
                  scene.members.size(),
                  scene.swept.empty() ? "no sweep" : fmt::format("sweeping {}", fmt::join(scene.swept, ", ")),
                  scene.run.t_end, CHAINSIM_BACKEND_NAME, need / 1e6, path);

  if (resume && !quiet) print_or_drop(stderr, "{}\n", resumed_from);
  CheckpointBook book{files, rank == 0, tty && !quiet};
  RunOptions options = run_options(scene, files, book, quiet, tty, ranks, resume ? &resume_from : nullptr);
  RunSummary summary;
#if CHAINSIM_ENABLE_MPI
  if (ranks > 1) {
    const int status = run_on_ranks(scene, options, book, resume_from, resume, report, rank, summary);
    if (status >= 0) return status;
  } else
#endif
  {
    (void)report, (void)ranks;
    RunResults results = run_scene(scene, options);
    resume_from = RunResults{};
    try {
      files.write_final(results);
    } catch (const FileError& e) {
      throw book.final_failed(e, resume);
    }
    summary.take(results);
  }
  if (!quiet) summary.print(path);
  if (g_signal && !summary.complete) return 128 + g_signal;
  if (summary.complete) complete_file = path;
  return 0;
}

const char* signal_name(int sig) { return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal"; }

// `chainsim run`'s arguments.
struct RunArguments {
  std::string scene_path, output, plot_dir;
  std::vector<std::string> sets;
  bool overwrite = false, quiet = false, resume = false, force = false;
};

CLI::App* add_run_command(CLI::App& app, RunArguments& a) {
  CLI::App* run = app.add_subcommand("run", "run a scene and write its HDF5 file");
  run->add_option("scene", a.scene_path, "scene file (TOML)")->required();
  run->add_option("-o,--output", a.output, "output file (overrides output.path)");
  run->add_option("--set", a.sets, "override a scene key: --set kick.v_i=[0.01,6]")->take_all();
  run->add_flag("--overwrite", a.overwrite, "replace an existing output file");
  run->add_flag("-q,--quiet", a.quiet, "no progress on stderr");
  run->add_flag("--resume", a.resume, "continue an interrupted run from its checkpoint (same scene and --set)");
  run->add_flag("--force", a.force, "run members of more than 1e10 steps");
  run->add_option("--plot", a.plot_dir,
                  "then analyse (writes /analysis) and draw the paper's figures into this folder");
  return run;
}

// The run, then --plot once the run has let go of its files (their lock).
int run_then_plot(const RunArguments& a) {
  std::string complete_file;
  const int status =
      run_command(a.scene_path, a.output, a.sets, a.overwrite, a.quiet, a.resume, a.force, complete_file);
  if (status == 0 && g_signal && !complete_file.empty()) {
    // The stop came after the last step (during the final write, say): nothing was cut short.
    if (g_rank == 0)
      print_or_drop(stderr, "chainsim: {} came after the run had finished: {} is complete{}\n", signal_name(g_signal),
                    complete_file, a.plot_dir.empty() ? "" : "; --plot not started");
    return a.plot_dir.empty() ? 0 : 128 + g_signal;
  }
  if (status == 0 && !a.plot_dir.empty() && !complete_file.empty()) analyze_and_plot(complete_file, a.plot_dir);
  return status;
}

}  // namespace

int cli_main(int argc, char** argv) {
  // Kokkos' own flags (--kokkos-num-threads=...) go to Kokkos, the rest to CLI11.
  std::vector<char*> ours{argv[0]};
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--kokkos-", 0) != 0) ours.push_back(argv[i]);

  CLI::App app{"chainsim: ensembles of vertical granular chains (Kokkos, Gear predictor-corrector)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(CHAINSIM_VERSION) + " (" + git_revision() + ")");

  RunArguments run_args;
  CLI::App* run = add_run_command(app, run_args);
  std::string file;

  CLI::App* info = app.add_subcommand("info", "summarise a chainsim HDF5 file");
  info->add_option("file", file, "HDF5 file")->required();

  // Subcommands that live in their own modules register themselves and set `action`.
  std::function<int()> action;
  register_analyze_command(app, action);
  register_bench_command(app, action);
  register_tradeoff_command(app, action);
  register_schema_command(app, action);
  register_import_pulsedyn_command(app, action);

  try {
    app.parse(int(ours.size()), ours.data());
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "chainsim: error: " << e.what() << " (see chainsim --help)\n";
    return 2;
  }

#if CHAINSIM_ENABLE_MPI
  // Before Kokkos, finalised after it, and alive while an error is said (say_agreed).
  std::optional<mpi::Session> mpi_session;
#endif
  try {
    if (*info) {
      print_info(read_results(file), std::cout);
      return 0;
    }
    // From the start: a signal during start-up (timeout expiring early) still stops the run
    // at its first launch with a file to resume, instead of killing it with nothing written.
    if (*run) listen_for_stop();
    if (!getenv("OMP_PROC_BIND")) setenv("OMP_PROC_BIND", "false", 0);  // quiets Kokkos' warning
#if CHAINSIM_ENABLE_MPI
    if (*run) mpi_session.emplace(argc, argv), g_rank = mpi::rank(), g_ranks = mpi::size();
#endif
    KokkosStart start(argc, argv, "chainsim");  // a bad setting: std::invalid_argument, exit 2
    if (g_rank == 0)
      for (const auto& line : start.notes()) print_or_drop(stderr, "{}\n", line);
    Kokkos::ScopeGuard kokkos(start.argc(), start.argv());
    if (*run) return run_then_plot(run_args);
    if (action) return action();
  } catch (const SceneError& e) {
    return say_agreed(e.what(), 2);
  } catch (const UsageError& e) {
    return say_agreed(e.what(), 2);
  } catch (const std::invalid_argument& e) {
    return say_agreed(e.what(), 2);
  } catch (const FileError& e) {
    return say(e.what(), 1);
  } catch (const std::bad_alloc&) {
    return say("out of memory (fewer members, grains, samples or snapshots; the run's start line shows its estimate)",
               1);
  } catch (const std::exception& e) {
    return say(e.what(), 1);
  }
  return 0;
}

}  // namespace chainsim
