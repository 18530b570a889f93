// Runs a scene through the installed library, as another program would: load, run, check.
//   consumer SCENE.toml      (CI gives it the installed share/chainsim/paper-fig2.toml, shortened)
#include <Kokkos_Core.hpp>
#include <cstdio>
#include <exception>

#include <chainsim/chainsim_config.hpp>
#include <chainsim/ensemble/run.hpp>
#include <chainsim/io/scene_files.hpp>
#include <chainsim/model/scene.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer SCENE.toml\n");
    return 2;
  }
  Kokkos::ScopeGuard kokkos(argc, argv);
  try {
    const chainsim::Scene scene = chainsim::load_scene(argv[1], {"run.t_end=2"}, chainsim::scene_file_readers());
    const chainsim::RunResults results = chainsim::run_scene(scene);
    int unstable = 0;
    for (int code : results.status_code) unstable += code != int(chainsim::Status::Ok);
    std::printf("consumer: chainsim %s (%s): %zu members, %.3g grain-steps, %d unstable\n", CHAINSIM_VERSION,
                CHAINSIM_BACKEND_NAME, results.member_count(), results.grain_steps, unstable);
    return results.grain_steps > 0 && unstable == 0 && results.member_count() == scene.members.size() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
    return 1;
  }
}
