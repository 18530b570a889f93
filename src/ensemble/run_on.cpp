// run_scene_on: a scene on a named host backend, for the tests and the bench. In the library
// chainsim_host_spaces with the other host spaces' kernels, which the user binary does not link.
#include "chainsim_config.hpp"
#include "ensemble/batch.hpp"

namespace chainsim {

RunResults run_scene_on(const std::string& backend, const Scene& scene, const RunOptions& options) {
#if CHAINSIM_KERNELS_ON_SERIAL
  if (backend == "serial") return run_on<Kokkos::Serial>(scene, options, backend);
#endif
#if CHAINSIM_KERNELS_ON_OPENMP
  if (backend == "openmp") return run_on<Kokkos::OpenMP>(scene, options, backend);
#endif
#if CHAINSIM_KERNELS_ON_THREADS
  if (backend == "threads") return run_on<Kokkos::Threads>(scene, options, backend);
#endif
  if (backend == CHAINSIM_BACKEND_NAME) return run_scene(scene, options);
  throw std::runtime_error("backend '" + backend + "' is not enabled in this Kokkos build");
}

}  // namespace chainsim
