# A project of its own that uses an installed chainsim (CI: cmake/consumer-check.sh):
#   cmake -S tests/consumer -B BUILD -DCMAKE_PREFIX_PATH=PREFIX && cmake --build BUILD && BUILD/consumer SCENE
cmake_minimum_required(VERSION 3.21)
project(chainsim_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(chainsim 0.1 REQUIRED)
message(STATUS "chainsim ${chainsim_VERSION} (${chainsim_BACKEND}, Kokkos ${chainsim_KOKKOS_VERSION}) from ${chainsim_DIR}")

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE chainsim::core)
