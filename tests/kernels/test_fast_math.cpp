// The host's vectorisable elementary functions (kernels/fast_math.hpp) and the bonds built on
// them, in ulps of the exact value (long double) over the whole range a scene can reach, beside
// the C library's own error on the same points: the bound is the measured worst, rounded up.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "kernels/contacts.hpp"
#include "kernels/fast_math.hpp"
#include "kernels/laws/general.hpp"
#include "kernels/lattice_law.hpp"

using namespace chainsim;

namespace {

// |got - exact| in units of the last place of exact in Real (subnormals: of the smallest).
template <class Real>
double ulps(Real got, long double exact) {
  const long double magnitude = std::fabs(exact);
  const long double ulp = magnitude < std::numeric_limits<Real>::min()
                              ? std::numeric_limits<Real>::denorm_min()
                              : std::ldexp(1.0L, std::ilogb(magnitude) - std::numeric_limits<Real>::digits + 1);
  return double(std::fabs((long double)got - exact) / ulp);
}

struct Worst {
  double ulps = 0, at = 0;
  void see(double u, double x) {
    if (!(u <= ulps)) ulps = u, at = x;  // NaN counts as worst
  }
};

// Points over [from, to] in steps, and the tiny magnitudes of both signs.
template <class Real, class F>
void sweep(double from, double to, double step, double tiny_from, const F& f) {
  for (double y = from; y <= to; y += step) f(Real(y));
  for (double e = tiny_from; e < 0; e += 0.01)
    for (double s : {1.0, -1.0}) f(Real(s * std::pow(10.0, e)));
}

}  // namespace

TEST_CASE("fast expm1: within 2 ulp over its range, -1 below it, inf above, NaN kept", "[kernels][fast_math]") {
  Worst fast_d, libm_d, fast_f, libm_f;
  // e^y from the smallest normal number to below the largest (double, float), and tiny |y|.
  sweep<double>(-708, 709.4, 7e-4, -300, [&](double y) {
    const long double exact = std::expm1((long double)y);
    fast_d.see(ulps(fast::expm1(y), exact), y), libm_d.see(ulps(std::expm1(y), exact), y);
  });
  sweep<float>(-87, 88.3, 1e-4, -37, [&](float y) {
    const long double exact = std::expm1((long double)y);
    fast_f.see(ulps(fast::expm1(y), exact), y), libm_f.see(ulps(std::expm1(y), exact), y);
  });
  INFO("double: fast " << fast_d.ulps << " ulp at " << fast_d.at << ", libm " << libm_d.ulps);
  INFO("float: fast " << fast_f.ulps << " ulp at " << fast_f.at << ", libm " << libm_f.ulps);
  CHECK(fast_d.ulps < 2.0);  // measured 1.62 (glibc 0.78)
  CHECK(fast_f.ulps < 2.0);  // measured 1.49 (glibc 0.77)
  // At rest (a bond at zero compression) exactly zero, and exactly -1 / +inf beyond the range.
  CHECK(fast::expm1(0.0) == 0.0);
  CHECK(fast::expm1(0.0f) == 0.0f);
  for (double y : {-745.2, -800.0, -1e5, -1e300, -std::numeric_limits<double>::infinity()})
    CHECK(fast::expm1(y) == -1.0);
  for (double y : {709.8, 800.0, 1e300, std::numeric_limits<double>::infinity()}) CHECK(std::isinf(fast::expm1(y)));
  for (float y : {-104.0f, -1e30f}) CHECK(fast::expm1(y) == -1.0f);
  for (float y : {88.8f, 1e30f}) CHECK(std::isinf(fast::expm1(y)));
  CHECK(std::isnan(fast::expm1(std::numeric_limits<double>::quiet_NaN())));
  CHECK(std::isnan(fast::expm1(std::numeric_limits<float>::quiet_NaN())));
}

TEST_CASE("fast log1p: within 2.5 ulp from -1 to the largest finite number", "[kernels][fast_math]") {
  Worst d, f;
  for (double e = -300; e < 308; e += 1e-3)
    for (double s : {1.0, -1.0}) {
      const double x = s * std::pow(10.0, e);
      if (x > -1) d.see(ulps(fast::log1p(x), std::log1p((long double)x)), x);
    }
  for (double e = -37; e < 38; e += 1e-4)
    for (double s : {1.0, -1.0}) {
      const float x = float(s * std::pow(10.0, e));
      if (x > -1) f.see(ulps(fast::log1p(x), std::log1p((long double)x)), x);
    }
  INFO("double " << d.ulps << " ulp at " << d.at << ", float " << f.ulps << " ulp at " << f.at);
  CHECK(d.ulps < 2.5);  // measured 2.17
  CHECK(f.ulps < 2.5);  // measured 2.28
  CHECK(fast::log1p(0.0) == 0.0);
}

// o^p of a free general-law contact over every overlap a scene reaches (1e-300 .. 1e3, log-spaced;
// float: from its smallest subnormal), for exponents across (0, 20]; results that underflow count
// in units of the smallest subnormal, those beyond the largest finite number must be +inf.
TEST_CASE("fast pow: within 1.25 ulp over overlaps 1e-300 .. 1e3 and p 0.5 .. 20, 0 at and below 0",
          "[kernels][fast_math]") {
  Worst all_d, all_f;
  for (double p : {0.5, 1.0, 1.37, 1.5, 2.5, 7.0, 20.0}) {
    Worst d, libm_d, f, libm_f;
    int not_inf = 0;
    for (double e = -300; e <= 3; e += 2e-3) {
      const double o = std::pow(10.0, e);
      const long double exact = std::pow((long double)o, (long double)p);
      d.see(ulps(fast::pow_positive(o, p), exact), o), libm_d.see(ulps(std::pow(o, p), exact), o);
    }
    const float pf = float(p);
    for (double e = -45.9; e <= 3; e += 5e-4) {
      const float o = float(std::pow(10.0, e));
      if (!(o > 0)) continue;
      const long double exact = std::pow((long double)o, (long double)pf);
      if (exact > std::numeric_limits<float>::max()) {
        not_inf += !std::isinf(fast::pow_positive(o, pf));
        continue;
      }
      f.see(ulps(fast::pow_positive(o, pf), exact), o), libm_f.see(ulps(std::pow(o, pf), exact), o);
    }
    INFO("p = " << p << ": double " << d.ulps << " ulp at " << d.at << " (glibc " << libm_d.ulps << "), float "
                << f.ulps << " ulp at " << f.at << " (glibc " << libm_f.ulps << ")");
    CHECK(not_inf == 0);
    CHECK(d.ulps < 1.25);
    CHECK(f.ulps < 1.25);
    all_d.see(d.ulps, p), all_f.see(f.ulps, p);
  }
  // Measured on this grid 1.04 (double, worst at p = 20; 0.94-0.96 for p <= 7, 0 at p = 1) and
  // 0.96 (float), glibc 0.51 and 0.50; on a 20x finer one 1.08 and 1.12 (both at p = 20).
  WARN("fast pow: double " << all_d.ulps << " ulp (p = " << all_d.at << "), float " << all_f.ulps
                           << " ulp (p = " << all_f.at << ")");
  // No contact, exactly no force; subnormal overlaps as accurate as the rest; +inf and NaN kept.
  constexpr double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  constexpr double tiny = std::numeric_limits<double>::denorm_min();
  constexpr float inf_f = std::numeric_limits<float>::infinity(), tiny_f = std::numeric_limits<float>::denorm_min();
  for (double p : {0.01, 0.5, 1.37, 20.0}) {
    for (double o : {0.0, -0.0, -1e-300, -2.0, -inf, -nan}) CHECK(fast::to_bits(fast::pow_positive(o, p)) == 0);
    for (float o : {0.0f, -0.0f, -1e-30f, -2.0f, -inf_f}) CHECK(fast::pow_positive(o, float(p)) == 0.0f);
    CHECK(fast::pow_positive(1.0, p) == 1.0);
    CHECK(fast::pow_positive(1.0f, float(p)) == 1.0f);
    CHECK(std::isinf(fast::pow_positive(inf, p)));
    CHECK(std::isinf(fast::pow_positive(inf_f, float(p))));
    CHECK(std::isnan(fast::pow_positive(nan, p)));
    CHECK(std::isnan(fast::pow_positive(std::numeric_limits<float>::quiet_NaN(), float(p))));
    for (double o : {tiny, 3 * tiny, 1e-310, 2.2e-308}) {
      const long double exact = std::pow((long double)o, (long double)p);
      CHECK(ulps(fast::pow_positive(o, p), exact) < 1.25);
    }
    for (float o : {tiny_f, 3 * tiny_f, 1e-40f, 1.1e-38f}) {
      const long double exact = std::pow((long double)o, (long double)float(p));
      CHECK(ulps(fast::pow_positive(o, float(p)), exact) < 1.25);
    }
  }
  CHECK(fast::pow_positive(1e-300, 20.0) == 0.0);  // below the smallest subnormal
  CHECK(std::isinf(fast::pow_positive(1e300, 20.0)));
  CHECK(std::isinf(fast::pow_positive(1e30f, 2.0f)));
}

// A free general-law chain's contact forces on the host (the families general_free, its per-grain
// masses and its losses) against coef * libm's pow: the forces are within 1.25 + 0.51 ulp of the
// same exact power, times coef rounded alike, so they differ by at most 2.8 ulp of the force.
TEST_CASE("free general-law contacts: the host's forces agree with libm's pow", "[kernels][fast_math]") {
  auto check = [](auto real, auto contact) {
    using Real = decltype(real);
    using Contact = decltype(contact);
    const Real* none = nullptr;  // no bond parameters
    Worst w;
    for (double p : {0.5, 1.37, 3.0, 7.0, 20.0})
      for (double coef : {1.0, 3.7e-3, 2.9e5})
        for (double e = -300; e <= 3; e += 0.01) {
          const Real o = Real(std::pow(10.0, e)), c = Real(coef), pr = Real(p);
          const Real power_libm = std::pow(o, pr), libm = c * power_libm;  // both normal numbers
          if (!(power_libm > std::numeric_limits<Real>::min() && libm > std::numeric_limits<Real>::min()) ||
              std::isinf(libm))
            continue;
          Real power = 0;
          const Real got = Contact::force(o, c, pr, none);
          w.see(ulps(got, (long double)libm), o);
          if constexpr (Contact::lossy) {  // at rest: the elastic force alone, no dissipation
            CHECK(Contact::lossy_force(o, Real(0), c, Real(1), pr, Real(0.1), Real(0.2), Real(1e3), power, none) ==
                  got);
            CHECK(power == 0);
          }
        }
    CHECK(Contact::force(Real(-1e-3), Real(1), Real(1.37), none) == 0);
    CHECK(Contact::force(Real(0), Real(1), Real(1.37), none) == 0);
    return w;
  };
  constexpr int free = family_index("general_free"), grains = family_index("general_grains_free"),
                lossy = family_index("general_lossy_free");
  const Worst d = check(0.0, Family<free>::Contact{}), f = check(0.0f, Family<free>::Contact{});
  const Worst d_lossy = check(0.0, Family<lossy>::Contact{}), f_lossy = check(0.0f, Family<lossy>::Contact{});
  static_assert(std::is_same<Family<free>::Contact, Family<grains>::Contact>::value, "");
  INFO("double " << d.ulps << " ulp at " << d.at << " (lossy " << d_lossy.ulps << "), float " << f.ulps << " ulp at "
                 << f.at << " (lossy " << f_lossy.ulps << ")");
  CHECK(d.ulps <= 2.0);  // measured 2 (whole ulps: the difference of two numbers of one binade)
  CHECK(f.ulps <= 2.0);  // measured 2
  CHECK(d_lossy.ulps == d.ulps);
  CHECK(f_lossy.ulps == f.ulps);
}

// The bonds on the host: Toda a expm1(b d) and Morse k (1 + e) e take fast::expm1; Lennard-Jones
// takes no exp or log at all (u - 1 as a polynomial in s/x - 1). Each against the exact force of
// the same arguments, in eps times the force's own sensitivity to one rounding of them (the
// rounding of b d costs |b d| eps whoever computes e^(b d); 1 + e near -1 cancels, as libm's did).
TEST_CASE("lattice bonds on the host: Toda, Morse and Lennard-Jones forces against the exact", "[kernels][fast_math]") {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  constexpr double eps_f = std::numeric_limits<float>::epsilon();
  auto toda = [](double a, double b, double d, double e) {
    const long double exact = (long double)a * std::expm1((long double)b * d);
    return double(std::fabs(exact) * (1 + std::fabs(b * d)) * e);
  };
  auto toda_error = [](long double got, double a, double b, double d) {
    return double(std::fabs(got - (long double)a * std::expm1((long double)b * d)));
  };
  const double kt[3] = {3.0, 10.0, 0}, km[3] = {2.0, 5.0, 0}, klj[3] = {18.0, 1.04, 1 / 1.04};
  const float kt_f[3] = {3.0f, 10.0f, 0}, klj_f[3] = {18.0f, 1.04f, float(1 / 1.04)};
  Worst t, t_f, m, lj, lj_f;
  // Compressions that keep b d within e^y's range (a stretch without limit: the force tends to -a).
  sweep<double>(-70, 70, 1e-4, -14, [&](double d) {
    t.see(toda_error(bond::Toda::force(d, kt), kt[0], kt[1], d) / toda(kt[0], kt[1], d, eps), d);
    const long double e = std::expm1((long double)km[1] * d), exact = km[0] * (1 + e) * e;
    const double scale = km[0] * double(std::fabs(e) * (1 + 2 * std::fabs(e))) * (1 + std::fabs(km[1] * d));
    m.see(double(std::fabs(bond::Morse::force(d, km) - exact)) / (eps * scale), d);
  });
  sweep<float>(-8, 8, 1e-4, -7, [&](float d) {
    t_f.see(toda_error(bond::Toda::force(d, kt_f), kt_f[0], kt_f[1], d) / toda(kt_f[0], kt_f[1], d, eps_f), d);
  });
  // Lennard-Jones from a stretch of 20 spacings to 0.95 of the way to contact: f = k0 k2 y u (u - 1),
  // y = 1 / (1 - q), q = d / s, u = y^6; a rounding of q moves f by about 7 q y relative.
  auto lennard_jones = [](const auto* k, double d, double e) {
    const long double q = (long double)d * k[2], y = 1 / (1 - q), u1 = std::expm1(-6 * std::log1p(-q));
    const long double exact = (long double)k[0] * k[2] * y * std::pow(y, 6) * u1;  // not 1 + u1: it cancels
    return std::pair<long double, double>(exact, double(std::fabs(exact) * (1 + 8 * std::fabs(q) * y)) * e);
  };
  sweep<double>(-20.8, 0.988, 1e-5, -14, [&](double d) {
    const auto [exact, unit] = lennard_jones(klj, d, eps);
    lj.see(double(std::fabs(bond::LennardJones::force(d, klj) - exact)) / unit, d);
  });
  sweep<float>(-20.8, 0.988, 1e-5, -7, [&](float d) {
    const auto [exact, unit] = lennard_jones(klj_f, d, eps_f);
    lj_f.see(double(std::fabs(bond::LennardJones::force(d, klj_f) - exact)) / unit, d);
  });
  INFO("toda " << t.ulps << " at " << t.at << " (float " << t_f.ulps << "), morse " << m.ulps << " at " << m.at
               << ", lennard-jones " << lj.ulps << " at " << lj.at << " (float " << lj_f.ulps << ")");
  CHECK(t.ulps < 2.0);      // measured 1.28
  CHECK(t_f.ulps < 2.0);    // 1.23
  CHECK(m.ulps < 2.5);      // 1.69
  CHECK(lj.ulps < 10.0);    // 7.3 (the polynomial's terms cancel where the stretch is large)
  CHECK(lj_f.ulps < 10.0);  // 7.8
  // At rest every bond's force is exactly zero (undisturbed grains stay at bitwise rest).
  CHECK(bond::Toda::force(0.0, kt) == 0.0);
  CHECK(bond::Morse::force(0.0, km) == 0.0);
  CHECK(bond::LennardJones::force(0.0, klj) == 0.0);
}
