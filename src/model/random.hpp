// Seeded random numbers that are the same on every platform and standard library: the engine is
// std::mt19937_64 (its output is fixed by the standard), the distributions are written here
// (std::normal_distribution and std::uniform_real_distribution are not: libstdc++ and libc++
// give different numbers for one seed). Used for random grain profiles and initial states.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace chainsim {

class PortableRandom {
 public:
  explicit PortableRandom(std::uint64_t seed) : engine_(seed) {}

  // Uniform in [0, 1): the top 53 bits of one draw, so every double is exact.
  double uniform01() { return double(engine_() >> 11) * 0x1p-53; }
  // Uniform in [-1, 1).
  double symmetric() { return 2 * uniform01() - 1; }
  // Standard normal by Box-Muller, both values of a pair used in turn.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1 - uniform01();  // (0, 1]: the logarithm stays finite
    const double u2 = uniform01();
    const double r = std::sqrt(-2 * std::log(u1));
    constexpr double two_pi = 6.283185307179586476925286766559;
    spare_ = r * std::sin(two_pi * u2);
    has_spare_ = true;
    return r * std::cos(two_pi * u2);
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace chainsim
