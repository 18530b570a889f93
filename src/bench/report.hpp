// The bench's report (src/bench only): the parent's table of every group's rows, the checks, the
// targets, the JSON file and the plot, once all groups are in.
#pragma once

#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "bench/measure.hpp"

namespace chainsim {
namespace bench {

// What the parent learnt: the rows and the few figures the table, the checks and JSON share.
struct Report {
  const BenchSettings& s;
  const Axes& a;
  const std::vector<std::pair<std::string, int>>& groups;
  std::vector<Row> rows;
  double total_seconds = 0, clock_hz = 0;
  double err_d = 0, err_f = 0;              // law::General's worst error, in epsilons
  const Row *on = nullptr, *off = nullptr;  // the fig2 rows

  const Row* find_kernel(const std::string& backend, int threads, const std::string& real, double p, int members,
                         int grains) const {
    for (const Row& r : rows)
      if (r.kind == "kernel" && r.backend == backend && r.threads == threads && r.variant == "gear4" &&
          r.real == real && r.p == p && r.members == members && r.grains == grains && r.watch == s.watch)
        return &r;
    return nullptr;
  }
};

// The flags this build compiled the bench and the kernels with (CMake's, cmake/flags.cmake), and
// which vector instruction set they let the compiler use.
std::string build_flags();

// The table of every group's rows, the checks (the vectorised law's accuracy, the peak detectors,
// the fig2 job) and the throughput targets.
void print_report(std::ostream& o, const Report& rep);

// Whole or not at all (write_whole: a full disk is an error, and leaves nothing).
void write_json(const std::string& json_path, const Report& rep);
// runs/plot_bench.py on the JSON file.
void plot(const std::string& json_path, const std::string& plot_path);
// An output's folder exists (made as run makes -o's) and takes files, before any measuring.
void check_output(const std::string& option, const std::string& path);

}  // namespace bench
}  // namespace chainsim
