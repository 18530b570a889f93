// Contact force laws f = eta * overlap^p, written so that precision survives tiny kicks.
//
// A precompressed contact (gravity on) carries its static force f_eq = eta * delta^p. The
// kernel needs only the *excess* force f(delta + Delta) - f_eq; computing it as a difference of
// two large numbers loses everything at v_i = 1e-12 (Delta / delta ~ 1e-14). Instead, with
// x = Delta / delta, the excess is f_eq * ((1 + x)^p - 1), and each law below evaluates
// (1 + x)^p - 1 without cancellation. x <= -1 means the grains separate: the excess is -1,
// i.e. the contact force is exactly zero (one-sided contact).
//
// A free contact (gravity off, no precompression) has f = eta * max(overlap, 0)^p directly.
//
// Each law is a header of its own in kernels/laws/ (its struct with excess(x, p) = (1 + max(x,
// -1))^p - 1 and power(o, p) = max(o, 0)^p, and its LawType): a kernel family's unit includes only
// its own. This header is all of them, for host code.
#pragma once

#include "laws/five_halves.hpp"
#include "laws/general.hpp"
#include "laws/hertz.hpp"
#include "laws/linear.hpp"
#include "laws/quadratic.hpp"
