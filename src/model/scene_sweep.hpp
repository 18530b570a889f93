// The sweeps of a scene (model/ internal): a sweepable key is an axis, its values one, a list
// or a range; the members are their Cartesian product, the first axis varying slowest.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "model/scene.hpp"
#include "model/scene_toml.hpp"

namespace chainsim {
namespace detail {

// One value of a sweep: a node of the scene (its text is the user's) or a point of a range.
struct Value {
  const toml::node* node = nullptr;
  double x = 0;
};

// A member while its sweep values are applied: what it needs beyond MemberSpec to be finished.
struct Draft : MemberSpec {
  double taper = 1;  // chain.profile.radius.taper of this member
  bool striker_mass_given = false, striker_radius_given = false;
};

// Sweepable keys in expansion order: the first varies slowest, the last fastest.
struct Axis {
  std::string section, key;
  std::function<void(Draft&, const std::string& name, const Value&)> apply;
};

// The keys the scene sweeps, each with its values, in expansion order.
using Sweeps = std::vector<std::pair<const Axis*, std::vector<Value>>>;

// The sweep axes the scene gives (every sweepable key it has), in the fixed expansion order; the
// keys with more than one value are appended to `swept`.
Sweeps read_sweeps(const Reader& read, std::vector<std::string>& swept);

struct Stiffness;
struct Models;
// The members: the Cartesian product of the sweep axes (last axis fastest), each with its eta,
// its physics checked and its dt chosen where it is "auto"; appended to scene.members.
void expand_members(const Reader& read, const Sweeps& sweeps, long count, const Stiffness& stiffness, Models& models,
                    Scene& scene);

}  // namespace detail
}  // namespace chainsim
