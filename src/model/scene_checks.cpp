// A member's physics against what its precision holds and what its static chain allows, each
// refusal naming the key the quantity comes from; and the keys suspected of making a quantity.
#include "model/scene_sections.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "model/chain.hpp"
#include "model/profile.hpp"

namespace chainsim {
namespace detail {
namespace {

// The static chain of unequal grains or under precompression: no contact may overlap by the sum
// of its grains' radii (the uniform chain's check below, per contact).
void check_static_overlaps(const MemberSpec& m, const std::string& member) {
  const int i = statics_of(m).overlapping;
  if (m.lattice.potential != Potential::PowerLaw || i < 0) return;
  const double reach = m.radius_of(i) + m.radius_of(i + 1 < m.grains ? i + 1 : i);
  fail("chain", "",
       fmt::format(
           "the static chain overlaps itself{}: contact {} (below grain {}) overlaps by {:.4g}, not below its "
           "grains' radii together, {:.4g} (static force {:.4g}, chain.precompression = {}, chain.gravity = {}); "
           "lighten or stiffen the chain",
           member, i + 1, i + 1, static_overlaps(m)[i], reach, static_forces(m)[i], m.precompression, m.gravity));
}

// The keys behind a failed check: of the suspects whose default alone passes it, the most extreme
// (|log10 x| largest: damping.onsite = 1e308 rather than chain.mass = 1e-10), else the fewest
// (found greedily) whose defaults together do; none where even all of them do not.
std::vector<const Suspect*> culprits(const MemberSpec& m, const std::vector<Suspect>& suspects,
                                     const std::function<bool(const MemberSpec&)>& fails) {
  const Suspect* single = nullptr;
  auto extreme = [](const Suspect& s) {
    return s.x != 0 && std::isfinite(s.x) ? std::abs(std::log10(std::abs(s.x))) : 0.0;
  };
  for (const Suspect& s : suspects) {
    MemberSpec c = m;
    s.reset(c);
    if (!fails(c) && (!single || extreme(s) > extreme(*single))) single = &s;
  }
  if (single) return {single};
  std::vector<const Suspect*> chosen;
  for (const Suspect& s : suspects) chosen.push_back(&s);
  auto passes_without = [&](std::size_t kept) {  // every chosen key at its default but `kept`
    MemberSpec c = m;
    for (std::size_t k = 0; k < chosen.size(); ++k)
      if (k != kept) chosen[k]->reset(c);
    return !fails(c);
  };
  if (!passes_without(chosen.size())) return {};
  for (std::size_t k = chosen.size(); k-- > 0;)
    if (passes_without(k)) chosen.erase(chosen.begin() + std::ptrdiff_t(k));
  return chosen;
}

// Refuses a member's quantity, naming the key it comes from (`key` where no suspect explains it).
[[noreturn]] void fail_from(const MemberSpec& m, const Suspects& suspects,
                            const std::function<bool(const MemberSpec&)>& fails, const std::string& key,
                            const std::string& value, const std::string& why) {
  const std::vector<Suspect> list = suspects();
  const std::vector<const Suspect*> found = culprits(m, list, fails);
  if (found.empty()) fail(key, value, why);
  std::string with;
  for (std::size_t k = 1; k < found.size(); ++k)
    with += fmt::format("{}{} = {}", k == 1 ? " (with " : ", ", found[k]->key, found[k]->value);
  fail(found[0]->key, found[0]->value, why + with + (with.empty() ? "" : ")"));
}

// A striker's contact must keep its overlap (striker_overlap, model/chain.hpp) below the smaller
// sphere's diameter (where that sphere would lie inside the other: the probe's rule for the
// grains' contacts). A small striker is soft (eta ~ sqrt(R*)): the overlap bounds striker.radius
// from below. A large one meets grain 1 as a plane does (R* -> grain 1's radius): no bound above.
void check_striker(const MemberSpec& m, const std::string& member, const KeyText& text) {
  if (!m.striker.present) return;
  const double r1 = m.radius_of(0);
  auto sinks = [&](double radius) {
    MemberSpec c = m;
    c.striker.radius = radius;
    return !(striker_overlap(c) < 2 * std::min(radius, r1));
  };
  const double radius = m.striker.radius, overlap = striker_overlap(m);
  if (!sinks(radius)) return;
  const std::string given =
      fmt::format("striker.mass = {}, striker.velocity = {}", text("striker.mass", m.striker.mass),
                  text("striker.velocity", m.striker.velocity));
  if (sinks(DBL_MAX)) {  // no radius helps: the striker is too fast or too heavy for grain 1
    const bool weight = m.gravity > 0 && std::pow(m.striker.mass * m.gravity / striker_eta(m), 1 / m.p) >= overlap;
    const std::string key = weight ? "striker.mass" : "striker.velocity";
    fail(key, text(key, weight ? m.striker.mass : m.striker.velocity),
         fmt::format("the striker's contact with grain 1 would overlap by {:.4g} ({}), not below grain 1's diameter "
                     "{:.4g} whatever striker.radius{}",
                     overlap, weight ? "under its weight" : "at the collision", 2 * r1, member));
  }
  double lo = radius, hi = DBL_MAX;  // lo sinks, hi does not: bisect log(radius)
  for (int k = 0; k < 200 && hi > lo * (1 + 1e-9); ++k) {
    const double mid = std::exp(0.5 * (std::log(lo) + std::log(hi)));
    (sinks(mid) ? lo : hi) = mid;
  }
  const double scale = std::pow(10.0, std::floor(std::log10(hi)) - 2);  // hi rounded up to 3 digits
  fail("striker.radius", text("striker.radius", radius),
       fmt::format("the striker would sink into grain 1{}: their contact overlaps by {:.4g} at the collision, not "
                   "below {} diameter {:.4g} (Hertz's contact holds for overlaps far below it); at {} it needs "
                   "striker.radius >= {:.3g}",
                   member, overlap, radius < r1 ? "the striker's" : "grain 1's", 2 * std::min(radius, r1), given,
                   std::ceil(hi / scale) * scale));
}
// What a member's quantities are checked against: the largest finite value of its precision. A
// refusal names the key the quantity comes from (the suspects) or `key` where none explains it.
struct PrecisionCheck {
  const MemberSpec& m;
  const KeyText& text;
  const Suspects& suspects;
  std::string member;  // " (member k)" in a sweep
  double limit;
  const char* kind;
  std::string beyond;

  PrecisionCheck(const MemberSpec& m_, const KeyText& text_, const Suspects& suspects_, std::string member_)
      : m(m_),
        text(text_),
        suspects(suspects_),
        member(std::move(member_)),
        limit(m.precision == Precision::Float ? double(FLT_MAX) : DBL_MAX),
        kind(m.precision == Precision::Float ? "float" : "double"),
        beyond(fmt::format("beyond a {} ({:.2g}){}", kind, limit, member)) {}
  bool too_big(double x) const { return !(std::abs(x) <= limit); }
  [[noreturn]] void refuse(const std::function<bool(const MemberSpec&)>& fails, const std::string& key, double x,
                           const std::string& why) const {
    fail_from(m, suspects, fails, key, text(key, x), why);
  }
};

// The values the scene gives, and eta made from them.
void check_given_values(const PrecisionCheck& c, const std::string& eta_key) {
  const MemberSpec& m = c.m;
  const std::pair<std::string, double> given[] = {
      {"chain.mass", m.mass}, {"chain.diameter", m.diameter}, {"chain.gravity", m.gravity}, {"kick.v_i", m.v_i}};
  for (const auto& [key, x] : given)
    if (c.too_big(x)) fail(key, c.text(key, x), fmt::format("beyond a {} ({:.2g}){}", c.kind, c.limit, c.member));
  if (c.too_big(m.eta))
    fail(eta_key, c.text(eta_key, m.eta),
         fmt::format("makes eta = {:.3g}, beyond a {} ({:.2g}){}", m.eta, c.kind, c.limit, c.member));
}

// The weight of the chain (the load on the bottom contact, returned) and its column's energy.
double check_weight(const PrecisionCheck& c) {
  const MemberSpec& m = c.m;
  const double N = m.grains;
  double weight = m.mass * m.gravity * N;  // the load on the bottom contact
  if (m.profile) {
    double total = 0, heaviest = 0;
    for (double x : m.profile->mass) total += x, heaviest = std::max(heaviest, x);
    if (c.too_big(heaviest) || c.too_big(total))
      fail("chain.profile", "",
           fmt::format("a grain's mass {:.3g} or the chain's {:.3g} ({}) is beyond a {} ({:.2g}){}", heaviest, total,
                       m.profile->summary, c.kind, c.limit, c.member));
    weight = total * m.gravity;
  }
  const double column = 0.5 * weight * m.diameter * N;  // potential energy of the column
  if (c.too_big(weight) || c.too_big(column)) {
    auto fails = [&](const MemberSpec& s) {
      double w = s.mass * s.gravity * double(s.grains);
      if (s.profile) {
        double total = 0;
        for (double x : s.profile->mass) total += x;
        w = total * s.gravity;
      }
      return c.too_big(w) || c.too_big(0.5 * w * s.diameter * double(s.grains));
    };
    c.refuse(fails, "chain.mass", m.mass,
             fmt::format("the weight m g N = {:.3g} or the column's energy m g D N^2 / 2 = {:.3g} (chain.grains = {}, "
                         "chain.gravity = {}, chain.diameter = {}{}) is beyond a {} ({:.2g})",
                         weight, column, m.grains, m.gravity, m.diameter, c.member, c.kind, c.limit));
  }
  return weight;
}

// The energies that start the signal: the kick's, the striker's, the initial state's.
void check_signal_energies(const PrecisionCheck& c) {
  const MemberSpec& m = c.m;
  const double top_mass = m.mass_of(0);  // chain.mass for the uniform chain
  const double kinetic = 0.5 * top_mass * m.v_i * m.v_i;
  if (c.too_big(kinetic))
    c.refuse([&](const MemberSpec& s) { return c.too_big(0.5 * s.mass_of(0) * s.v_i * s.v_i); }, "kick.v_i", m.v_i,
             fmt::format("the kick's energy m v_i^2 / 2 = {:.3g} (chain.mass = {}{}) is beyond a {} ({:.2g})", kinetic,
                         top_mass, c.member, c.kind, c.limit));
  if (m.striker.present) {
    if (c.too_big(m.striker.radius)) fail("striker.radius", c.text("striker.radius", m.striker.radius), c.beyond);
    if (c.too_big(m.striker.mass)) fail("striker.mass", c.text("striker.mass", m.striker.mass), c.beyond);
    const double striker = 0.5 * m.striker.mass * m.striker.velocity * m.striker.velocity;
    if (c.too_big(striker))
      c.refuse(
          [&](const MemberSpec& s) {
            return c.too_big(0.5 * s.striker.mass * s.striker.velocity * s.striker.velocity);
          },
          "striker.velocity", m.striker.velocity,
          fmt::format("the striker's energy M v^2 / 2 = {:.3g} (striker.mass = {}{}) is beyond a {} ({:.2g})", striker,
                      m.striker.mass, c.member, c.kind, c.limit));
  }
  if (m.initial) {  // finite in double (the keys are), but perhaps not in float
    auto largest = [](const std::shared_ptr<const InitialState>& s, bool velocity) {
      double x = 0;
      if (s)
        for (double y : velocity ? s->velocity : s->displacement) x = std::max(x, std::abs(y));
      return x;
    };
    for (const bool velocity : {true, false})
      if (const double x = largest(m.initial, velocity); c.too_big(x))
        fail_from(
            m, c.suspects, [&](const MemberSpec& s) { return c.too_big(largest(s.initial, velocity)); }, "initial", "",
            fmt::format("a grain's initial {} {:.3g} ({}) is {}", velocity ? "velocity" : "displacement", x,
                        m.initial->summary, c.beyond));
  }
}

// The kick's collision force and the chain's frequencies (time_scales).
void check_frequencies(const PrecisionCheck& c, const std::string& eta_key) {
  const MemberSpec& m = c.m;
  // The kick's collision force, eta o^p at its overlap o (m v_i^2 / 2 = eta o^(p+1) / (p+1)).
  auto kick_force_of = [](const MemberSpec& s) {
    const double o = std::pow((s.p + 1) * s.mass_of(0) * s.v_i * s.v_i / (2 * s.eta), 1 / (s.p + 1));
    return s.eta * std::pow(o, s.p);
  };
  const double kick_force = kick_force_of(m);
  const TimeScales ts = time_scales(m);
  if (c.too_big(kick_force) || c.too_big(ts.linear) || c.too_big(ts.kick)) {
    const std::string what =
        c.too_big(kick_force) ? fmt::format("the contact force at the kick eta o^p = {:.3g}", kick_force)
        : c.too_big(ts.linear)
            ? fmt::format("the fastest frequency of the chain (its stiffest mode, losses or drive) = {:.3g}", ts.linear)
            : fmt::format("the frequency of the signal's collision = {:.3g}", ts.kick);
    auto fails = [&](const MemberSpec& s) {
      const TimeScales t = time_scales(s);
      return c.too_big(kick_force_of(s)) || c.too_big(t.linear) || c.too_big(t.kick);
    };
    c.refuse(fails, eta_key, m.eta, fmt::format("makes {}, {}", what, c.beyond));
  }
}

}  // namespace

void check_physics(const MemberSpec& m, std::size_t index, bool swept, const std::string& eta_key, const KeyText& text,
                   const Suspects& suspects) {
  const PrecisionCheck c(m, text, suspects, swept ? fmt::format(" (member {})", index) : "");
  check_given_values(c, eta_key);
  const double weight = check_weight(c);
  check_signal_energies(c);
  check_frequencies(c, eta_key);
  check_striker(m, c.member, text);
  if (m.profile || m.precompression > 0) return check_static_overlaps(m, c.member);
  const double bottom = m.gravity > 0 ? std::pow(weight / m.eta, 1 / m.p) : 0.0;  // its static overlap
  if (!(bottom < m.diameter))
    fail("chain", "",
         fmt::format("the static chain overlaps itself{}: the bottom contact's overlap (m g N / eta)^(1/p) = {:.4g} is "
                     "not below chain.diameter = {} (chain.mass = {}, chain.gravity = {}, chain.grains = {}, eta = "
                     "{:.6g}, chain.p = {}); lighten or stiffen the chain",
                     c.member, bottom, m.diameter, m.mass, m.gravity, m.grains, m.eta, m.p));
}

// The drives' keys a time scale comes from: each drive's period and ramp ([drive]'s as written,
// a [[drive]] entry's by its place).
template <class Add>
void drive_suspects(const Models& md, const MemberSpec& m, Add& add, std::vector<Suspect>& out) {
  const double t_end = md.t_end;
  for (std::size_t k = 0; k < m.drives.size(); ++k) {
    const DriveSpec& d = m.drives[k];
    auto reset = [t_end, k](double DriveSpec::*key, double value) {
      return [t_end, k, key, value](MemberSpec& c) {
        c.drives[k].*key = value;
        c.drives[k].omega_max = drive_omega_max(c.drives[k], t_end);
      };
    };
    if (md.drive != DriveKind::None) {  // the [drive] table: its keys as written
      add("drive.period", d.period, reset(&DriveSpec::period, 1));
      add("drive.ramp", d.ramp, reset(&DriveSpec::ramp, 0));
      continue;
    }
    const std::string name = fmt::format("drive[{}]", k + 1);
    out.push_back({name + ".period", fmt::format("{}", d.period), d.period, reset(&DriveSpec::period, 1)});
    if (d.ramp != 0) out.push_back({name + ".ramp", fmt::format("{}", d.ramp), d.ramp, reset(&DriveSpec::ramp, 0)});
  }
}

std::vector<Suspect> suspects_of(const Reader& read, const Models& md, const Stiffness& stiffness, const MemberSpec& m,
                                 const KeyText& text) {
  std::vector<Suspect> out;
  auto add = [&](const std::string& key, double value, std::function<void(MemberSpec&)> reset) {
    const std::size_t dot = key.rfind('.');
    if (read.find(key.substr(0, dot), key.substr(dot + 1)))
      out.push_back({key, text(key, value), value, std::move(reset)});
  };
  if (stiffness.has_material)
    out.push_back({"chain.material", "", stiffness.material_b, [](MemberSpec& c) { c.eta = (c.p + 1) * paper::b; }});
  else
    add(stiffness.key(), stiffness.has_b ? m.eta / (m.p + 1) : m.eta,
        [](MemberSpec& c) { c.eta = (c.p + 1) * paper::b; });
  add("chain.p", m.p, [](MemberSpec& c) { c.p = 1.5; });
  add("chain.mass", m.mass, [](MemberSpec& c) { c.mass = 1; });
  add("chain.diameter", m.diameter, [](MemberSpec& c) { c.diameter = 100; });
  if (m.gravity > 0) add("chain.gravity", m.gravity, [](MemberSpec& c) { c.gravity = 1; });
  add("chain.precompression", m.precompression, [](MemberSpec& c) { c.precompression = 0; });
  const LatticeSpec& l = m.lattice;
  add("chain.fput.k1", l.k1, [](MemberSpec& c) { c.lattice.k1 = 1; });
  add("chain.fput.k2", l.k2, [](MemberSpec& c) { c.lattice.k2 = 0; });
  add("chain.fput.k3", l.k3, [](MemberSpec& c) { c.lattice.k3 = 0; });
  add("chain.toda.a", l.a, [](MemberSpec& c) { c.lattice.a = 1; });
  add("chain.toda.b", l.b, [](MemberSpec& c) { c.lattice.b = 1; });
  add("chain.morse.depth", l.depth, [](MemberSpec& c) { c.lattice.depth = 1; });
  add("chain.morse.alpha", l.alpha, [](MemberSpec& c) { c.lattice.alpha = 1; });
  add("chain.lennard_jones.epsilon", l.epsilon, [](MemberSpec& c) { c.lattice.epsilon = 1; });
  add("chain.lennard_jones.spacing", l.spacing, [](MemberSpec& c) { c.lattice.spacing = c.diameter; });
  if (md.has_profile) out.push_back({"chain.profile", "", 1, [](MemberSpec& c) { c.profile = nullptr; }});
  add("kick.v_i", m.v_i, [](MemberSpec& c) { c.v_i = 0; });
  add("striker.velocity", m.striker.velocity, [](MemberSpec& c) { c.striker.velocity = 0; });
  add("striker.mass", m.striker.mass, [](MemberSpec& c) { c.striker.mass = c.mass; });
  add("striker.radius", m.striker.radius, [](MemberSpec& c) { c.striker.radius = c.diameter / 2; });
  // The initial state without one of its parts (the state is rebuilt from the recipe); its
  // magnitude the part's largest value.
  auto largest = [](std::initializer_list<const std::vector<double>*> lists) {
    double x = 0;
    for (const auto* l : lists)
      for (double y : *l) x = std::max(x, std::abs(y));
    return x;
  };
  const InitialRecipe& ir = md.initial;
  auto initial_without = [&](const std::string& key, double x, const std::function<void(InitialRecipe&)>& drop) {
    const std::size_t dot = key.rfind('.');
    const toml::node* v = read.find(key.substr(0, dot), key.substr(dot + 1));
    if (!v) return;
    InitialRecipe r = ir;
    drop(r);
    out.push_back({key, repr(*v), x, [r](MemberSpec& c) { c.initial = make_initial(r, c.grains); }});
  };
  initial_without("initial.velocity", largest({&ir.velocity_values}),
                  [](InitialRecipe& r) { r.velocity_grains.clear(), r.velocity_values.clear(); });
  initial_without("initial.displacement", largest({&ir.displacement_values}),
                  [](InitialRecipe& r) { r.displacement_grains.clear(), r.displacement_values.clear(); });
  initial_without("initial.random", std::max(ir.random_velocity, ir.random_displacement),
                  [](InitialRecipe& r) { r.random = false; });
  initial_without("initial.file", largest({&ir.file_velocity, &ir.file_displacement}),
                  [](InitialRecipe& r) { r.file.clear(), r.file_velocity.clear(), r.file_displacement.clear(); });
  add("damping.onsite", m.damping.onsite, [](MemberSpec& c) {
    c.damping.onsite = 0;
    c.damping.onsite_values = nullptr;
  });
  add("damping.contact", m.damping.contact, [](MemberSpec& c) { c.damping.contact = 0; });
  add("damping.kuwabara_kono", m.damping.kuwabara_kono, [](MemberSpec& c) { c.damping.kuwabara_kono = 0; });
  drive_suspects(md, m, add, out);
  return out;
}

}  // namespace detail
}  // namespace chainsim
