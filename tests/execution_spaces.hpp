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
#if CHAINSIM_KERNELS_ON_SERIAL
    std::declval<std::tuple<Kokkos::Serial>>(),
#endif
#if CHAINSIM_KERNELS_ON_OPENMP
    std::declval<std::tuple<Kokkos::OpenMP>>(),
#endif
#if CHAINSIM_KERNELS_ON_THREADS
    std::declval<std::tuple<Kokkos::Threads>>(),
#endif
#ifdef KOKKOS_ENABLE_CUDA
    std::declval<std::tuple<Kokkos::Cuda>>(),
#endif
    std::declval<std::tuple<>>()));

// What every backend is compared with: Serial, one thread, the plainest order of work. A Kokkos
// without Serial (a user's own build) compares with its default host space instead.
#if CHAINSIM_KERNELS_ON_SERIAL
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
// Whether the host reads a space's memory: a host space runs the host's instructions, so its
// results compare with Serial's bitwise; a device space (a GPU: FMA contraction, its own libm)
// compares within a bound derived from the arithmetic (tests/kernels/test_device_math.cpp,
// require_same in tests/helpers.hpp).
template <class Space>
inline constexpr bool host_accessible =
    Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename Space::memory_space>::accessible;

// The name run_scene_on takes for a space: "serial", "openmp", "threads", "cuda".
template <class Space>
std::string backend_name() {
  std::string name = Space::name();
  for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

// Whether run_scene_on's `name` is one of the build's device spaces.
template <class... Spaces>
bool names_device_space(const std::string& name, std::tuple<Spaces...>*) {
  return (false || ... || (!host_accessible<Spaces> && backend_name<Spaces>() == name));
}
inline bool is_device_backend(const std::string& name) {
  return names_device_space(name, static_cast<ExecutionSpaces*>(nullptr));
}

}  // namespace chainsim::test
