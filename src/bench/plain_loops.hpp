// The plain-loop baselines of the bench (src/bench only): the kernel's Gear4 step written as plain
// C++ loops over one chain's arrays, no Kokkos, M chains shared out over std::threads.
//   three: predict, forces, correct as three loops (the baseline the kernel is compared with);
//   two: the kernel's structure (forces from re-predicted positions, then predict + correct);
//   tiled: two done tile by tile (bitwise the same result, the tile stays in L1).
// Laws: "hertz" = law::Hertz::excess (precompressed form); "linear" (p = 1); "pow-libm" =
// expm1(p log1p(x)) from libm (the scalar baseline); "pow-vec" = law::General, the kernel's
// branch-free log1p/expm1 that the compiler vectorises (kernels/fast_math.hpp).
#pragma once

#include <string>
#include <utility>

#include "bench/measure.hpp"

namespace chainsim {
namespace bench {

struct PlainCase {
  std::string variant, law, real;  // variant: three, two, tiled; + "+pk" or "+pkbf" for peaks
  int tile = 256;
};

// One plain-loop case, timed as the kernel's are (time_repetitions).
Row measure_plain_case(const PlainCase& pc, int members, int grains, double p, int threads, const BenchSettings& s);

// The branch-free (+pkbf) and split (+pksplit) peak detectors against the kernel's (+pk): same
// chain, same steps, peaks compared bit for bit, and the number found (so that "equal" is not
// "both empty"). Real: double or float.
template <class Real>
std::pair<bool, int> branch_free_peaks_agree();

// Worst relative error of the vectorised general law (pow-vec) against a long-double reference,
// in units of epsilon. Real: double or float.
template <class Real>
double vec_excess_error(double p);

}  // namespace bench
}  // namespace chainsim
