// What a scene's run will take in memory, estimated before it starts (the run line prints it, and
// a run that cannot fit is refused before any work).
#pragma once

#include <string>

#include "model/scene.hpp"

namespace chainsim {

// How many scaled derivatives r_k a method keeps per grain (its state).
int state_values(Method method);

// Everything that grows with members, grains, samples and snapshots, at its peak (the final
// write), in bytes.
double estimated_bytes(const Scene& scene);

}  // namespace chainsim
