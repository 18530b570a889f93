// What the scene's section readers, its sweeps and its checks share (model/ internal): the
// sections read once for all members (Models), and the steps that read, finish and check them.
// Each step throws SceneError naming the key (model/scene_toml.hpp, fail).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "model/profile.hpp"
#include "model/scene.hpp"
#include "model/scene_files.hpp"
#include "model/scene_sweep.hpp"
#include "model/scene_toml.hpp"

namespace chainsim {
namespace detail {

// A key's text as written where it is one value, else this member's value.
using KeyText = std::function<std::string(const std::string& key, double value)>;

// ---- [chain]: the stiffness (scene_models.cpp)

// How a member's stiffness was given: exactly one of chain.b, chain.eta, [chain.material].
struct Stiffness {
  bool has_b = false, has_eta = false, has_material = false;
  double material_b = 0;
  const char* key() const { return has_material ? "chain.material" : has_b ? "chain.b" : "chain.eta"; }
};

// Material (paper Eq. 2-3, equal spheres): b = (2 / 5D) sqrt(R / 2), D = (3/2)(1 - s^2)/E.
double material_hertz_b(const Reader& read);

// ---- The sections beyond the paper's chain (docs/scenes.md "Chain models: scene keys"): read
// once (read_models), then finished and checked per member (finish_member).

// What a parser given no reader of a file says of the key that names one.
inline constexpr const char* kNoReader = "this program reads no files a scene names";

// damping.onsite as a table, one gamma per grain (not a sweep): { grains = [...], values = [...] }
// (gammas), { grains = [...], per_mass = [...] } or { per_mass = g } (gamma_i = g m_i: a drag that
// is an acceleration, PULSEDYN's; on every grain or on damping.onsite_grains).
struct OnsiteRecipe {
  bool present = false, per_mass = false;
  std::vector<long long> grains;  // 1-based; empty: every grain (or onsite_grains), one value
  std::vector<double> values;
};

// damping.onsite is a per-grain table rather than a number, a list or a range (the sweeps).
bool per_grain_onsite(const toml::node& v);

// What the scene says beyond the paper's chain, read once for all members.
struct Models {
  Potential potential = Potential::PowerLaw;
  End top = End::Free, bottom = End::Wall;
  bool has_profile = false, has_initial = false, has_striker = false;
  std::vector<long long> onsite_grains;  // damping.onsite_grains, 1-based; empty: every grain
  std::map<int, std::shared_ptr<const std::vector<int>>> onsite_lists;  // per chain length
  OnsiteRecipe onsite;
  std::map<std::tuple<int, const GrainProfile*, double>, std::shared_ptr<const std::vector<double>>> onsite_values;
  std::vector<std::string> warnings;
  // [drive] (one table, its numbers sweep axes): what it drives and its shape.
  DriveKind drive = DriveKind::None;
  bool drive_cosine = false, drive_absolute = false;
  std::vector<long long> drive_grains;                                 // drive.grains, 1-based; empty: every grain
  std::map<int, std::shared_ptr<const std::vector<int>>> drive_lists;  // per chain length
  // [[drive]]: every entry whole (one value a key), its grains resolved per chain length.
  struct DriveEntry {
    std::string name;  // "drive[k]", k from 1, for the errors
    DriveSpec spec;
    std::vector<long long> grains;
    std::map<int, std::shared_ptr<const std::vector<int>>> lists;
  };
  std::vector<DriveEntry> drive_entries;
  bool any_drive() const { return drive != DriveKind::None || !drive_entries.empty(); }
  double t_end = 0;  // run.t_end (the drive's fastest frequency needs it)
  ProfileRecipe profile;
  InitialRecipe initial;
  // The members that agree on these share one profile / one initial state.
  std::map<std::tuple<int, double, double, double>, std::shared_ptr<const GrainProfile>> profiles;
  std::map<int, std::shared_ptr<const InitialState>> initials;
};

// [chain] potential and ends, [chain.profile], [initial], [damping], [drive], [striker]: read
// once for all members; `kick_given`: kick.v_i is in the scene (a signal needs a source).
Models read_models(const Reader& read, bool kick_given, const SceneFiles& files);

// [chain.profile] (scene_profile.cpp): the radii, masses, impurities, random masses and file.
void read_profile(const Reader& read, ProfileRecipe& r, const SceneFiles& files);
// [initial] (scene_initial.cpp): lists, files, random perturbations; warnings for what is unused.
InitialRecipe read_initial(const Reader& read, std::vector<std::string>& warnings, const SceneFiles& files);
// [damping] and [drive] (scene_damping_drive.cpp): read once, then checked per member.
void read_onsite_table(const Reader& read, OnsiteRecipe& r);
void read_drive(const Reader& read, Models& md);
void check_damping(MemberSpec& m, Models& md);
void check_drive(MemberSpec& m, Models& md);

// The model fields of one member after its sweep values: defaults that depend on the chain, the
// shared profile and initial state, and the rules that join keys. `text` quotes a key's value.
void finish_member(Draft& m, Models& md, const KeyText& text);

// ---- A member's physics (scene_checks.cpp)

// A key the scene gives that a member's checked quantities may come from, and its default: a check
// whose quantity several keys make names the key whose default would pass it.
struct Suspect {
  std::string key, value;                  // the key and its text (as written, or this member's value)
  double x = 1;                            // its magnitude (1 where it has none)
  std::function<void(MemberSpec&)> reset;  // puts the key's default (or nothing) into a copy of the member
};
using Suspects = std::function<std::vector<Suspect>()>;  // made only once a check fails

// A member's quantities must be finite in its precision, and its static chain must not overlap
// itself: refused here, with the reason, rather than run and stopped at step 0. A quantity that
// several keys make names the key it comes from (`suspects`).
void check_physics(const MemberSpec& m, std::size_t index, bool swept, const std::string& eta_key, const KeyText& text,
                   const Suspects& suspects);

// The keys the scene gives that a member's checked quantities come from, each with its default
// (check_physics names the one behind a quantity beyond the precision).
std::vector<Suspect> suspects_of(const Reader& read, const Models& md, const Stiffness& stiffness, const MemberSpec& m,
                                 const KeyText& text);

// ---- [run], [observe] (scene_run.cpp), once the members are made

// [run]: duration, sampling, the active window, health limits and checkpoints.
void read_run(const Reader& read, Scene& scene);
// The step and sample counts must fit: a run of 1e300 steps would do nothing and report ok.
void check_step_counts(const Reader& read, Scene& scene);
// A drive that starts at or after run.t_end never acts: a mistake, refused; where a sweep leaves
// it acting in some members, those that it does not are named in a warning.
void check_drive_start(const Reader& read, Scene& scene);
// Each switch where a drive's value jumps (model/chain.hpp, drive_switches) moved onto the nearest
// step boundary of its member, with a warning where one moved; a drive left shorter than a step is
// refused.
void place_drive_switches(const Reader& read, Scene& scene);
// [observe]: which observers run, and the snapshot times.
void read_observe(const Reader& read, Scene& scene);
// observe.snapshots as a range, { every = dt } or { linear = [a, b], count = n } (scene_observe.cpp).
std::vector<double> snapshot_range(const toml::node& v, double t_end);
// [observe.series]: the grains (a list, or { first, last }), every_steps; after the snapshots.
void read_series(const Reader& read, Scene& scene);

}  // namespace detail
}  // namespace chainsim
