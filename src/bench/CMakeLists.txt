# chainsim-bench: the ensemble kernel's throughput against plain C++ loops of the same step,
# measured in the same run (bench.cpp says how). Its own binary: the user's chainsim carries no
# benchmark code (`chainsim bench` runs this one, from beside itself).
add_executable(chainsim-bench main.cpp bench.cpp)
target_link_libraries(chainsim-bench PRIVATE chainsim_host_spaces CLI11::CLI11)  # Serial rows too
chainsim_target_flags(chainsim-bench)
# The flags it reports it ran with (cmake/flags.cmake).
target_compile_definitions(chainsim-bench PRIVATE CHAINSIM_BENCH_FLAGS="${CHAINSIM_CXX_FLAGS_LINE}")
# Beside chainsim in the build tree too, where `chainsim bench` looks for it.
set_target_properties(chainsim-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
