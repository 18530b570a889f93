// The execution spaces this Kokkos enables, as one type list: the kernel tests are
// TEMPLATE_LIST_TEST_CASEs over it, so each runs on every backend of the build and compares
// with Serial (the pattern of ArborX's ArborX_EnableDeviceTypes.hpp).
#pragma once

#include <Kokkos_Core.hpp>
#include <cctype>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include "chainsim_config.hpp"

namespace chainsim::test {

using ExecutionSpaces = decltype(std::tuple_cat(
#ifdef KOKKOS_ENABLE_SERIAL
    std::declval<std::tuple<Kokkos::Serial>>(),
#endif
#ifdef KOKKOS_ENABLE_OPENMP
    std::declval<std::tuple<Kokkos::OpenMP>>(),
#endif
#ifdef KOKKOS_ENABLE_THREADS
    std::declval<std::tuple<Kokkos::Threads>>(),
#endif
#ifdef KOKKOS_ENABLE_CUDA
    std::declval<std::tuple<Kokkos::Cuda>>(),
#endif
    std::declval<std::tuple<>>()));

// What every backend is compared with: Serial, one thread, the plainest order of work. A Kokkos
// without Serial (a user's own build) compares with its default host space instead.
#ifdef KOKKOS_ENABLE_SERIAL
using ReferenceSpace = Kokkos::Serial;
#else
using ReferenceSpace = Kokkos::DefaultHostExecutionSpace;
#endif

template <class Space, class List>
struct ListHolds;
template <class Space, class... Spaces>
struct ListHolds<Space, std::tuple<Spaces...>> : std::disjunction<std::is_same<Space, Spaces>...> {};

// The list must hold the space the build runs on, or its kernels would go untested.
static_assert(ListHolds<CHAINSIM_EXECUTION_SPACE, ExecutionSpaces>::value,
              "tests/execution_spaces.hpp: the build's execution space is missing from ExecutionSpaces");
// The name run_scene_on takes for a space: "serial", "openmp", "threads", "cuda".
template <class Space>
std::string backend_name() {
  std::string name = Space::name();
  for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

}  // namespace chainsim::test
