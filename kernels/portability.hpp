// The few places where Kokkos 3.4 and Kokkos 4.x+ spell things differently, in one header.
#pragma once

#include <Kokkos_Core.hpp>

#if KOKKOS_VERSION >= 30700
#include <Kokkos_MathematicalFunctions.hpp>
#endif

// Defined while a GPU compiler compiles device code (where libm's math is fast and vector-wide
// already), so a function can pick its host variant otherwise.
#if defined(__CUDA_ARCH__) || defined(__HIP_DEVICE_COMPILE__) || defined(__SYCL_DEVICE_ONLY__)
#define CHAINSIM_DEVICE_PASS 1
#endif

// Marks a lambda the host's vector loops call: GCC's inliner gives up on lambdas called from
// several loops (then "statement clobbers memory" and the loop stays scalar: measured 5x slower).
// nvcc's front end gets no attribute (its builds' host loops are not the fast path).
#if defined(__GNUC__) && !defined(__CUDACC__)
#define CHAINSIM_INLINE_LAMBDA __attribute__((always_inline))
#else
#define CHAINSIM_INLINE_LAMBDA
#endif

// A function the kernel calls once per step, kept out of line by GPU compilers: the drive's
// double-precision sines and cosines, inlined into every step variant of a kernel, made nvcc take
// 5x as long on the kernel units (63 s before [drive], 322 s after, measured). Host compilers
// inline as before (bitwise the same code).
#if defined(__CUDACC__) || defined(__HIPCC__)
#define CHAINSIM_OUT_OF_LINE __noinline__
#else
#define CHAINSIM_OUT_OF_LINE
#endif

namespace chainsim::math {

// Kokkos 3.7 moved the math functions from Kokkos::Experimental:: to Kokkos::.
#if KOKKOS_VERSION >= 30700
using Kokkos::cos;
using Kokkos::fabs;
using Kokkos::expm1;
using Kokkos::isfinite;
using Kokkos::log1p;
using Kokkos::pow;
using Kokkos::sin;
using Kokkos::sqrt;
#else
using Kokkos::Experimental::cos;
using Kokkos::Experimental::fabs;
using Kokkos::Experimental::expm1;
using Kokkos::Experimental::isfinite;
using Kokkos::Experimental::log1p;
using Kokkos::Experimental::pow;
using Kokkos::Experimental::sin;
using Kokkos::Experimental::sqrt;
#endif

}  // namespace chainsim::math

namespace chainsim {

// Kokkos::Profiling::ScopedRegion arrived after 3.4: the same, for any version.
class ProfilingRegion {
 public:
  explicit ProfilingRegion(const std::string& name) { Kokkos::Profiling::pushRegion(name); }
  ~ProfilingRegion() { Kokkos::Profiling::popRegion(); }
  ProfilingRegion(const ProfilingRegion&) = delete;
  ProfilingRegion& operator=(const ProfilingRegion&) = delete;
};

}  // namespace chainsim
