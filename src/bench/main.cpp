// chainsim-bench (`chainsim bench` runs it too): the command line; the measuring lives in bench.cpp.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <Kokkos_Core.hpp>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench/bench.hpp"
#include "cli/kokkos_start.hpp"
#include "common/process.hpp"

namespace chainsim {
namespace {

void add_bench_options(CLI::App* bench, BenchSettings* s) {
  auto* quick = bench->add_flag("--quick", "the quick subset (default): M 2 and 8, N 2000, gear4, p 1.5 and 1.37");
  bench->add_flag("--full", s->full, "the whole matrix: M 1..128, N 2000 and 20000, all integrators, Serial too")
      ->excludes(quick);
  bench->add_option("--reps", s->reps, "timed repetitions per case (median, min, max)")->check(CLI::Range(1, 1000));
  bench->add_option("--seconds", s->seconds, "target seconds per repetition")->check(CLI::Range(0.001, 100.0));
  bench->add_option("--json", s->json_path, "write the results as JSON here");
  bench->add_option("--plot", s->plot_path, "write a PNG plot here (runs/plot_bench.py)");
  bench->add_option("--thread-counts", s->thread_counts, "OpenMP thread counts (default 1 2)")->delimiter(',');
  bench
      ->add_option(
          "--backends", s->backends,
          "serial, openmp, device (GPU builds) (quick: openmp; full: serial and openmp; GPU builds add device)")
      ->delimiter(',');
  bench->add_option("--members", s->members, "ensemble sizes M")->delimiter(',');
  bench->add_option("--grains", s->grains, "chain lengths N")->delimiter(',');
  bench->add_option("--exponents", s->exponents, "contact exponents p")->delimiter(',');
  bench->add_option("--methods", s->methods, "gear4, gear6, verlet")->delimiter(',');
  bench->add_option("--precisions", s->precisions, "double, float")->delimiter(',');
  std::vector<std::string> model_names = bench_models({"all"});
  model_names.push_back("all");
  bench
      ->add_option("--models", s->models,
                   "chain models beside the paper's (gear4): all (one per kernel family, then the features), or any "
                   "of: " +
                       fmt::format("{}", fmt::join(bench_models({"all"}), ", ")))
      ->delimiter(',')
      ->check(CLI::IsMember(model_names));
  bench->add_option("--watch", s->watch, "kernel observer: nothing, peaks (default), pulse")
      ->check(CLI::IsMember({"nothing", "peaks", "pulse"}));
  bench->add_flag("!--no-baseline", s->baseline, "skip the plain C++ loops");
  bench
      ->add_option("--baselines", s->baselines,
                   "all (default: also the prototypes) or required (three-loop hertz only)")
      ->check(CLI::IsMember({"all", "required"}));
  bench->add_flag("!--no-fig2", s->fig2, "skip the paper-fig2 job (window on vs off)");
  bench->add_option("--fig2-scene", s->fig2_scene, "scene for the window on/off job (default runs/paper-fig2.toml)");
  bench->add_option("--fig2-reps", s->fig2_reps, "repetitions of the fig2 job")->check(CLI::Range(1, 100));
  // Internal: how the parent starts a child for one (backend, thread count).
  bench->add_option("--child-backend", s->child_backend)->group("");
  bench->add_option("--child-threads", s->child_threads)->group("");
  bench->add_option("--child-out", s->child_out)->group("");
}

int bench_main(int argc, char** argv) {
  // Kokkos' own flags (--kokkos-num-threads=...) go to Kokkos, the rest to CLI11.
  std::vector<char*> ours{argv[0]};
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--kokkos-", 0) != 0) ours.push_back(argv[i]);
  CLI::App app{
      "chainsim-bench: kernel throughput (grain-steps/s) against a plain C++ loop; --quick (default) or --full.\n"
      "Each (backend, thread count) runs in a child process (chainsim-bench re-launched with\n"
      "--kokkos-num-threads=N), since OpenMP fixes its thread count when Kokkos starts."};
  BenchSettings s;
  add_bench_options(&app, &s);
  try {
    app.parse(int(ours.size()), ours.data());
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "chainsim-bench: error: " << e.what() << " (see chainsim-bench --help)\n";
    return 2;
  }
  try {
    if (!getenv("OMP_PROC_BIND")) setenv("OMP_PROC_BIND", "false", 0);  // quiets Kokkos' warning
    // A bad thread or device setting: std::invalid_argument, exit 2.
    KokkosStart start(argc, argv, "chainsim-bench");
    for (const auto& line : start.notes()) print_or_drop(stderr, "{}\n", line);
    Kokkos::ScopeGuard kokkos(start.argc(), start.argv());
    return run_bench(s);
  } catch (const std::invalid_argument& e) {
    std::cerr << "chainsim-bench: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "chainsim-bench: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace
}  // namespace chainsim

int main(int argc, char** argv) {
  chainsim::guard_standard_streams();  // before anything is opened or written
  return chainsim::bench_main(argc, argv);
}
