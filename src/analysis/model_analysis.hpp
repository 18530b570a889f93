// `chainsim analyze` for the chain models beyond the paper's chain (docs/models.md):
// what each member is, which of the paper's laws apply to it, a striker's restitution,
// and what reaches the far end of the chain. analysis.cpp calls describe_model (before a member is
// fitted) and analyze_model (after); everything else of the models lives here.
//
// * What a member is: /members/law (the contact law, or the lattice bond's name) and
//   /model/summary (model.cpp's model_summary: bond parameters, ends, precompression, striker).
// * Laws that do not apply. The speed law c ~ v_peak^((p-1)/(p+1)) across members is the
//   amplitude scaling of a homogeneous one-sided power-law contact: a lattice bond (fput, toda,
//   morse, lennard_jones) has length and energy scales of its own, and so has a precompressed
//   chain (F0 sets a force scale): such members are left out of that fit, with the reason. The
//   leading peak, its depth fits, the front and the energy stay (they are kinematics).
// * Toda members: the exact soliton of the measured leading peak. Toda's one-soliton moves
//   c = sqrt(a b / m) sinh(kappa) / kappa grains per unit time, and each grain's velocity peaks
//   at v_max = (2 / b) sqrt(a b / m) sinh(kappa) tanh(kappa / 2) (from psi_n = (1/b)
//   ln(tau_(n-1) / tau_n), tau_n = 1 + exp(2 (kappa n - beta t))); kappa is solved from the
//   mean leading peak over the deepest quarter of the window (where the soliton has left the
//   launch's tail furthest behind) and c compared with the speed measured there (a line through
//   the peak times). Defined for a horizontal chain of equal grains: a kick sheds its tail and
//   the error falls with depth.
// * Striker: from /striker/{time,velocity,displacement}. The striker touches grain 1 at t = 0;
//   it is free over a sample interval when its velocity changes as free flight says, dv = g dt
//   (to 1e-9 v, float members 1e-5 v). The first free interval [t_s, t_(s+1)] after the start
//   puts the first separation in (t_(s-1), t_s]; restitution = v_after / v_before at it (< 0:
//   it bounced back; under gravity v_after = v(t_s) - g (t_s - t_sep), t_sep the interval's
//   midpoint). The energy it handed to the chain is its own mechanical energy lost,
//   M v^2 / 2 - (M v(t_s)^2 / 2 - M g psi(t_s)), exact (free flight keeps it); its fraction is
//   of M v^2 / 2, so under gravity, where the striker's weight works on the chain too, it can
//   exceed 1. `contacts` counts the contact episodes in the record (a heavy striker comes back).
// * Far end (the floor or bottom wall): the largest force on it, from /pulse/max_compression of
//   the last contact (the kernel's per-step maximum, stored as float): under gravity or
//   precompression F = F_static (1 + x)^p, x = Delta / delta, F_static the chain's weight
//   g sum m_n (or F0); a free contact F = eta_floor x^p, eta_floor = eta sqrt(R_N / R_ref) (the
//   floor a grain of the bottom grain's radius); a lattice wall the bond's force at compression
//   x. `arrival_time` is the bottom grain's leading-peak time. The transmitted energy is the
//   largest leading-peak kinetic energy m_n v_peak(n)^2 / 2 over the last k = 10 grains, and
//   its fraction of the energy put in (E(0) above equilibrium from /energy/total, or the
//   kick's m_1 v_i^2 / 2 or the striker's M v^2 / 2 without /energy).
// * Losses ([damping]): the energy dissipated by the end of the record (/losses/dissipated), its
//   share of the energy put in, and the worst of the balance (E + D - E(0)) / E(0) that
//   /energy/drift holds for such members. A damped member skips the speed law too (the
//   damping's rate is a time scale of its own).
#pragma once

#include <cmath>
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "ensemble/results.hpp"

namespace chainsim {

struct MemberAnalysis;
struct Analysis;

// What /members/law and /model/summary say a member is.
struct ModelSpec {
  std::string potential = "power_law";  // or "fput", "toda", "morse", "lennard_jones"
  double bond[3] = {NAN, NAN, NAN};     // fput k1 k2 k3, toda a b, morse depth alpha, lennard_jones epsilon spacing
  std::string top = "free", bottom = "wall";
  double precompression = 0;
  bool striker = false, profile = false, initial = false;
  bool damping = false;  // [damping]: on-site, contact or Kuwabara-Kono losses
  bool drive = false;    // [drive]: a sinusoidal force or a moving wall
  double striker_mass = NAN, striker_speed = NAN, striker_radius = NAN;
  bool lattice() const { return potential != "power_law"; }
};
ModelSpec parse_model(const std::string& law, const std::string& summary);

// One of the paper's laws that does not apply to a member, and why.
struct SkippedLaw {
  std::string law, reason;
};

struct StrikerImpact {
  double mass = NAN, speed = NAN;  // M and v before the impact
  double restitution = NAN;        // v_after / v_before at the first separation; < 0: bounced back
  double separated_after = NAN;    // the first separation lies in (separated_after, separated_by]
  double separated_by = NAN;
  double separation_time = NAN;  // the interval's midpoint
  double handed_energy = NAN;    // the striker's mechanical energy given to the chain
  double handed_fraction = NAN;  // of M v^2 / 2
  double final_ratio = NAN;      // v / v_before at the last sample
  int contacts = 0;              // contact episodes seen in the record
  std::string note;              // why a number is missing
};

struct FarEnd {
  std::string boundary;             // the bottom end: "wall" (the floor), "free", "periodic"
  double arrival_time = NAN;        // leading-peak time of the bottom grain
  double peak_force = NAN;          // largest force on the bottom wall
  double static_force = NAN;        // its force at rest (weight, F0, or 0)
  double input_energy = NAN;        // energy put in above equilibrium
  double transmitted_energy = NAN;  // largest m_n v_peak(n)^2 / 2 over the last `last_grains`
  double transmitted_fraction = NAN;
  int last_grains = 0;
  std::string note;
};

// A member with [damping]: the energy its losses took, from /losses/dissipated.
struct Losses {
  double time = NAN;           // the last sample
  double dissipated = NAN;     // D there
  double fraction = NAN;       // of the energy put in
  double worst_balance = NAN;  // max |(E + D - E(0)) / E(0)| over the samples (/energy/drift)
};

// A member with [drive]: the work it did, from /drive/work.
struct DriveWork {
  double time = NAN;           // the last sample
  double work = NAN;           // W there
  double worst_balance = NAN;  // max |E + D - W - E(0)| / max(E(0), E + D) over the samples (/energy/drift)
};

struct TodaSolitonCheck {
  int grains[2] = {0, 0};  // the deepest quarter of the window, where it is measured
  double peak_velocity = NAN;
  double kappa = NAN, exact_speed = NAN, measured_speed = NAN, relative_error = NAN;
  std::string note;
};

struct MemberModel {
  ModelSpec spec;
  std::string summary;    // /model/summary, "" for the paper's chain
  std::string chain;      // what besides p, eta, mass, gravity makes the chain (scalings group by it)
  bool speed_law = true;  // c ~ v_peak^((p-1)/(p+1)) applies
  std::vector<SkippedLaw> skipped;
  bool has_striker = false;
  StrikerImpact striker;
  FarEnd far_end;
  bool toda = false;
  TodaSolitonCheck soliton;
  bool has_losses = false;
  Losses losses;
  bool has_drive = false;
  DriveWork drive;
};

constexpr int kFarEndGrains = 10;

// Before a member is fitted: its model, and the member's v_i (the drive) where it has no kick: a
// striker's speed, or for a chain launched by [initial] alone its largest leading peak.
void describe_model(const RunResults& r, std::size_t m, MemberAnalysis& a);
// After: restitution, far end, the Toda soliton.
void analyze_model(const RunResults& r, std::size_t m, MemberAnalysis& a);

// Toda's soliton: the kappa whose grain velocity peak is v_max, and its speed (grains per unit time).
double toda_kappa(double v_max, double a, double b, double mass);
double toda_speed(double kappa, double a, double b, double mass);

std::string models_json(const Analysis& an);
void print_models(const Analysis& an, std::ostream& os);

}  // namespace chainsim
