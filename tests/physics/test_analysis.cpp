// The analysis against the paper: the -1/4 law of weak kicks, the weaker damping of strong ones,
// the measured regimes and crossover depth, the horizontal solitary wave, the fitter, and the
// stability of the leading-peak rule. Each simulation is the paper's chain (Hertz, b = 5657, unit
// mass and gravity, gear4, dt = 5e-4) or a shorter one, and runs in about a second.
#include <hdf5.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "analysis/analysis.hpp"
#include "io/hdf5_file.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::relative_difference;
using chainsim::test::scene_from;

namespace {

Analysis analyze_paper(const std::vector<std::string>& sets) {
  return analyze(run_scene(scene_from(chainsim::test::paper_chain, sets)));
}

}  // namespace

TEST_CASE("weak kicks, Hertz: the leading peak decays as n^(-1/4), the same for v_i = 1e-3, 1e-2, 1e-1",
          "[analysis][paper]") {
  const Analysis a = analyze_paper({"kick.v_i=[1e-3, 1e-2, 1e-1]"});
  REQUIRE(a.members.size() == 3);
  double lo = 1, hi = -1;
  for (const auto& m : a.members) {
    INFO("v_i = " << m.v_i << ": exponent " << m.peak.exponent << " +- " << m.peak.exponent_error << " over ["
                  << m.n_min << ", " << m.n_max << "], r2 " << m.peak.r2);
    CHECK(m.n_min == 20);
    CHECK(m.n_max == 1500);
    // docs/results.md: -0.2469, -0.2475, -0.2513, at most 0.0031 from -1/4; the margin is 2.6x that.
    CHECK(std::abs(m.peak.exponent - (-0.25)) <= 0.008);
    CHECK(m.peak.r2 > 0.999);
    // No pulse observer in this run: the regime cannot be measured, and says so.
    CHECK(m.regime == "unknown (run with observe.pulse = true)");
    lo = std::min(lo, m.peak.exponent);
    hi = std::max(hi, m.peak.exponent);
  }
  INFO("spread of the three exponents " << hi - lo);  // measured 0.0044
  CHECK(hi - lo <= 0.01);
}

TEST_CASE("strong kicks: |exponent| falls strictly as v_i grows (2, 4, 6, 10), each below the weak-kick value",
          "[analysis][paper]") {
  const Analysis a = analyze_paper({"kick.v_i=[1e-3, 2.0, 4.0, 6.0, 10.0]"});
  REQUIRE(a.members.size() == 5);
  const double weak = std::abs(a.members[0].peak.exponent);
  REQUIRE(std::abs(weak - 0.25) < 0.008);  // as in the weak-kick case above
  for (std::size_t i = 1; i < a.members.size(); ++i) {
    const double k = std::abs(a.members[i].peak.exponent);
    INFO("v_i = " << a.members[i].v_i << ": |exponent| " << k << ", weak " << weak << ", previous "
                  << std::abs(a.members[i - 1].peak.exponent));
    CHECK(k < weak);
    if (i > 1) CHECK(k < std::abs(a.members[i - 1].peak.exponent));
  }
  // The damping is weaker near the top and drifts towards -1/4 with depth (local exponents).
  const auto& strongest = a.members.back().local;
  REQUIRE(strongest.size() >= 4);
  CHECK(strongest.front().exponent > strongest.back().exponent);
}

TEST_CASE("regimes: Delta/delta puts v_i <= 0.1 oscillatory and v_i >= 4 quasisolitary, n_c grows with v_i",
          "[analysis][paper][regime]") {
  const Analysis a =
      analyze_paper({"kick.v_i=[0.001, 0.01, 0.1, 0.5, 1.0, 2.0, 4.0, 6.0, 10.0]", "observe.pulse=true"});
  REQUIRE(a.members.size() == 9);
  double previous = 0;
  int finite = 0;
  for (const auto& m : a.members) {
    INFO("v_i = " << m.v_i << ": regime " << m.regime << ", top ratio " << m.top_ratio << " in [" << m.top_ratio_min
                  << ", " << m.top_ratio_max << "], n_c " << m.crossover_depth << " " << m.crossover_note);
    if (m.v_i <= 0.1) CHECK(m.regime == "oscillatory");
    if (m.v_i >= 4) CHECK(m.regime == "quasisolitary");
    if (m.v_i >= 0.5) CHECK(std::isfinite(m.crossover_depth));
    if (std::isfinite(m.crossover_depth)) {
      CHECK(m.crossover_depth > previous);
      previous = m.crossover_depth;
      ++finite;
    }
  }
  CHECK(finite >= 6);
  // Across kicks n_c ~ v_i^B: between the linear-regime estimate 12/13 and the solitary-wave
  // estimate 2p/(p + 1) = 1.2 (measured 1.15).
  REQUIRE(a.crossover.size() == 1);
  const auto& fit = a.crossover.front().fit;
  INFO("n_c = " << fit.prefactor << " v_i^" << fit.exponent << " +- " << fit.exponent_error);
  CHECK(fit.exponent > 12.0 / 13.0);
  CHECK(fit.exponent < 1.2);
}

TEST_CASE("pulse length c psi / v_peak equals the leading lobe's width in the snapshots within 3%",
          "[analysis][properties]") {
  const Analysis a = analyze_paper({"kick.v_i=[0.01, 6.0]", "observe.pulse=true", "observe.snapshots=[5.0, 15.0]"});
  for (const auto& m : a.members) {
    REQUIRE(m.width_checks.size() == 2);
    for (const auto& w : m.width_checks) {
      INFO("v_i = " << m.v_i << ", t = " << w.time << ", grain " << w.grain << ": snapshot " << w.snapshot_width
                    << ", profile " << w.profile_width);
      CHECK(relative_difference(w.snapshot_width, w.profile_width) < 0.03);
    }
    // The front speeds up with depth as the contacts stiffen: c ~ n^(1/6) in the linear limit.
    CHECK(m.speed.fit.exponent > 0.1);
    if (m.v_i < 0.1) CHECK(std::abs(m.speed.fit.exponent - 1.0 / 6.0) < 0.01);
  }
}

TEST_CASE(
    "horizontal Hertz chain, dt = 5e-4: speed ratio of v_i = 10 and 0.1 is 100^(1/5), the peak holds over 1000 grains",
    "[analysis][horizontal]") {
  const Scene scene = scene_from(R"(
    [chain]
    grains = 1150
    p = 1.5
    gravity = 0.0
    [kick]
    v_i = [0.1, 10.0]
    [integrator]
    dt = 5e-4
    [run]
    t_end = 47.0
    [observe]
    pulse = true
    snapshots = [15.0])");
  const RunResults r = run_scene(scene);
  const Analysis a = analyze(r);
  REQUIRE(a.members.size() == 2);
  for (std::size_t m = 0; m < 2; ++m) {
    const auto& s = a.members[m].solitary;
    CHECK(a.members[m].horizontal);
    CHECK(a.members[m].regime == "horizontal (no gravity)");
    // The leading peak keeps its value from grain 100 to grain 1100.
    const double ref = r.peak_value(m, 100 - 1);
    REQUIRE(std::isfinite(r.peak_value(m, 1100 - 1)));
    double worst = 0;
    for (int n = 100; n <= 1100; ++n) worst = std::max(worst, std::abs(r.peak_value(m, n - 1) / ref - 1));
    INFO("v_i = " << r.members.v_i[m] << ": peak " << ref << ", largest relative change over 1000 grains " << worst
                  << ", speed " << s.speed << ", width " << s.width);
    // Measured 2.5e-7 (v_i = 0.1) and 2.5e-5 (v_i = 10), the analysis' variation 2.4e-6 and
    // 2.9e-5; docs/results.md: "less than 3e-5". The margin is 2.6x the largest.
    CHECK(worst < 7.5e-5);
    CHECK(s.peak_variation < 7.5e-5);
  }
  const double ratio = a.members[1].solitary.speed / a.members[0].solitary.speed;
  INFO("speed ratio " << ratio << " against 100^(1/5) = " << std::pow(100.0, 0.2));
  CHECK(std::abs(ratio / std::pow(100.0, 0.2) - 1) < 5e-6);  // measured 1.8e-6 (docs/results.md: 2.5119)
  // The shape does not depend on the amplitude (the exact scaling of the free Hertz chain).
  CHECK(relative_difference(a.members[0].solitary.width, a.members[1].solitary.width) < 1e-5);  // measured 4.2e-6
  REQUIRE(a.solitary.size() == 1);
  CHECK(std::abs(a.solitary.front().fit.exponent - 0.2) < 7.5e-8);  // measured 2.5e-8 (docs/results.md: B = 0.20000)
}

TEST_CASE("the fitter recovers k of a n^k with log-normal noise within its stated error", "[analysis][fit]") {
  const double k = -0.25, amplitude = 0.3, sigma = 0.05;
  std::vector<double> n;
  for (int i = 20; i <= 1500; ++i) n.push_back(i);

  // Exact data: exact exponent, r2 = 1; NaN and non-positive values are skipped.
  std::vector<double> y;
  for (double x : n) y.push_back(amplitude * std::pow(x, k));
  y[3] = NAN;
  y[7] = -1;
  const PowerLawFit exact = fit_power_law(n, y);
  CHECK(exact.points == int(n.size()) - 2);
  CHECK(std::abs(exact.exponent - k) < 1e-12);
  CHECK(std::abs(exact.prefactor / amplitude - 1) < 1e-10);
  CHECK(exact.r2 == Approx(1.0));

  std::mt19937_64 rng(20240611);
  std::normal_distribution<double> noise(0.0, sigma);
  const int draws = 400;
  int within_one = 0, within_three = 0;
  double mean_error = 0, mean = 0, square = 0;
  for (int d = 0; d < draws; ++d) {
    for (std::size_t i = 0; i < n.size(); ++i) y[i] = amplitude * std::pow(n[i], k) * std::exp(noise(rng));
    const PowerLawFit f = fit_power_law(n, y);
    REQUIRE(f.ok());
    within_one += std::abs(f.exponent - k) <= f.exponent_error;
    within_three += std::abs(f.exponent - k) <= 3 * f.exponent_error;
    mean_error += f.exponent_error / draws;
    mean += f.exponent / draws;
    square += f.exponent * f.exponent / draws;
  }
  const double spread = std::sqrt(square - mean * mean);
  INFO("within 1 sigma: " << within_one << "/" << draws << ", within 3: " << within_three << ", stated error "
                          << mean_error << ", actual scatter " << spread);
  CHECK(within_one > 0.60 * draws);  // 68% expected
  CHECK(within_one < 0.76 * draws);
  CHECK(within_three >= draws - 4);
  CHECK(std::abs(mean_error / spread - 1) < 0.12);
  CHECK(std::abs(mean - k) < 3 * spread / std::sqrt(double(draws)));
}

TEST_CASE("the leading-peak rule is stable: a 10x change of the threshold moves the weak-kick exponent < 0.002",
          "[analysis][threshold]") {
  const std::vector<std::string> weak{"kick.v_i=[1e-3, 1e-2, 1e-1]"};
  auto with = [&](const char* threshold) {
    auto sets = weak;
    sets.push_back(std::string("observe.peak_threshold=") + threshold);
    return analyze_paper(sets);
  };
  const Analysis base = with("1e-3"), high = with("1e-2"), low = with("1e-4");
  for (std::size_t m = 0; m < base.members.size(); ++m) {
    const double k = base.members[m].peak.exponent;
    INFO("v_i = " << base.members[m].v_i << ": " << k << " (1e-3), " << high.members[m].peak.exponent << " (1e-2), "
                  << low.members[m].peak.exponent << " (1e-4)");
    CHECK(std::abs(high.members[m].peak.exponent - k) < 0.002);
    CHECK(std::abs(low.members[m].peak.exponent - k) < 0.002);
  }
}

TEST_CASE("windows: the default adapts to short runs, --window is parsed strictly", "[analysis][window]") {
  CHECK(parse_window("50:1500").n_min == 50);
  CHECK(parse_window("50:1500").n_max == 1500);
  CHECK(parse_window("50:1500").window_set);
  for (const char* bad : {"50", "50:", ":1500", "a:b", "0:100", "100:50", "10:11", "5:20x", "-3:40"}) {
    INFO(bad);
    CHECK_THROWS_AS(parse_window(bad), std::invalid_argument);
  }
  // 120 grains: the window stops at 95% of the chain; 30 grains: n_min drops to n_max / 4.
  const Analysis a = analyze_paper({"chain.grains=[30, 120]", "kick.v_i=1e-2", "run.t_end=5.0"});
  REQUIRE(a.members.size() == 2);
  CHECK(a.members[0].n_max == 28);
  CHECK(a.members[0].n_min == 7);
  CHECK(a.members[1].n_min == 20);
  CHECK(a.members[1].n_max == 114);
  CHECK(a.members[1].peak.ok());
}

TEST_CASE("analyze writes /analysis into the file, replaces it, and the CLI maps bad input to exit 2",
          "[analysis][hdf5][cli]") {
  namespace fs = std::filesystem;
  std::string tmpl = (fs::temp_directory_path() / "chainsim-analysis-XXXXXX").string();
  REQUIRE(mkdtemp(tmpl.data()) != nullptr);
  const fs::path dir = tmpl;
  const std::string file = (dir / "run.h5").string();
  const RunResults r = run_scene(scene_from(chainsim::test::paper_chain, {"kick.v_i=[0.01, 4.0]", "chain.grains=400",
                                                                          "run.t_end=6.0", "observe.pulse=true"}));
  write_results(r, file);
  const Analysis a = analyze(r);
  write_analysis(a, file);
  write_analysis(analyze(r, parse_window("30:300")), file);  // replaces the first
  // Replacing /analysis reuses its space: the file does not grow with every analyze (it grew
  // by the JSON, ~40 KB for paper-fig2, each time while strings were variable-length).
  const auto settled_size = fs::file_size(file);
  for (int k = 0; k < 3; ++k) write_analysis(analyze(r, parse_window("30:300")), file);
  CHECK(fs::file_size(file) <= settled_size + 2048);

  const RunResults back = read_results(file);  // the file stays a chainsim file
  CHECK(back.member_count() == 2);
  {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const hid_t d = H5Dopen2(f, "/analysis/window", H5P_DEFAULT);
    REQUIRE(d >= 0);
    double window[4] = {0, 0, 0, 0};
    REQUIRE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, window) >= 0);
    CHECK(window[0] == 30);
    CHECK(window[1] == 300);
    const hid_t e = H5Dopen2(f, "/analysis/exponent", H5P_DEFAULT);
    double k[2] = {0, 0};
    REQUIRE(H5Dread(e, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, k) >= 0);
    CHECK(k[0] == analyze(r, parse_window("30:300")).members[0].peak.exponent);
    H5Dclose(e);
    H5Dclose(d);
    H5Fclose(f);
  }

  auto exit_code = [&](const std::string& args) {
    return chainsim::test::chainsim_exit(args, "> " + (dir / "out.txt").string() + " 2>&1");
  };
  CHECK(exit_code("analyze " + file + " --json --no-write") == 0);
  {
    std::ifstream in(dir / "out.txt");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(text.rfind("{\"window_default\": [20, 1500]", 0) == 0);
    CHECK(text.find("\"regime\": \"quasisolitary\"") != std::string::npos);
  }
  CHECK(exit_code("analyze " + file + " --window 300:30") == 2);
  CHECK(exit_code("analyze " + file + " --window x") == 2);
  CHECK(exit_code("analyze " + (dir / "missing.h5").string()) == 1);
  std::error_code ec;
  fs::remove_all(dir, ec);
}
