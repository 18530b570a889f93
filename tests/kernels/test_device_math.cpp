// Each force law, lattice bond and integrator step evaluated inside a kernel on every execution
// space of the build, against the host's evaluation of the same function, over the whole range
// a scene reaches. Two kinds of comparison, by where the space runs:
//   a host space (Serial, OpenMP, Threads) runs the instructions the host runs: bitwise;
//   a device space (CUDA) contracts a*b+c into FMAs (nvcc's default) and has its own libm: within
//   a bound derived from the arithmetic, written beside each function, in units of
//   eps * scale, scale the sum of the magnitudes the rounding acts on.
// A device run prints its worst error against each bound (cmake/gpu-check.sh collects them).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "execution_spaces.hpp"
#include "kernels/force_law.hpp"
#include "kernels/integrators.hpp"
#include "kernels/lattice_law.hpp"

using namespace chainsim;
using chainsim::test::ExecutionSpaces;

namespace {

// out(i, :) = f(in(i, :)) for every row, as a kernel on Space.
template <class F, class In, class Out>
struct Rows {
  F f;
  In in;
  Out out;
  KOKKOS_INLINE_FUNCTION void operator()(int i) const {
    typename In::value_type a[F::inputs];
    typename Out::value_type b[F::outputs];
    for (int j = 0; j < F::inputs; ++j) a[j] = in(i, j);
    f(a, b);
    for (int j = 0; j < F::outputs; ++j) out(i, j) = b[j];
  }
};

template <class Space, class Real, class F>
std::vector<Real> on_space(const F& f, const std::vector<Real>& in) {
  using View = Kokkos::View<Real**, Kokkos::LayoutRight, typename Space::memory_space>;
  const int n = int(in.size() / F::inputs);
  View x("device_math_in", n, F::inputs), y("device_math_out", n, F::outputs);
  auto hx = Kokkos::create_mirror_view(x);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < F::inputs; ++j) hx(i, j) = in[i * F::inputs + j];
  Kokkos::deep_copy(x, hx);
  Kokkos::parallel_for("device_math", Kokkos::RangePolicy<Space>(0, n), Rows<F, View, View>{f, x, y});
  Kokkos::fence();
  auto hy = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), y);
  std::vector<Real> out(std::size_t(n) * F::outputs);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < F::outputs; ++j) out[i * F::outputs + j] = hy(i, j);
  return out;
}

// The host's evaluation: the same functor, called here.
template <class Real, class F>
std::vector<Real> on_host(const F& f, const std::vector<Real>& in) {
  const int n = int(in.size() / F::inputs);
  std::vector<Real> out(std::size_t(n) * F::outputs);
  for (int i = 0; i < n; ++i) f(&in[i * F::inputs], &out[i * F::outputs]);
  return out;
}

// Compares a space's results with the host's: bitwise on a host space, within f.bound (in eps *
// scale, scale from f.scale) on a device space. Returns the worst error in units of eps * scale.
template <class Space, class Real, class F>
double compare(const std::string& what, const F& f, const std::vector<Real>& in) {
  const std::vector<Real> got = on_space<Space>(f, in), want = on_host<Real>(f, in);
  constexpr double eps = std::numeric_limits<Real>::epsilon();
  double worst = 0;
  int differ = 0, beyond = 0;
  for (std::size_t k = 0; k < got.size(); ++k) {
    const std::size_t i = k / F::outputs;
    const double a = got[k], b = want[k];
    if (a == b || (std::isnan(a) && std::isnan(b))) continue;
    ++differ;
    const double scale = f.scale(&in[i * F::inputs], &want[i * F::outputs], int(k % F::outputs));
    const double units = std::abs(a - b) / (eps * scale);
    worst = std::max(worst, std::isfinite(units) ? units : 1e300);
    beyond += !(units <= f.bound);
  }
  INFO(what << " on " << Space::name() << ": " << differ << " of " << got.size() << " differ from the host's, worst "
            << worst << " eps * scale (device bound " << f.bound << ")");
  if (chainsim::test::host_accessible<Space>) {
    CHECK(differ == 0);  // the same instructions as the host's: bitwise
  } else {
    std::printf("device-math: %s on %s: worst %.3g of the bound %.3g (eps * scale), %d of %zu differ\n", what.c_str(),
                Space::name(), worst, double(f.bound), differ, got.size());
    CHECK(beyond == 0);
  }
  return worst;
}

// x = Delta / delta from 1e-12 of the static overlap to 1e4 (a kick of 1e3 on the paper's chain
// overlaps its top contact 3.5e3 times the static one), both signs, through separation (x <= -1).
template <class Real>
std::vector<Real> relative_overlaps() {
  std::vector<Real> x;
  for (double e = -12; e <= 4; e += 0.05)
    for (double s : {1.0, -1.0}) x.push_back(Real(s * std::pow(10.0, e)));
  for (double v : {-1.0, -1.5, -1e3, -0.999999, -0.5, 0.0}) x.push_back(Real(v));
  return x;
}

// excess(x, p) = (1 + x)^p - 1 of a precompressed contact. Hertz, Quadratic, FiveHalves and
// Linear take adds, divisions and sqrt, each correctly rounded on a GPU too; a contraction can
// join a product and a sum in FiveHalves ((2 + x) s + ...) and Quadratic: each changes one
// rounding, eps / 2 of the product, so 2 eps of scale = |x| (2 + |x|) (1 + |s|) covers them.
// General: the device takes expm1(p log1p(x)) (1 ulp each in CUDA's libm), the host
// fast::excess_power (3.5 eps): an error d of p log1p(x) moves the result by d (1 + e), e the
// result, so the bound is 6 eps on scale = |e| + |p log1p(x)| |1 + e|.
template <class Law, class Real>
struct Excess {
  static constexpr int inputs = 1, outputs = 1;
  Real p;
  static constexpr double bound = std::is_same<Law, law::General>::value ? 6.0 : 2.0;
  KOKKOS_INLINE_FUNCTION void operator()(const Real* x, Real* y) const { y[0] = Law::excess(x[0], p); }
  double scale(const Real* x, const Real* y, int) const {
    const double xc = std::max(double(x[0]), -1.0);
    if (std::is_same<Law, law::General>::value)
      return std::abs(double(y[0])) + std::abs(double(p) * std::log1p(xc)) * std::abs(1 + double(y[0]));
    return std::abs(xc) * (2 + std::abs(xc)) * (1 + std::sqrt(1 + xc));
  }
};

// power(o, p) = o^p of a free contact: General's is the host's fast::pow_positive (1.25 ulp,
// tests/kernels/test_fast_math.cpp) and the device's pow (2 ulp, CUDA): 4 eps of |o^p| covers
// both; Hertz's o sqrt(o) and the others correctly rounded operations.
template <class Law, class Real>
struct Power {
  static constexpr int inputs = 1, outputs = 1;
  Real p;
  static constexpr double bound = std::is_same<Law, law::General>::value ? 4.0 : 3.0;
  KOKKOS_INLINE_FUNCTION void operator()(const Real* o, Real* y) const { y[0] = Law::power(o[0], p); }
  double scale(const Real*, const Real* y, int) const { return std::abs(double(y[0])); }
};

// A bond's force at compression d. FPUT d (k1 + d (k3 d - k2)): two contractions, each eps / 2
// of its product: 2 eps of scale = |d| (k1 + |d| (|k3 d| + k2)). Toda k0 expm1(k1 d): 1 ulp (CUDA)
// + 1 ulp (glibc) of expm1, and the products rounded alike: 3 eps of |f|. Morse k0 (1 + e) e:
// e within 2 eps |e|, which moves f by k0 |e| (1 + 2 |e|) 2 eps: 4 eps of scale = k0 |e| (1 + 2 |e|)
// + |f|. Lennard-Jones: as General with p = -6 for u1 (6 eps of |u1| + |6 log1p(-d/s)| |1 + u1|),
// and 1 - d/s contracted (eps / 2 of d/s); 8 eps of scale = the force's terms together.
template <class Bond, class Real>
struct BondForce {
  static constexpr int inputs = 1, outputs = 1;
  Real k[3];
  static constexpr double bound = std::is_same<Bond, bond::LennardJones>::value ? 8.0 : 4.0;
  KOKKOS_INLINE_FUNCTION void operator()(const Real* d, Real* y) const { y[0] = Bond::force(d[0], k); }
  double scale(const Real* dp, const Real* y, int) const {
    const double d = dp[0], f = std::abs(double(y[0]));
    if (std::is_same<Bond, bond::Fput>::value) return std::abs(d) * (k[0] + std::abs(d) * (std::abs(k[2] * d) + k[1]));
    if (std::is_same<Bond, bond::Toda>::value) return f;
    if (std::is_same<Bond, bond::Morse>::value) {
      const double e = std::expm1(double(k[1]) * d);
      return double(k[0]) * std::abs(e) * (1 + 2 * std::abs(e)) + f;
    }
    const double r = d * k[2], u1 = std::expm1(-6 * std::log1p(-r));
    const double terms =
        (std::abs(u1) + 6 * std::abs(std::log1p(-r)) * (1 + u1) + std::abs(r) / (1 - r)) * (1 + 2 * std::abs(u1));
    return double(k[0] * k[2]) / (1 - r) * (1 + u1) * terms + f;
  }
};

template <class Real>
std::vector<Real> range(double from, double to, double step, bool tiny = true) {
  std::vector<Real> d;
  for (double v = from; v <= to + 1e-12; v += step) d.push_back(Real(v));
  if (tiny)
    for (double e = -12; e <= 0; e += 0.5)
      for (double s : {1.0, -1.0}) d.push_back(Real(s * std::pow(10.0, e)));
  return d;
}

// One step of a method on a state r (values) and new acceleration term A: the predicted position
// and velocity, then the corrected state (both corrector forms for Gear, and correct_more). Each
// output is a sum of scaled values: a contraction changes the rounding of one product by eps / 2
// of it, so 3 eps of scale = the sum of the magnitudes of the terms covers six contractions.
template <class Method, bool VelocityDependent, class Real>
struct Step {
  static constexpr int values = Method::values;
  static constexpr int inputs = values + 1, outputs = 2 * values + 2;
  static constexpr double bound = 3.0;
  KOKKOS_INLINE_FUNCTION void operator()(const Real* in, Real* out) const {
    Real r[values], s[values];
    for (int j = 0; j < values; ++j) r[j] = s[j] = in[j];
    out[0] = Method::position_predicted(r);
    out[1] = velocity(r);
    Method::predict(r);
    Method::template correct<VelocityDependent>(r, in[values]);
    Method::predict(s);
    Method::template correct<VelocityDependent>(s, Real(0.5) * in[values]);
    Method::template correct_more<VelocityDependent>(s, Real(0.5) * in[values]);
    for (int j = 0; j < values; ++j) out[2 + j] = r[j], out[2 + values + j] = s[j];
  }
  KOKKOS_INLINE_FUNCTION static Real velocity(const Real* r) {
    if constexpr (Method::velocity_forces) {
      return Method::velocity_predicted(r);
    } else {
      return r[1];
    }
  }
  // The magnitudes every output is made of: the state's and the new term's, weighted by the
  // predictor's largest coefficients (10 for Gear6's binomials), generous against the sums.
  double scale(const Real* in, const Real*, int) const {
    double s = 0;
    for (int j = 0; j <= values; ++j) s += std::abs(double(in[j]));
    return 10 * s;
  }
};

// States of a step: the scaled derivatives of a smooth motion (r_k ~ (omega dt)^k / k!) at
// omega dt from 1e-6 to 0.5 (the stability limit dt = "auto" keeps), signs mixed, and A near
// the predicted r2 (a corrector's difference small) or far from it.
template <class Real>
std::vector<Real> step_states(int values) {
  std::vector<Real> in;
  unsigned seed = 12345;
  auto uniform = [&seed] {
    seed = seed * 1103515245u + 12345u;
    return double((seed >> 8) & 0xFFFF) / 65536.0 - 0.5;
  };
  for (double e = -6; e <= std::log10(0.5); e += 0.25)
    for (int rep = 0; rep < 8; ++rep) {
      const double w = std::pow(10.0, e);
      double term = 1, r2 = 0;
      for (int k = 0; k < values; ++k) {
        const double v = term * (1 + uniform());
        in.push_back(Real(v));
        if (k == 2) r2 = v;
        term *= w / (k + 1) * (uniform() < 0 ? -1 : 1);
      }
      in.push_back(Real(r2 * (1 + (rep < 4 ? 1e-6 : 1.0) * uniform())));
    }
  return in;
}

template <class Space, class Real>
void check_laws(const std::string& precision) {
  const std::vector<Real> x = relative_overlaps<Real>();
  std::vector<Real> o;
  for (double e = -15; e <= 3; e += 0.05) o.push_back(Real(std::pow(10.0, e)));
  o.push_back(Real(0)), o.push_back(Real(-1e-3));
  const std::string at = " (" + precision + ")";
  compare<Space>("linear excess" + at, Excess<law::Linear, Real>{Real(1)}, x);
  compare<Space>("hertz excess" + at, Excess<law::Hertz, Real>{Real(1.5)}, x);
  compare<Space>("quadratic excess" + at, Excess<law::Quadratic, Real>{Real(2)}, x);
  compare<Space>("five-halves excess" + at, Excess<law::FiveHalves, Real>{Real(2.5)}, x);
  compare<Space>("hertz power" + at, Power<law::Hertz, Real>{Real(1.5)}, o);
  compare<Space>("quadratic power" + at, Power<law::Quadratic, Real>{Real(2)}, o);
  compare<Space>("five-halves power" + at, Power<law::FiveHalves, Real>{Real(2.5)}, o);
  // The extremes' exponents: p = 0.5 .. 3 (p = 1.01 nearly linear, 1.37 a general law).
  for (double p : {0.5, 1.01, 1.37, 3.0}) {
    compare<Space>("general excess p = " + std::to_string(p) + at, Excess<law::General, Real>{Real(p)}, x);
    compare<Space>("general power p = " + std::to_string(p) + at, Power<law::General, Real>{Real(p)}, o);
  }
}

template <class Space, class Real>
void check_bonds(const std::string& precision) {
  const std::string at = " (" + precision + ")";
  // Compressions d (k the force's parameters, lattice_law.hpp): FPUT over |d| <= 10; Toda's b d
  // from -40 (stretched to f = -a) to its core at 20; Morse's alpha d from -40 (dissociated) to
  // 5 (the core, e^10); Lennard-Jones from x = 6 s (dissociated) to x = s / 2 (the core, u = 64).
  compare<Space>("fput force" + at, BondForce<bond::Fput, Real>{{Real(1.0), Real(0.5), Real(0.3)}},
                 range<Real>(-10, 10, 0.01));
  compare<Space>("toda force" + at, BondForce<bond::Toda, Real>{{Real(1.3), Real(0.7), Real(0)}},
                 range<Real>(-40 / 0.7, 20 / 0.7, 0.01));
  compare<Space>("morse force" + at, BondForce<bond::Morse, Real>{{Real(2 * 2.0 * 1.5), Real(1.5), Real(0)}},
                 range<Real>(-40 / 1.5, 5 / 1.5, 0.005));
  const double s = 1.2;
  compare<Space>("lennard-jones force" + at,
                 BondForce<bond::LennardJones, Real>{{Real(12 * 0.8), Real(s), Real(1 / s)}},
                 range<Real>(-5 * s, 0.5 * s, 0.001));
}

template <class Space, class Real>
void check_steps(const std::string& precision) {
  const std::string at = " (" + precision + ")";
  compare<Space>("gear4 step" + at, Step<method::Gear4, false, Real>{}, step_states<Real>(4));
  compare<Space>("gear4 step, velocity forces" + at, Step<method::Gear4, true, Real>{}, step_states<Real>(4));
  compare<Space>("gear6 step" + at, Step<method::Gear6, false, Real>{}, step_states<Real>(6));
  compare<Space>("gear6 step, velocity forces" + at, Step<method::Gear6, true, Real>{}, step_states<Real>(6));
  compare<Space>("verlet step" + at, Step<method::Verlet, false, Real>{}, step_states<Real>(3));
}

}  // namespace

TEMPLATE_LIST_TEST_CASE("each force law agrees with the host's in a kernel on every space, over a scene's range",
                        "[device_math][laws]", ExecutionSpaces) {
  check_laws<TestType, double>("double");
  check_laws<TestType, float>("float");
}

TEMPLATE_LIST_TEST_CASE("each lattice bond agrees with the host's in a kernel on every space, core to dissociation",
                        "[device_math][bonds]", ExecutionSpaces) {
  check_bonds<TestType, double>("double");
  check_bonds<TestType, float>("float");
}

TEMPLATE_LIST_TEST_CASE("each integrator step agrees with the host's in a kernel on every space",
                        "[device_math][steps]", ExecutionSpaces) {
  check_steps<TestType, double>("double");
  check_steps<TestType, float>("float");
}

// The device's arithmetic, imitated here, must hold the bounds above, or the first GPU would
// fail on the bound and not on a bug: the general law in the device's form (libm's expm1 and
// log1p) against the host's (fast::excess_power), and a step with every product contracted.
TEST_CASE("the device bounds hold for the device's forms evaluated on the host", "[device_math][bounds]") {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  for (double p : {0.5, 1.01, 1.37, 3.0}) {
    const Excess<law::General, double> f{p};
    double worst = 0;
    for (double x : relative_overlaps<double>()) {
      const double host = law::General::excess(x, p), device = std::expm1(p * std::log1p(std::max(x, -1.0)));
      if (host != device) worst = std::max(worst, std::abs(host - device) / (eps * f.scale(&x, &host, 0)));
    }
    INFO("p = " << p << ": worst " << worst << " eps * scale");
    CHECK(worst <= f.bound);
    CHECK(worst > 0);  // the two forms do differ: the bound is not vacuous
  }
  // Gear6's position update with its products contracted (std::fma), against the host's order.
  const Step<method::Gear6, false, double> step{};
  const std::vector<double> in = step_states<double>(6);
  double worst = 0;
  for (std::size_t i = 0; i < in.size(); i += 7) {
    const double* r = &in[i];
    const double host = r[0] + r[1] + r[2] + r[3] + r[4] + r[5];
    const double v_host = r[1] + 2 * r[2] + 3 * r[3] + 4 * r[4] + 5 * r[5];
    const double v_fma = std::fma(5.0, r[5], std::fma(4.0, r[4], std::fma(3.0, r[3], std::fma(2.0, r[2], r[1]))));
    double out[14];
    step(r, out);
    worst = std::max({worst, std::abs(out[0] - host) / (eps * step.scale(r, out, 0)),
                      std::abs(v_fma - v_host) / (eps * step.scale(r, out, 1))});
  }
  INFO("gear6 predicted velocity, contracted: worst " << worst << " eps * scale");
  CHECK(worst <= step.bound);
}
