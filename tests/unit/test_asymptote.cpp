// The asymptotic exponent: k(n) = k_inf + c n^(-w) recovered from synthetic local exponents, and
// refused for series that show no limit.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "analysis/asymptote.hpp"

using namespace chainsim;

namespace {

// Octave middles 20 * 2^(j + 1/2), j = 0..octaves-1, with k(n) from `law` plus Gaussian noise.
template <class Law>
void synthetic(int octaves, double sigma, Law law, std::vector<double>& n, std::vector<double>& k,
               std::vector<double>& e, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (int j = 0; j < octaves; ++j) {
    n.push_back(20 * std::pow(2.0, j + 0.5));
    k.push_back(law(n.back()) + noise(rng));
    e.push_back(sigma);
  }
}

}  // namespace

TEST_CASE("fit_asymptote recovers k_inf c and w from synthetic local exponents", "[analysis][asymptote]") {
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) {
    std::vector<double> n, k, e;
    synthetic(13, 2e-4, [](double x) { return -0.25 + 0.3 * std::pow(x, -0.5); }, n, k, e, seed);
    const AsymptoticFit f = fit_asymptote(n, k, e);
    INFO(f.verdict);
    REQUIRE(f.accepted);
    CHECK(std::abs(f.k_inf + 0.25) < 4 * f.k_inf_error);
    CHECK(f.k_inf_error < 2e-3);
    CHECK(std::abs(f.w - 0.5) < 4 * f.w_error);
    CHECK(f.chi2_dof < 3);
    // |c| n^-w = 0.002 at n = (0.3 / 0.002)^2 = 22500.
    CHECK(f.settle_depth == Approx(22500).epsilon(0.3));
  }
}

TEST_CASE("fit_asymptote refuses a series that keeps drifting linearly in log n", "[analysis][asymptote]") {
  std::vector<double> n, k, e;
  synthetic(13, 2e-4, [](double x) { return -0.2 - 0.01 * std::log(x); }, n, k, e);
  const AsymptoticFit f = fit_asymptote(n, k, e);
  INFO(f.verdict);
  CHECK_FALSE(f.accepted);
  CHECK(f.verdict.rfind("no limit", 0) == 0);
}

TEST_CASE("fit_asymptote needs five local exponents", "[analysis][asymptote]") {
  std::vector<double> n, k, e;
  synthetic(4, 1e-4, [](double x) { return -0.25 + 0.3 / std::sqrt(x); }, n, k, e);
  const AsymptoticFit f = fit_asymptote(n, k, e);
  CHECK_FALSE(f.accepted);
  CHECK(f.points == 4);
}
