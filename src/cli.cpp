#include "cli.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "chainsim_config.hpp"
#include "commands.hpp"
#include "ensemble.hpp"
#include "hdf5_file.hpp"
#include "revision.hpp"
#include "run.hpp"
#include "scene.hpp"
#if CHAINSIM_ENABLE_MPI
#include <algorithm>
#include <optional>

#include "mpi_run.hpp"
#endif

namespace chainsim {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_signal = 0;
// The first SIGINT/SIGTERM asks the run to stop after this sample (checkpoint kept); a second
// one kills at once.
extern "C" void on_signal(int sig) {
  if (g_signal) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
  g_signal = sig;
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Output path checks that can be made before any compute: parent writable, no clobbering.
void check_output(const std::string& path, bool overwrite, bool resume) {
  if (path.empty()) throw UsageError("output.path: empty; give -o PATH or [output] path");
  const fs::path p(path);
  if (fs::exists(p) && !overwrite && !resume)
    throw UsageError(fmt::format("output.path = \"{}\": file exists (pass --overwrite to replace it)", path));
  if (fs::is_directory(p)) throw UsageError(fmt::format("output.path = \"{}\": is a directory", path));
  std::error_code ec;
  if (p.has_parent_path()) fs::create_directories(p.parent_path(), ec);
  const std::string probe = path + ".probe";
  {
    std::ofstream f(probe, std::ios::binary | std::ios::app);
    if (!f) throw UsageError(fmt::format("output.path = \"{}\": cannot write there", path));
  }
  fs::remove(probe, ec);
}

// The file to resume from: PATH itself when an interrupted run left it, else the last periodic
// checkpoint PATH.partial.
RunResults find_checkpoint(const std::string& path) {
  for (const std::string& candidate : {path, path + ".partial"}) {
    if (!fs::exists(candidate)) continue;
    RunResults r = read_results(candidate);
    if (r.complete) throw UsageError(fmt::format("--resume: {} is a finished run; nothing to resume", candidate));
    if (r.checkpoint.present) return r;
  }
  throw UsageError(fmt::format("--resume: no checkpoint at {} or {}.partial", path, path));
}

long available_memory_bytes() {
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  long kb = 0;
  while (meminfo >> key >> kb) {
    if (key == "MemAvailable:") return kb * 1024;
    meminfo.ignore(256, '\n');
  }
  return -1;
}

double estimated_bytes(const Scene& scene) {
  double bytes = 0;
  const double K = scene.observe.snapshots.size();
  for (const auto& m : scene.members) {
    const int values = state_values(m.method);
    const double real = m.precision == Precision::Float ? 4 : 8;
    bytes += (m.grains + 1) * (real * (values + 1) + 2 * 8 * scene.observe.leading_peak);
    bytes += m.grains * K * 2 * 8 * 2;  // snapshots on device and host
    bytes += m.grains * 8 * 4 * scene.observe.leading_peak;  // host copies of the peaks
  }
  return bytes;
}

std::string default_output(const std::string& scene_path) {
  return (fs::path("out") / fs::path(scene_path).stem()).string() + ".h5";
}

int run_command(const std::string& scene_path, const std::string& output, const std::vector<std::string>& sets,
                bool overwrite, bool quiet, bool resume) {
#if CHAINSIM_ENABLE_MPI
  // Under mpirun -np K (K > 1) the ranks share the members and write the file together; rank 0 talks.
  const int ranks = mpi::size(), rank = mpi::rank();
#else
  const int ranks = 1, rank = 0;
#endif
  const bool report = !quiet;
  quiet = quiet || rank != 0;
  Scene scene = load_scene(scene_path, sets);
  if (rank == 0)
    for (const auto& w : scene.warnings) fmt::print(stderr, "chainsim: warning: {}\n", w);
  const std::string path = !output.empty() ? output : !scene.output_path.empty() ? scene.output_path
                                                                                 : default_output(scene_path);
  const double need = estimated_bytes(scene);
  const long have = available_memory_bytes();
  if (have > 0 && need > 0.8 * double(have))
    throw UsageError(fmt::format("scene needs about {:.3g} GB, more than 80% of the {:.3g} GB available",
                                 need / 1e9, double(have) / 1e9));
  check_output(path, overwrite, resume);
  RunResults resume_from;
  if (resume) resume_from = find_checkpoint(path);
#if CHAINSIM_ENABLE_MPI
  const auto& names = resume_from.checkpoint.blob_names;
  if (resume && ranks == 1 && std::find(names.begin(), names.end(), "mpi/ranks") != names.end())
    throw UsageError(fmt::format("--resume: {} holds the checkpoint of an MPI run; resume it with mpirun and the same -np", path));
#endif

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const bool tty = isatty(STDERR_FILENO);
  if (!quiet)
    fmt::print(stderr, "chainsim {}: {} members ({}), t_end = {}, backend {}, ~{:.3g} MB -> {}\n", CHAINSIM_VERSION,
               scene.members.size(), scene.swept.empty() ? "no sweep" : fmt::format("sweeping {}", fmt::join(scene.swept, ", ")),
               scene.run.t_end, CHAINSIM_BACKEND_NAME, need / 1e6, path);

  double last_print = -1e9;
  RunOptions options;
  options.on_sample = [&](const RunProgress& p) {
    const bool last = p.time >= p.t_end;
    if (!quiet && (last || p.wall_seconds - last_print >= (tty ? 0.2 : 5.0))) {
      last_print = p.wall_seconds;
      const double rate = p.wall_seconds > 0 ? p.grain_steps / p.wall_seconds : 0;
      const double eta = p.time > 0 ? p.wall_seconds * (p.t_end - p.time) / p.time : 0;
      const std::string line = fmt::format("t = {:.4g}/{:.4g} ({:3.0f}%)  {:.3g} grain-steps/s  ETA {:.1f} s  failed {}",
                                           p.time, p.t_end, 100 * p.time / p.t_end, rate, eta, p.failed);
      if (tty) fmt::print(stderr, "\r{}\033[K{}", line, last ? "\n" : "");
      else fmt::print(stderr, "{}\n", line);
    }
    return g_signal == 0;
  };
  if (resume) {
    options.resume = &resume_from;
    if (!quiet)
      fmt::print(stderr, "resuming from sample {} (t = {:.6g})\n", resume_from.checkpoint.samples_done,
                 resume_from.checkpoint.samples_done > 0 ? sample_times(scene)[resume_from.checkpoint.samples_done - 1] : 0.0);
  }
  // Periodic checkpoints go to PATH.partial, written beside and renamed over it, so a kill at
  // any moment leaves the previous checkpoint whole.
  const std::string partial = path + ".partial";
  options.checkpoint_every = scene.run.checkpoint_every;
  options.checkpoint_wall_seconds = scene.run.checkpoint_wall_seconds;
  options.on_checkpoint = [&](const RunResults& r) {
    write_results_partial(r, partial + ".tmp");
    fs::rename(partial + ".tmp", partial);
  };
  // What the summary line reports (under MPI, of every rank).
  std::size_t members = 0;
  int failed = 0;
  bool complete = false;
  double wall_seconds = 0, grain_steps = 0;
  auto summarize = [&](const RunResults& r) {
    members = r.member_count();
    for (int c : r.status_code) failed += c != int(Status::Ok) && c != int(Status::Interrupted);
    complete = r.complete, wall_seconds = r.wall_seconds, grain_steps = r.grain_steps;
  };
#if CHAINSIM_ENABLE_MPI
  if (ranks > 1) {
    // Every rank writes its members' rows of the checkpoint and of the file (parallel HDF5).
    auto write_checkpoint = [&](const RunResults& local, const FileShare& share) {
      write_results_collective(local, share, partial, partial + ".tmp");
    };
    try {
      mpi::RankResults out = mpi::run_scene_ranks(scene, options, write_checkpoint, report);
      resume_from = RunResults{};
      write_results_collective(out.local, out.share, path, path + ".partial");
      summarize(out.local);
      members = out.share.members, failed = out.failed;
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
    if (rank != 0) return g_signal ? 128 + g_signal : 0;
  } else {
    RunResults results = run_scene(scene, options);
    resume_from = RunResults{};
    write_results(results, path);
    summarize(results);
  }
#else
  (void)report, (void)ranks;
  RunResults results = run_scene(scene, options);
  resume_from = RunResults{};
  write_results(results, path);
  summarize(results);
#endif
  std::error_code ec;
  fs::remove(partial, ec);  // the file itself now holds everything (and a checkpoint if interrupted)

  if (!quiet)
    fmt::print(stderr, "{} {} members in {:.2f} s, {:.3g} grain-steps/s{}; wrote {}\n",
               complete ? "ran" : "interrupted:", members, wall_seconds,
               wall_seconds > 0 ? grain_steps / wall_seconds : 0.0,
               failed ? fmt::format(", {} members unstable (see info)", failed) : "", path);
  if (g_signal) return 128 + g_signal;
  return 0;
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

  std::string scene_path, output, file;
  std::vector<std::string> sets;
  bool overwrite = false, quiet = false, resume = false;
  CLI::App* run = app.add_subcommand("run", "run a scene and write its HDF5 file");
  run->add_option("scene", scene_path, "scene file (TOML)")->required();
  run->add_option("-o,--output", output, "output file (overrides output.path)");
  run->add_option("--set", sets, "override a scene key: --set kick.v_i=[0.01,6]")->take_all();
  run->add_flag("--overwrite", overwrite, "replace an existing output file");
  run->add_flag("-q,--quiet", quiet, "no progress on stderr");
  run->add_flag("--resume", resume, "continue an interrupted run from its checkpoint (same scene and --set)");

  CLI::App* info = app.add_subcommand("info", "summarise a chainsim HDF5 file");
  info->add_option("file", file, "HDF5 file")->required();

  // Subcommands that live in their own modules register themselves and set `action`.
  std::function<int()> action;
  register_analyze_command(app, action);
  register_bench_command(app, action);
  register_tradeoff_command(app, action);

  try {
    app.parse(int(ours.size()), ours.data());
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "chainsim: error: " << e.what() << " (see chainsim --help)\n";
    return 2;
  }

  try {
    if (*info) {
      print_info(read_results(file), std::cout);
      return 0;
    }
    if (!getenv("OMP_PROC_BIND")) setenv("OMP_PROC_BIND", "false", 0);  // quiets Kokkos' warning
#if CHAINSIM_ENABLE_MPI
    std::optional<mpi::Session> mpi_session;  // before Kokkos, finalised after it
    if (*run) mpi_session.emplace(argc, argv);
#endif
    Kokkos::ScopeGuard kokkos(argc, argv);
    if (*run) return run_command(scene_path, output, sets, overwrite, quiet, resume);
    if (action) return action();
  } catch (const SceneError& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 2;
  } catch (const FileError& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "chainsim: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace chainsim
