// Analysis of a run (`chainsim analyze FILE.h5`): the paper's leading-peak power law and regimes,
// and the signal properties the paper leaves open, each as a power law in depth.
//
// Depth n counts grains from the top (grain 1 is kicked); contact n lies below grain n.
//
// * Leading peak. Least-squares fit of log v_peak(n) against log n over a depth window, by
//   default [20, 1500] clipped to the usable depth (the deepest grain with a leading peak, and no
//   deeper than 95% of the chain, whose floor would bend the tail); if that leaves less than an
//   octave, n_min drops to n_max / 4. Every grain in the window is one point, so deep grains weigh
//   more than shallow ones, as in a plain fit of the data. `exponent_error` is the formal OLS
//   standard error (right for independent scatter, see the synthetic test); the residuals of a
//   chain are smooth, not independent, so `systematic` (half the difference between the exponents
//   of the window's two halves in log n) says how much the slope drifts. Local exponents are fits
//   over octaves [n_min 2^j, n_min 2^(j+1)] up to the usable depth.
// * Regime (paper Eq. 7 / Eq. 9). From /pulse/max_compression, r(n) = max_t Delta_n / delta_n.
//   Over the top contacts [5, 20]: all r > 1 quasisolitary, all r < 1 oscillatory, otherwise
//   crossover; `top_ratio` is the median there. The crossover depth n_c is where r first falls
//   through 1 going down (log-log interpolation between contacts); NaN with a note if r < 1 from
//   contact 1 or never falls below 1. Across the members of one chain, n_c = A v_i^B is fitted.
// * Signal properties, per grain, then fitted over the same window:
//   - speed c(n) = 2h / (t(n + h) - t(n - h)) from the leading-peak times, h = max(2, n / 20),
//     in grains per unit time;
//   - pulse length W(n) = c(n) psi(n) / v_peak(n) in grains: psi is /pulse/displacement, the
//     time integral of v_n over the leading positive lobe, so c psi is the lobe's integral over
//     depth and W its equivalent rectangular width (sum of v over the lobe / peak); checked
//     against the lobe sums of the snapshots (`width_checks`);
//   - peak displacement psi(n); leading-peak velocity v_peak(n).
//   A quantity counts as a power law when its local (octave) exponents span at most 0.05 and at
//   most a third of |exponent| (a slope of 0.02 drifting by 0.03 is no power law).
// * Horizontal chains (gravity 0): the solitary wave's speed (linear fit of n against the peak
//   time over the window), peak velocity (mean, and its largest relative deviation over the
//   window), width W = c psi_inf / v_peak with psi_inf the displacement left behind the pulse in
//   the latest snapshot that holds it; across members of one chain, speed = A v_peak^B is fitted
//   against the expected B = (p - 1) / (p + 1).
#pragma once

#include <cmath>
#include <iosfwd>
#include <string>
#include <vector>

#include "analysis/depth.hpp"
#include "analysis/fit.hpp"
#include "analysis/model_analysis.hpp"
#include "ensemble/results.hpp"

namespace chainsim {

struct LocalExponent {
  int n_min = 0, n_max = 0;
  double exponent = NAN, exponent_error = NAN;
};

// One quantity as a power law in depth.
struct DepthLaw {
  std::string name, unit;
  PowerLawFit fit;
  std::vector<LocalExponent> local;
  double local_spread = NAN;  // max - min of the local exponents
  bool power_law = false;     // local_spread <= min(kPowerLawSpread, |exponent| / 3)
  std::string verdict;        // one line for people
};
constexpr double kPowerLawSpread = 0.05;

// The leading lobe of one snapshot against the per-grain pulse length there.
struct WidthCheck {
  double time = NAN;
  int grain = 0;                 // where the snapshot's leading peak sits
  double snapshot_width = NAN;   // sum of v over the lobe / v at the peak grain
  double profile_width = NAN;    // W(grain) from c psi / v_peak
};

// The solitary wave of a horizontal (gravity 0) member.
struct SolitaryWave {
  double speed = NAN, speed_error = NAN;  // grains per unit time
  double peak_velocity = NAN;             // mean leading peak over the window
  double peak_ratio = NAN;                // peak_velocity / v_i
  double peak_variation = NAN;            // (max - min) / mean of the leading peak over the window
  double displacement = NAN;              // psi left behind the pulse
  double width = NAN;                     // c psi / v_peak, grains
};

struct MemberAnalysis {
  int index = 0;
  double v_i = NAN, p = NAN, gravity = NAN, eta = NAN, mass = NAN;
  int grains = 0, usable_depth = 0;
  int n_min = 0, n_max = 0;  // the window used
  std::string status;        // "ok", or why nothing could be fitted

  PowerLawFit peak;
  double systematic = NAN;
  std::vector<LocalExponent> local;
  DepthAsymptote asymptote;  // where the local exponents go (depth.hpp)

  std::string regime;
  double top_ratio = NAN, top_ratio_min = NAN, top_ratio_max = NAN;
  double crossover_depth = NAN;
  std::string crossover_note;
  double quasisolitary_fraction = NAN;  // share of the window (in log n) above n_c

  DepthLaw speed, pulse_length, displacement, peak_velocity;
  std::vector<double> speed_profile, length_profile;  // per grain, NaN where not measured
  std::vector<WidthCheck> width_checks;

  bool horizontal = false;
  SolitaryWave solitary;

  MemberModel model;  // the chain models (model_analysis.hpp)
};

// A power law across the members of one chain (same p, eta, mass, gravity).
struct ChainScaling {
  double p = NAN, eta = NAN, mass = NAN, gravity = NAN;
  std::string relation;     // "crossover_depth ~ v_i^B" or "speed ~ v_peak^B"
  PowerLawFit fit;
  double expected = NAN;    // where theory gives one
  std::vector<int> members;
};

struct AnalysisOptions {
  int n_min = 20, n_max = 1500;
  bool window_set = false;  // given by the user: no adapting of n_min
  int top_first = 5, top_last = 20;
};

// "A:B" with 1 <= A < B; throws std::invalid_argument otherwise.
AnalysisOptions parse_window(const std::string& text, AnalysisOptions base = {});

struct Analysis {
  AnalysisOptions options;
  std::vector<MemberAnalysis> members;
  std::vector<ChainScaling> crossover, solitary;
  std::vector<KickScaling> kick_scaling;  // properties at fixed depths against the kick (depth.hpp)
};

Analysis analyze(const RunResults& results, const AnalysisOptions& options = {});

std::string analysis_json(const Analysis& a);
void print_analysis(const Analysis& a, std::ostream& os);

// Replaces /analysis in an existing results file (a new file renamed over it, with its mode and
// owner), under PATH.lock; throws FileError (OutputRefused while a run holds the lock).
void write_analysis(const Analysis& a, const std::string& path);
// The same, for a caller that holds PATH.lock already, since before it read the results.
void write_analysis_held(const Analysis& a, const std::string& path);

}  // namespace chainsim
