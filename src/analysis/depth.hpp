// Beyond the paper's depth, two analyses `chainsim analyze` adds to analysis.hpp's:
//
// * Where the leading peak's exponent goes. k(n) = k_inf + c n^(-w) is fitted (analysis/asymptote)
//   to a member's deepest six local exponents over octaves (all of them when there are fewer),
//   each placed at its octave's geometric middle n = a sqrt(2) and weighted equally: their formal
//   errors are far smaller than how much they scatter about any smooth law, so a weighted fit
//   would trust the deepest octave alone; the error is estimated from the scatter. The model is
//   a leading-order law, and shallower octaves bend it (on the paper's chain, starting the fit at
//   grain 20 instead of 1280 moves k_inf by 0.002), so the fit is repeated starting one and two
//   octaves deeper, and the largest shift of k_inf is its `systematic` error, added in
//   quadrature. Rejected (no limit): fit_asymptote's verdict (a steady drift k = a + b ln n fits as
//   well, w at the edge of its range, k_inf unpinned); local exponents that turn back (the model
//   is monotonic); a systematic error above both 0.002 and three times the statistical one; or a
//   limit the model reaches only beyond 10x the deepest octave. Two settle depths: the model's,
//   where |c| n^(-w) falls to 0.002, and the data's, the first octave from which every deeper
//   local exponent lies within 0.002 of k_inf. Beside it the one-line WKB estimate
//   -1/3 + (1 - 1/p)/4.
// * The signal's properties at fixed depths n = 10, 30, 100, 300 against the kick. Across the
//   members of one chain under gravity, each of speed, pulse length, displacement psi and the
//   leading-peak velocity at grain n (analysis.hpp defines them) is fitted as A v_i^B, in two
//   groups: quasisolitary at that depth (the crossover depth n_c >= 2 n) and oscillatory
//   (n_c <= n / 2); members in between are left out. Expected exponents: the horizontal
//   solitary wave's for the first group (speed (p-1)/(p+1), width 0, psi 2/(p+1), peak 1), linear
//   response for the second (0, 0, 1, 1). A group's law counts as a power law when the slopes
//   between neighbouring kicks span at most 0.05. Beside them Nesterenko's long-wave law for the
//   quasisolitary members, speed ~ v_peak(n)^((p-1)/(p+1)) with v_peak the local peak velocity.
#pragma once

#include <cmath>
#include <iosfwd>
#include <string>
#include <vector>

#include "analysis/asymptote.hpp"
#include "analysis/fit.hpp"

namespace chainsim {

struct LocalExponent;
struct Analysis;
struct RunResults;

constexpr double kSettleTolerance = 0.002;
constexpr int kAsymptoteOctaves = 6;  // the deepest octaves a k_inf fit takes
constexpr int kFixedDepths[] = {10, 30, 100, 300};

// The WKB estimate of the deep exponent: -1/4 for Hertz, -1/3 for the linear chain (p = 1).
inline double wkb_exponent(double p) { return -1.0 / 3 + (1 - 1 / p) / 4; }

struct DepthAsymptote {
  AsymptoticFit fit;        // over the deepest kAsymptoteOctaves local exponents
  int first_octave = 0;     // n_min of the fit's shallowest octave
  double systematic = NAN;  // largest shift of k_inf with the fit started 1 or 2 octaves deeper
  double error = NAN;       // fit.k_inf_error and systematic in quadrature
  bool accepted = false;
  std::string verdict;
  double settled_from = NAN;  // data: first octave start from which all deeper ones are within tolerance
  double wkb = NAN;
};

// k_inf of the local exponents of one member with contact exponent p.
DepthAsymptote depth_asymptote(const std::vector<LocalExponent>& local, double p);

// One property at one depth as a power law across the kicks of one chain (or, for
// "speed_vs_peak", the speed against the local peak velocity).
struct KickLaw {
  std::string property, regime;  // regime: "quasisolitary" or "oscillatory" at this depth
  int depth = 0;
  PowerLawFit fit;
  double local_spread = NAN;  // max - min of the slopes between neighbouring kicks
  double last_slope = NAN;    // the slope between the two largest kicks (the most solitary)
  bool power_law = false;
  double expected = NAN;
  std::vector<int> members;
};

struct KickScaling {
  double p = NAN, eta = NAN, mass = NAN, gravity = NAN;
  std::vector<KickLaw> laws;
};

// Needs an.members analysed (the crossover depths and speed and length profiles).
std::vector<KickScaling> kick_scalings(const RunResults& r, const Analysis& an);

std::string depth_json(const Analysis& an);
void print_depth_asymptotes(const Analysis& an, std::ostream& os);
void print_kick_scalings(const Analysis& an, std::ostream& os);

}  // namespace chainsim
