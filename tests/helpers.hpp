// Shared test helpers: scenes from inline TOML, runs on each enabled host backend.
#pragma once

#include <sys/wait.h>

#include <Kokkos_Core.hpp>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "ensemble/run.hpp"
#include "model/scene.hpp"

namespace chainsim::test {

// Runs a shell command and returns its exit status (-1 if it did not exit normally).
inline int exit_status(const std::string& command) {
  const int raw = std::system(command.c_str());
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

// Runs `chainsim ARGS` (the binary of this build) with its output redirected as `redirect` says.
inline int chainsim_exit(const std::string& args, const std::string& redirect = "> /dev/null 2>&1") {
  return exit_status(std::string(CHAINSIM_BINARY) + " " + args + " " + redirect);
}

inline Scene scene_from(const std::string& toml, const std::vector<std::string>& sets = {}) {
  return parse_scene(toml, "test-scene", sets);
}

// Host backends compiled into this Kokkos; each kernel test runs on all of them.
inline std::vector<std::string> host_backends() {
  std::vector<std::string> b;
#ifdef KOKKOS_ENABLE_SERIAL
  b.push_back("serial");
#endif
#ifdef KOKKOS_ENABLE_OPENMP
  b.push_back("openmp");
#endif
#ifdef KOKKOS_ENABLE_THREADS
  b.push_back("threads");
#endif
  return b;
}

// Bitwise equality where NaN (no value) equals NaN.
inline bool same_value(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// How many entries differ (same_value); -1 when the sizes differ.
inline int count_differences(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return -1;
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += !same_value(a[i], b[i]);
  return n;
}

inline double relative_difference(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(a), std::abs(b));
}

}  // namespace chainsim::test
