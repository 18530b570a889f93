// Two-sided lattice bonds between neighbours (Toda, FPUT, Morse, Lennard-Jones), beside the
// one-sided contact laws of force_law.hpp. Each gives the compressive force f(delta) = -V'(r) at
// r = -delta, delta the bond's compression (psi_i - psi_i+1, psi positive towards the bottom),
// so a bond at rest (delta = 0) has f = 0 exactly: undisturbed grains stay at bitwise zero force,
// as the active window needs. k[] holds the parameters in the form the force uses (made on the
// host, ensemble/laws.hpp):
//   fput  V = k1 r^2/2 + k2 r^3/3 + k3 r^4/4     f = k1 d - k2 d^2 + k3 d^3       k = {k1, k2, k3}
//   toda  V = (a/b)(exp(-b r) - 1 + b r)         f = a expm1(b d)                  k = {a, b}
//   morse V = D (1 - exp(-alpha r))^2            f = 2 D alpha e^(alpha d) expm1(alpha d)  k = {2 D alpha, alpha}
//   lj    V = eps ((s/x)^12 - 2 (s/x)^6 + 1)     f = (12 eps / x) u (u - 1), u = (s/x)^6, x = s - d
//                                                k = {12 eps, s, 1/s}
// expm1, and u - 1 as a polynomial in s/x - 1, keep the force accurate for tiny compressions (a
// kick of 1e-12). On the host expm1 is fast::expm1 (kernels/fast_math.hpp), which vectorises.
//
// Each bond is a header of its own in kernels/bonds/ (its struct and its BondType): a kernel
// family's unit includes only its own. This header is all of them, for host code.
#pragma once

#include "bonds/fput.hpp"
#include "bonds/lennard_jones.hpp"
#include "bonds/morse.hpp"
#include "bonds/toda.hpp"
