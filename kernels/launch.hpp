// What the host hands a launch of the advance kernel (kernels/advance.hpp), and the launch
// itself, declared only: each family's kernels are compiled in a unit of their own (generated
// by CMake from kernels/families.hpp), so host code that launches them compiles none.
#pragma once

#include "chain_state.hpp"

namespace chainsim {

// What the kernel observes while it steps: nothing, leading peaks, or peaks and the pulse.
enum class Watch : int { Nothing = 0, Peaks = 1, Pulse = 2 };

struct AdvanceOptions {
  Watch watch = Watch::Peaks;
  int window_margin = 16;
  bool active_window = true;
  bool fused_host = true;  // host backends: the fused tile step (false: the device's two passes)
  // The fused step runs on host spaces only, and keeps no per-grain force array.
  bool fused_on(bool host_space) const { return host_space && fused_host; }
  // A member's state (and force array) in team scratch memory for the launch, where it fits:
  // Auto does so on devices only (host caches already hold a member), On on host backends too
  // (how the device's scratch path is tested here), Off never.
  enum class Scratch : int { Auto = 0, On = 1, Off = 2 } scratch = Scratch::Auto;
};

// Advances `members` members of `state` to their step targets with family F's kernel (the
// family's index in kFamilies). Defined in advance.hpp.
template <class ExecSpace, class Real, class Method, int F>
void advance_family(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& state,
                    int members, const AdvanceOptions& options);

}  // namespace chainsim
