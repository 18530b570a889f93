// Catch2 main with Kokkos initialised once for the whole suite.
#define CATCH_CONFIG_RUNNER
#include <Kokkos_Core.hpp>
#include <cstdlib>
#include <catch2/catch.hpp>

int main(int argc, char* argv[]) {
  setenv("OMP_PROC_BIND", "false", 0);  // Kokkos warns without it; the tests pin nothing
  Kokkos::ScopeGuard kokkos(argc, argv);
  return Catch::Session().run(argc, argv);
}
