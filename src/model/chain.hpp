// A member's chain as numbers per grain and per contact: what the scene describes, before any
// device table is made. Contact i joins grain i (above) and grain i + 1; contact N - 1 joins the
// bottom grain and whatever bounds it (the floor, a wall, grain 0 of a ring, or nothing).
#pragma once

#include <string>
#include <vector>

#include "model/scene.hpp"

namespace chainsim {

// Stiffness of contact i between unequal spheres (paper Eq. 2-3 generalised): Hertz's
// eta ~ E* sqrt(R*), R* = R_i R_j / (R_i + R_j), scaled from the member's eta, which is that of
// two equal grains of chain.diameter. The floor (and a wall) counts as a grain of the bottom
// grain's radius, as in the uniform chain. The factor is Hertz's geometry; for p != 3/2 it is
// applied as it is (docs/models.md).
double contact_eta(const MemberSpec& m, int contact);

// Stiffness of the striker's contact with the top grain.
double striker_eta(const MemberSpec& m);

// Static force on every contact: the weight of grains 0..i under gravity (paper Eq. 4 with
// per-grain masses), or the precompression F0 of a horizontal chain; 0 when neither. A profile of
// equal masses gives the uniform chain's m g (i + 1) exactly.
std::vector<double> static_forces(const MemberSpec& m);

// Static overlap of every contact: (static force / contact_eta)^(1/p); 0 without a static force.
std::vector<double> static_overlaps(const MemberSpec& m);

// True when the member needs per-grain masses in the kernel (a profile of unequal masses, or a
// lattice chain, or losses: the lossy kernel takes its rows); a profile of equal masses runs as
// the uniform chain does.
bool needs_grain_masses(const MemberSpec& m);

// What a member is beyond the paper's chain, one line ("" for the paper's chain itself): the
// potential and its parameters, the grain profile, the ends, precompression, striker, initial state.
std::string model_summary(const MemberSpec& m);

// What time_scales (and the scene's overlap check) needs from a member's grains and static chain.
struct ChainStatics {
  double lightest = 0, heaviest = 0;  // grain masses
  double fastest = 0;                 // the initial state's largest |velocity|
  double k_linear = 0, eta_max = 0;   // power law: the stiffest static contact's p eta delta^(p-1), the largest eta
  double top = 0;                     // the top contact's static overlap
  int overlapping = -1;               // the first contact whose static overlap reaches its grains' radii together
};
// O(N) to find, so kept for the last few chains of this thread (a sweep over v_i asks for one
// chain's ~5 times per member).
ChainStatics statics_of(const MemberSpec& m);

// The striker's contact is Hertz's between two spheres: its overlap, the two-body collision's at
// the reduced mass or its weight's at rest, whichever is larger.
double striker_overlap(const MemberSpec& m);

// The drive's fastest angular frequency before run.t_end (or its end).
double drive_omega_max(const DriveSpec& d, double t_end);

// The drive's phase at its start, in radians, as the kernel takes it (SineDrive::phase0): pi/2 for
// a cosine, plus with phase = "absolute" 2 pi (start / period + ramp start^2 / 2) less its whole
// cycles; and its frequency there (1 / period, + ramp start with phase = "absolute"). The kernel's
// phase then counts from start with these: one formula for both conventions.
double drive_start_phase(const DriveSpec& d);
double drive_start_frequency(const DriveSpec& d);

// The times inside (0, t_end) where the drive's value jumps: a start at a phase other than 0 (a
// cosine's, or an absolute phase's), and an end (a force stops mid-cycle, a wall stops at speed).
// Each lies on a step boundary (place_drive_switches) and the run rebuilds the integrator's history
// there (ensemble/run.cpp). A sine's start at phase 0 is no jump: its force or place starts at 0.
std::vector<double> drive_switches(const DriveSpec& d, double t_end);
// Every drive's of the member, sorted, each time once: the run takes every jump there at once.
std::vector<double> drive_switches(const MemberSpec& m, double t_end);

}  // namespace chainsim

namespace chainsim {

// A lattice bond (LatticeSpec, potential != power_law) at elongation r: its energy V(r) and its
// stiffness V''(r), for the time step (V''(0) is the linear chain's k) and for the scene's checks.
double bond_energy(const LatticeSpec& lattice, double r);
double bond_stiffness(const LatticeSpec& lattice, double r);

}  // namespace chainsim
