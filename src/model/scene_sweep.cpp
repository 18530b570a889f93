// The sweeps of a scene: the sweepable keys (axes) in their fixed order, a key's values (one, a
// list or a range), and the expansion of an ensemble into its members, the Cartesian product.
#include "model/scene_sweep.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {

double as_number(const std::string& name, const Value& v) { return v.node ? Reader::as_number(name, *v.node) : v.x; }
std::string repr(const Value& v) { return v.node ? repr(*v.node) : fmt::format("{}", v.x); }

namespace {

// A sweepable key: a number, a list, or { log = [a, b], count = n } / { linear = [a, b], count = n }.
std::vector<Value> sweep_values(const std::string& name, const toml::node& v) {
  if (const auto* list = v.as_array()) {
    if (list->empty()) fail(name, repr(v), "an empty list sweeps nothing");
    std::vector<Value> out;
    for (const auto& e : *list) {
      if (e.is_array() || e.is_table()) fail(name, repr(v), "a sweep list holds plain values");
      out.push_back({&e});
    }
    return out;
  }
  if (!v.is_table()) return {{&v}};
  const auto& t = *v.as_table();
  const bool log = t.contains("log"), linear = t.contains("linear");
  if (log == linear || !t.contains("count") || t.size() != 2)
    fail(name, repr(v), "a range is { log = [a, b], count = n } or { linear = [a, b], count = n }");
  const toml::node& ends = *t.get(log ? "log" : "linear");
  if (!ends.is_array() || ends.as_array()->size() != 2) fail(name, repr(v), "a range needs two end points [a, b]");
  const double a = Reader::as_number(name, *ends.as_array()->get(0));
  const double b = Reader::as_number(name, *ends.as_array()->get(1));
  const toml::node& cv = *t.get("count");
  if (!cv.is_integer() || cv.as_integer()->get() < 1 || cv.as_integer()->get() > 1000000)
    fail(name, repr(v), "count must be an integer from 1 to 1000000");
  const long n = long(cv.as_integer()->get());
  if (log && !(a > 0 && b > 0)) fail(name, repr(v), "a log range needs positive end points");
  std::vector<Value> out;
  for (long k = 0; k < n; ++k) {
    const double f = n == 1 ? 0.0 : double(k) / double(n - 1);
    double x = log ? std::exp(std::log(a) + f * (std::log(b) - std::log(a))) : a + f * (b - a);
    if (k == n - 1 && n > 1) x = b;  // end points exact
    if (k == 0) x = a;
    out.push_back({nullptr, x});
  }
  return out;
}

double positive(const std::string& name, const Value& v) {
  const double x = as_number(name, v);
  if (!(x > 0) || !std::isfinite(x)) fail(name, repr(v), "must be a finite number > 0");
  return x;
}
double non_negative(const std::string& name, const Value& v) {
  const double x = as_number(name, v);
  if (!(x >= 0) || !std::isfinite(x)) fail(name, repr(v), "must be a finite number >= 0");
  return x;
}
double finite(const std::string& name, const Value& v) {
  const double x = as_number(name, v);
  if (!std::isfinite(x)) fail(name, repr(v), "must be a finite number");
  return x;
}
const std::string* string_of(const Value& v) {
  return v.node && v.node->is_string() ? &v.node->as_string()->get() : nullptr;
}

// [chain]: the grains and their contact.
std::vector<Axis> chain_axes() {
  return {
      {"chain", "grains",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         const double x = as_number(n, v);
         if (x != std::floor(x)) fail(n, repr(v), "must be a whole number of grains");
         if (x < 2) fail(n, repr(v), "a chain needs at least 2 grains");
         if (x > 1e8) fail(n, repr(v), "more than 1e8 grains per chain is not supported");
         m.grains = int(x);
       }},
      {"chain", "diameter", [](MemberSpec& m, const std::string& n, const Value& v) { m.diameter = positive(n, v); }},
      {"chain", "mass", [](MemberSpec& m, const std::string& n, const Value& v) { m.mass = positive(n, v); }},
      {"chain", "p",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         m.p = positive(n, v);
         if (m.p > 20) fail(n, repr(v), "contact exponents above 20 are not supported");
       }},
      {"chain", "b", [](MemberSpec& m, const std::string& n, const Value& v) { m.eta = positive(n, v); }},
      {"chain", "eta", [](MemberSpec& m, const std::string& n, const Value& v) { m.eta = positive(n, v); }},
      {"chain", "gravity", [](MemberSpec& m, const std::string& n, const Value& v) { m.gravity = non_negative(n, v); }},
      {"chain", "precompression",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.precompression = non_negative(n, v); }},
  };
}

// [chain.fput], [chain.toda], [chain.morse], [chain.lennard_jones]; the profile's taper.
std::vector<Axis> bond_axes() {
  return {
      {"chain.fput", "k1", [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.k1 = positive(n, v); }},
      {"chain.fput", "k2", [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.k2 = finite(n, v); }},
      {"chain.fput", "k3", [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.k3 = finite(n, v); }},
      {"chain.toda", "a", [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.a = positive(n, v); }},
      {"chain.toda", "b", [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.b = positive(n, v); }},
      {"chain.morse", "depth",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.depth = positive(n, v); }},
      {"chain.morse", "alpha",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.alpha = positive(n, v); }},
      {"chain.lennard_jones", "epsilon",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.epsilon = positive(n, v); }},
      {"chain.lennard_jones", "spacing",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.lattice.spacing = positive(n, v); }},
      {"chain.profile.radius", "taper",
       [](Draft& m, const std::string& n, const Value& v) { m.taper = positive(n, v); }},
  };
}

// [kick], [striker]: what starts the signal.
std::vector<Axis> signal_axes() {
  return {
      {"kick", "v_i", [](MemberSpec& m, const std::string& n, const Value& v) { m.v_i = non_negative(n, v); }},
      {"striker", "mass",
       [](Draft& m, const std::string& n, const Value& v) {
         m.striker.mass = positive(n, v);
         m.striker_mass_given = true;
       }},
      {"striker", "velocity",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.striker.velocity = positive(n, v); }},
      {"striker", "radius",
       [](Draft& m, const std::string& n, const Value& v) {
         m.striker.radius = positive(n, v);
         m.striker_radius_given = true;
       }},
  };
}

// The one drive of a [drive] table, whose numbers the axes set ([[drive]] entries take no sweeps).
DriveSpec& table_drive(MemberSpec& m) {
  if (m.drives.empty()) m.drives.resize(1);
  return m.drives[0];
}

// [damping], [drive].
std::vector<Axis> loss_and_drive_axes() {
  return {
      {"damping", "onsite",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.onsite = non_negative(n, v); }},
      {"damping", "contact",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.contact = non_negative(n, v); }},
      {"damping", "kuwabara_kono",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.kuwabara_kono = non_negative(n, v); }},
      {"drive", "amplitude",
       [](MemberSpec& m, const std::string& n, const Value& v) { table_drive(m).amplitude = positive(n, v); }},
      {"drive", "period",
       [](MemberSpec& m, const std::string& n, const Value& v) { table_drive(m).period = positive(n, v); }},
      {"drive", "start",
       [](MemberSpec& m, const std::string& n, const Value& v) { table_drive(m).start = non_negative(n, v); }},
      {"drive", "end",
       [](MemberSpec& m, const std::string& n, const Value& v) { table_drive(m).end = positive(n, v); }},
      {"drive", "ramp",
       [](MemberSpec& m, const std::string& n, const Value& v) { table_drive(m).ramp = finite(n, v); }},
  };
}

// [integrator].
std::vector<Axis> integrator_axes() {
  return {
      {"integrator", "method",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         const std::string* s = string_of(v);
         if (!s) fail(n, repr(v), "must be a string: \"gear4\", \"gear6\" or \"verlet\"");
         if (!method_named(*s, m.method)) fail(n, repr(v), "unknown method (gear4, gear6, verlet)");
       }},
      {"integrator", "precision",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         const std::string* s = string_of(v);
         if (!s || (*s != "double" && *s != "float")) fail(n, repr(v), "must be \"double\" or \"float\"");
         m.precision = *s == "float" ? Precision::Float : Precision::Double;
       }},
      {"integrator", "dt",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         if (const std::string* s = string_of(v)) {
           if (*s != "auto") fail(n, repr(v), "must be a number or \"auto\"");
           m.auto_dt = true;
           return;
         }
         m.dt = positive(n, v);
       }},
      {"integrator", "accuracy",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         m.accuracy = positive(n, v);
         if (m.accuracy >= 1) fail(n, repr(v), "a relative accuracy must be < 1");
       }},
  };
}

const std::vector<Axis>& axes() {
  static const std::vector<Axis> list = [] {
    std::vector<Axis> all;
    for (auto&& group : {chain_axes(), bond_axes(), signal_axes(), loss_and_drive_axes(), integrator_axes()})
      all.insert(all.end(), group.begin(), group.end());
    return all;
  }();
  return list;
}

// Per-grain values the scene may hold (two doubles per grain and object): 3.2 GB at 2e8. A sweep
// over chain.grains with a profile could otherwise fill memory before the first step; checked
// from the sweep values before any is made (every combination of the Cartesian product exists).
constexpr double kMaxStoredGrains = 2e8;

void check_stored_grains(const Sweeps& sweeps, const Models& md) {
  if (!md.has_profile && !md.has_initial) return;
  double grains = MemberSpec().grains, combinations = 1;  // a profile per (grains, diameter, mass, taper)
  for (const auto& [axis, values] : sweeps) {
    const std::string name = axis->section + "." + axis->key;
    if (name == "chain.grains") {
      grains = 0;
      for (const Value& v : values) grains += std::max(0.0, as_number(name, v));
    } else if (name == "chain.diameter" || name == "chain.mass" || name == "chain.profile.radius.taper") {
      combinations *= double(values.size());
    }
  }
  const double stored = (md.has_profile ? grains * combinations : 0) + (md.has_initial ? grains : 0);
  if (stored > kMaxStoredGrains)
    fail(md.has_profile ? "chain.profile" : "initial", "",
         fmt::format("the sweeps make per-grain arrays of {:.3g} grains in all; at most {:.0e} are kept: sweep fewer "
                     "chain lengths (or masses, diameters, taper ratios) with a profile or an initial state",
                     stored, kMaxStoredGrains));
}

}  // namespace

Sweeps read_sweeps(const Reader& read, std::vector<std::string>& swept) {
  Sweeps sweeps;
  for (const Axis& axis : axes()) {
    const toml::node* v = read.find(axis.section, axis.key);
    if (!v || (axis.section == "damping" && axis.key == "onsite" && per_grain_onsite(*v))) continue;
    sweeps.emplace_back(&axis, sweep_values(axis.section + "." + axis.key, *v));
    if (sweeps.back().second.size() > 1) swept.push_back(axis.section + "." + axis.key);
  }
  return sweeps;
}

void expand_members(const Reader& read, const Sweeps& sweeps, long count, const Stiffness& stiffness, Models& models,
                    Scene& scene) {
  // A key's text as written where it is one value, else this member's value.
  const KeyText text = [&](const std::string& key, double value) {
    const std::size_t dot = key.rfind('.');
    const toml::node* v = read.find(key.substr(0, dot), key.substr(dot + 1));
    return v && !v->is_array() && !v->is_table() ? repr(*v) : fmt::format("{}", value);
  };
  check_stored_grains(sweeps, models);
  std::vector<std::size_t> index(sweeps.size(), 0);
  for (long n = 0; n < count; ++n) {
    Draft m;
    bool eta_given = false;
    for (std::size_t a = 0; a < sweeps.size(); ++a) {
      const Axis& axis = *sweeps[a].first;
      axis.apply(m, axis.section + "." + axis.key, sweeps[a].second[index[a]]);
      if (axis.key == "eta") eta_given = true;
    }
    if (stiffness.has_material) {
      if (m.p != 1.5) fail("chain.material", "", "the Hertz material law needs chain.p = 1.5");
      m.eta = 2.5 * stiffness.material_b;
    } else if (!eta_given) {
      // V = b delta^(p+1), so f = (p + 1) b delta^p: eta = 5b/2 for Hertz (paper, after Eq. 3).
      const double b = stiffness.has_b ? m.eta : paper::b;
      m.eta = (m.p + 1.0) * b;
    }
    finish_member(m, models, text);
    check_physics(m, scene.members.size(), count > 1, stiffness.key(), text,
                  [&] { return suspects_of(read, models, stiffness, m, text); });
    if (m.auto_dt) m.dt = auto_time_step(m);
    const TimeScales ts = time_scales(m);
    const double omega_dt = std::max(ts.linear, ts.kick) * m.dt;
    if (omega_dt > 1 && scene.warnings.size() < 5)  // Gear4 goes unstable near omega dt = 0.85
      scene.warnings.push_back(
          fmt::format("integrator.dt = {}: omega dt = {:.2g} for member {} (v_i = {}, p = {}); "
                      "expect it to be stopped as unstable (dt = \"auto\" picks a stable one)",
                      m.dt, omega_dt, scene.members.size(), m.v_i, m.p));
    scene.members.push_back(m);
    for (std::size_t a = sweeps.size(); a-- > 0;) {
      if (++index[a] < sweeps[a].second.size()) break;
      index[a] = 0;
    }
  }
}

}  // namespace detail
}  // namespace chainsim
