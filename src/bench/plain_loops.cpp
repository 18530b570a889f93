// The plain-loop baselines (bench/plain_loops.hpp): the laws, one chain's arrays, the loops.
#include "bench/plain_loops.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "kernels/force_law.hpp"  // the plain loops' laws
#include "ensemble/batch.hpp"
#include "model/scene.hpp"

namespace chainsim {
namespace bench {
namespace {

// The three precompressed excess laws of the plain loops: (1 + x)^p - 1, -1 once separated.
struct HertzExcess {
  [[maybe_unused]] static constexpr const char* name = "hertz";
  template <class Real>
  static Real excess(Real x, Real p) {
    return law::Hertz::excess(x, p);
  }
};
struct LinearExcess {  // p = 1: no sqrt, no division; against hertz it prices the sqrt and the divide
  [[maybe_unused]] static constexpr const char* name = "linear";
  template <class Real>
  static Real excess(Real x, Real p) {
    return law::Linear::excess(x, p);
  }
};
struct LibmExcess {
  [[maybe_unused]] static constexpr const char* name = "pow-libm";
  template <class Real>
  static Real excess(Real x, Real p) {
    const Real xc = x > Real(-1) ? x : Real(-1);
    return std::expm1(p * std::log1p(xc));
  }
};
struct VecExcess {  // the kernel's general law on the host: fast::excess_power
  [[maybe_unused]] static constexpr const char* name = "pow-vec";
  template <class Real>
  static Real excess(Real x, Real p) {
    return law::General::excess(x, p);
  }
};

}  // namespace

// Worst relative error of VecExcess against a long-double reference, in units of epsilon.
template <class Real>
double vec_excess_error(double p) {
  double worst = 0;
  std::uint64_t seed = 88172645463325252ULL;
  auto uniform = [&]() {
    seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
    return double(seed >> 11) * 0x1p-53;
  };
  for (int i = 0; i < 200000; ++i) {
    const double mag = std::pow(10.0, -16 + 17.5 * uniform());  // 1e-16 .. 30
    const Real x = Real(uniform() < 0.5 ? -std::min(mag, 0.999) : mag);
    const long double exact = std::expm1l((long double)Real(p) * std::log1pl((long double)x));
    const long double got = VecExcess::excess(x, Real(p));
    if (exact != 0) worst = std::max(worst, double(std::fabs((got - exact) / exact)));
  }
  for (Real x : {Real(-1), Real(-1.5), Real(-1e30)})  // separated: exactly -1
    if (VecExcess::excess(x, Real(p)) != Real(-1)) return INFINITY;
  return worst / std::numeric_limits<Real>::epsilon();
}

// ---------------------------------------------------------------------------------------------
// The plain loop: one chain in plain 64-byte aligned arrays.

namespace {

template <class Real>
struct PlainChain {
  int n = 0;
  Real accel = 0, peak_threshold = 0;
  double dt = 0;
  std::int64_t step = 0;  // steps done (the peak detector needs the time)
  std::vector<std::unique_ptr<void, void (*)(void*)>> store;
  Real *r0, *r1, *r2, *r3, *force, *coef, *inv;
  double *peak_value, *peak_time;

  template <class T>
  T* allocate(std::size_t count) {
    const std::size_t bytes = (count * sizeof(T) + 63) / 64 * 64;
    void* x = std::aligned_alloc(64, bytes);
    if (!x) throw std::bad_alloc();
    std::memset(x, 0, bytes);
    store.emplace_back(x, std::free);
    return static_cast<T*>(x);
  }

  PlainChain(int grains, double p, double v_i, double dt_) : n(grains), dt(dt_) {
    Real* a[7];
    for (Real*& x : a) x = allocate<Real>(std::size_t(grains) + 1);  // + the floor grain
    r0 = a[0], r1 = a[1], r2 = a[2], r3 = a[3], force = a[4], coef = a[5], inv = a[6];
    peak_value = allocate<double>(grains);
    peak_time = allocate<double>(grains);
    const double mass = 1, gravity = 1, eta = paper::hertz_eta;
    for (int i = 0; i < n; ++i) {
      coef[i] = Real(mass * gravity * (i + 1));
      inv[i] = Real(1.0 / equilibrium_overlap(mass, gravity, eta, p, i + 1));
      peak_time[i] = -1;
    }
    r1[0] = Real(v_i * dt);
    accel = Real(dt * dt / (2 * mass));
    peak_threshold = Real(1e-3 * v_i * dt);
  }
};

// Predict, forces, correct: three loops over plain arrays (grain n is the floor, never moves).
template <class Law, class Real>
void plain_three(PlainChain<Real>& c, std::int64_t steps, Real p) {
  const int n = c.n;
  Real* __restrict r0 = c.r0;
  Real* __restrict r1 = c.r1;
  Real* __restrict r2 = c.r2;
  Real* __restrict r3 = c.r3;
  Real* __restrict f = c.force;
  const Real* __restrict coef = c.coef;
  const Real* __restrict inv = c.inv;
  const Real accel = c.accel;
  for (std::int64_t s = 0; s < steps; ++s) {
    for (int i = 0; i < n; ++i) {
      r0[i] = r0[i] + r1[i] + r2[i] + r3[i];
      r1[i] = r1[i] + Real(2) * r2[i] + Real(3) * r3[i];
      r2[i] = r2[i] + Real(3) * r3[i];
    }
    for (int i = 0; i < n; ++i) f[i + 1] = coef[i] * Law::excess((r0[i] - r0[i + 1]) * inv[i], p);
    for (int i = 0; i < n; ++i) {
      const Real a = (f[i] - f[i + 1]) * accel, d = a - r2[i];
      r0[i] += Real(1.0 / 6.0) * d;
      r1[i] += Real(5.0 / 6.0) * d;
      r2[i] = a;
      r3[i] += Real(1.0 / 3.0) * d;
    }
  }
  c.step += steps;
}

// Bitwise select without a branch: GCC cannot sink `a`'s computation into a conditional block.
inline double blend(bool pick_a, double a, double b) {
  const std::uint64_t m = -std::uint64_t(pick_a);
  return fast::from_bits<double>((fast::to_bits(a) & m) | (fast::to_bits(b) & ~m));
}

enum class PlainPeaks { None, Branchy, BranchFree, Split };
constexpr int max_split_tile = 256;

// The kernel's two passes (forces from re-predicted positions; predict + correct), over tiles
// of `tile` grains: pass 1 of a tile reads grain b (the next tile's first, not yet stepped),
// pass 2 needs force[a] (the tile below's last contact): the same arithmetic, bitwise, as two
// whole-chain passes (tile >= n), with the tile still in L1 when pass 2 reads it.
// Peaks: the kernel's leading-peak detector as advance.hpp writes it (Branchy: && and the
// division inside the if, which keeps GCC from vectorising pass 2), or the same arithmetic
// branch-free (every condition evaluated, frac always computed, bitwise blends): the same
// peaks, bit for bit, and pass 2 vectorises. Split: pass 2 only tests for a hit (compares and
// an OR, vectorised) and keeps the tile's old v and a in a stack buffer; the detector proper
// runs, scalar and exactly as written, on the rare tiles that had a hit: any detector (the
// cubic one too) costs nothing per grain-step that has no hit.
template <class Law, PlainPeaks Peaks, class Real>
void plain_two(PlainChain<Real>& c, std::int64_t steps, Real p, int tile) {
  const int n = c.n;
  Real* __restrict r0 = c.r0;
  Real* __restrict r1 = c.r1;
  Real* __restrict r2 = c.r2;
  Real* __restrict r3 = c.r3;
  Real* __restrict f = c.force;
  const Real* __restrict coef = c.coef;
  const Real* __restrict inv = c.inv;
  double* __restrict peak_value = c.peak_value;
  double* __restrict peak_time = c.peak_time;
  const Real accel = c.accel, threshold = c.peak_threshold;
  const double dt = c.dt;
  if (Peaks == PlainPeaks::Split && tile > max_split_tile) throw std::invalid_argument("bench: split tile too large");
  Real old_v[Peaks == PlainPeaks::Split ? max_split_tile : 1], old_a[Peaks == PlainPeaks::Split ? max_split_tile : 1];
  for (std::int64_t s = 0; s < steps; ++s) {
    const std::int64_t step = c.step + s;
    const double step_d = double(step);
    for (int a = 0; a < n; a += tile) {
      const int b = std::min(n, a + tile);
      int any_hit = 0;
      // ivdep, as in the kernel: with this many arrays GCC gives up on runtime alias checks
      // (local __restrict pointers do not carry into the tile loop).
#pragma GCC ivdep
      for (int i = a; i < b; ++i) {
        const Real here = r0[i] + r1[i] + r2[i] + r3[i];
        const Real below = r0[i + 1] + r1[i + 1] + r2[i + 1] + r3[i + 1];
        f[i + 1] = coef[i] * Law::excess((here - below) * inv[i], p);
      }
#pragma GCC ivdep
      for (int i = a; i < b; ++i) {
        const Real v_old = r1[i], a_old = r2[i];
        const Real q0 = r0[i] + r1[i] + r2[i] + r3[i];
        const Real q1 = r1[i] + Real(2) * r2[i] + Real(3) * r3[i];
        const Real q2 = r2[i] + Real(3) * r3[i];
        const Real acc = (f[i] - f[i + 1]) * accel, d = acc - q2;
        const Real v_new = q1 + Real(5.0 / 6.0) * d;
        r0[i] = q0 + Real(1.0 / 6.0) * d;
        r1[i] = v_new;
        r2[i] = acc;
        r3[i] = r3[i] + Real(1.0 / 3.0) * d;
        if constexpr (Peaks == PlainPeaks::Branchy) {
          if (peak_time[i] < 0 && a_old > Real(0) && acc <= Real(0) && v_new > threshold) {
            const Real frac = a_old / (a_old - acc);
            peak_value[i] = double(v_old + frac * a_old) / dt;
            peak_time[i] = (double(step) + double(frac)) * dt;
          }
        }
        if constexpr (Peaks == PlainPeaks::BranchFree) {
          const bool hit = (peak_time[i] < 0) & (a_old > Real(0)) & (acc <= Real(0)) & (v_new > threshold);
          const Real frac = a_old / (a_old - acc);
          peak_value[i] = blend(hit, double(v_old + frac * a_old) / dt, peak_value[i]);
          peak_time[i] = blend(hit, (step_d + double(frac)) * dt, peak_time[i]);
        }
        if constexpr (Peaks == PlainPeaks::Split) {
          old_v[i - a] = v_old, old_a[i - a] = a_old;
          any_hit |= int(peak_time[i] < 0) & int(a_old > Real(0)) & int(acc <= Real(0)) & int(v_new > threshold);
        }
      }
      if constexpr (Peaks == PlainPeaks::Split) {
        if (any_hit) {
          for (int i = a; i < b; ++i) {
            const Real v_old = old_v[i - a], a_old = old_a[i - a];
            if (peak_time[i] < 0 && a_old > Real(0) && r2[i] <= Real(0) && r1[i] > threshold) {
              const Real frac = a_old / (a_old - r2[i]);
              peak_value[i] = double(v_old + frac * a_old) / dt;
              peak_time[i] = (double(step) + double(frac)) * dt;
            }
          }
        }
      }
    }
  }
  c.step += steps;
}

template <class Law, class Real>
void plain_steps(const PlainCase& pc, PlainChain<Real>& c, std::int64_t steps, double p) {
  const std::string& v = pc.variant;
  if (v == "three") return plain_three<Law>(c, steps, Real(p));
  const int tile = v.rfind("tiled", 0) == 0 ? pc.tile : c.n;
  const auto suffix = v.find('+') == std::string::npos ? std::string() : v.substr(v.find('+'));
  if (suffix == "+pk") return plain_two<Law, PlainPeaks::Branchy>(c, steps, Real(p), tile);
  if (suffix == "+pkbf") return plain_two<Law, PlainPeaks::BranchFree>(c, steps, Real(p), tile);
  if (suffix == "+pksplit") return plain_two<Law, PlainPeaks::Split>(c, steps, Real(p), std::min(tile, max_split_tile));
  return plain_two<Law, PlainPeaks::None>(c, steps, Real(p), tile);
}

template <class Real, class Law>
Row measure_plain(const PlainCase& pc, int members, int grains, double p, int threads, const BenchSettings& s) {
  std::vector<PlainChain<Real>> chains;
  chains.reserve(members);
  for (int m = 0; m < members; ++m)
    chains.emplace_back(grains, p, members > 1 ? 0.01 * std::pow(1000.0, double(m) / (members - 1)) : 1.0, 5e-4);
  auto run = [&](std::int64_t steps) {
    const auto t0 = Clock::now();
    if (threads == 1) {
      for (auto& c : chains) plain_steps<Law>(pc, c, steps, p);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t]() {
          for (int m = t; m < members; m += threads) plain_steps<Law>(pc, chains[m], steps, p);
        });
      for (auto& th : pool) th.join();
    }
    return seconds_since(t0);
  };
  Row r;
  r.kind = "plain", r.backend = "plain", r.threads = threads, r.variant = pc.variant, r.real = pc.real;
  r.law = pc.law, r.p = p, r.members = members, r.grains = grains;
  r.watch = pc.variant.rfind("tiled", 0) == 0 ? fmt::format("tile={}", pc.tile) : "";
  // 4 values, force, 2 contact-table entries; the peak detector reads peak_time (and writes both)
  r.bytes_per_grain = 7 * sizeof(Real) + (pc.variant.find("+pk") != std::string::npos ? 16 : 0);
  time_repetitions(run, double(members) * grains, s, r);
  for (const auto& c : chains)
    for (int i = 0; i < grains; ++i) r.ok = r.ok && std::isfinite(double(c.r0[i])) && std::isfinite(double(c.r1[i]));
  return r;
}

}  // namespace

template <class Real>
std::pair<bool, int> branch_free_peaks_agree() {
  PlainChain<Real> a(2000, 1.5, 1.0, 5e-4), b(2000, 1.5, 1.0, 5e-4), c(2000, 1.5, 1.0, 5e-4);
  plain_two<HertzExcess, PlainPeaks::Branchy>(a, 40000, Real(1.5), a.n);
  plain_two<HertzExcess, PlainPeaks::BranchFree>(b, 40000, Real(1.5), 256);
  plain_two<HertzExcess, PlainPeaks::Split>(c, 40000, Real(1.5), 256);
  bool same = true;
  int found = 0;
  for (const PlainChain<Real>* o : {&b, &c})
    for (int i = 0; i < a.n; ++i)
      same = same && std::memcmp(&a.peak_time[i], &o->peak_time[i], 8) == 0 &&
             std::memcmp(&a.peak_value[i], &o->peak_value[i], 8) == 0 &&
             std::memcmp(&a.r0[i], &o->r0[i], sizeof(Real)) == 0;
  for (int i = 0; i < a.n; ++i) found += a.peak_time[i] >= 0;
  return {same, found};
}

template std::pair<bool, int> branch_free_peaks_agree<double>();
template std::pair<bool, int> branch_free_peaks_agree<float>();
template double vec_excess_error<double>(double p);
template double vec_excess_error<float>(double p);

Row measure_plain_case(const PlainCase& pc, int members, int grains, double p, int threads, const BenchSettings& s) {
  auto with_law = [&](auto real) -> Row {
    using Real = decltype(real);
    if (pc.law == "hertz") return measure_plain<Real, HertzExcess>(pc, members, grains, p, threads, s);
    if (pc.law == "pow-libm") return measure_plain<Real, LibmExcess>(pc, members, grains, p, threads, s);
    if (pc.law == "linear") return measure_plain<Real, LinearExcess>(pc, members, grains, p, threads, s);
    return measure_plain<Real, VecExcess>(pc, members, grains, p, threads, s);
  };
  return pc.real == "double" ? with_law(double{}) : with_law(float{});
}

}  // namespace bench
}  // namespace chainsim
