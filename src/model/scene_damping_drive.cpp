// [damping] and [drive]: read once for all members, then checked against each member's chain.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "model/chain.hpp"
#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {

bool per_grain_onsite(const toml::node& v) {
  return v.is_table() && !v.as_table()->contains("log") && !v.as_table()->contains("linear");
}

void read_onsite_table(const Reader& read, OnsiteRecipe& r) {
  const toml::node* v = read.find("damping", "onsite");
  if (!v || !per_grain_onsite(*v)) return;
  const std::string name = "damping.onsite";
  const toml::table& t = *v->as_table();
  const char* forms =
      "one gamma per grain is { grains = [...], values = [...] }, { grains = [...], per_mass = [...] } or "
      "{ per_mass = g } (gamma = g times the grain's mass)";
  for (auto&& [k, x] : t)
    if (k.str() != "grains" && k.str() != "values" && k.str() != "per_mass")
      fail(name + "." + std::string(k.str()), "", std::string("unknown key: ") + forms);
  r.present = true;
  r.per_mass = t.contains("per_mass");
  if (t.contains("values") == r.per_mass) fail(name, repr(*v), forms);
  const toml::node& values = *t.get(r.per_mass ? "per_mass" : "values");
  const std::string vname = name + (r.per_mass ? ".per_mass" : ".values");
  if (!t.contains("grains")) {
    if (!r.per_mass || values.is_array()) fail(name, repr(*v), forms);
    const double x = Reader::as_number(vname, values);
    if (!(x >= 0) || !std::isfinite(x)) fail(vname, repr(values), "must be a finite number >= 0");
    r.values = {x};
    return;
  }
  if (read.find("damping", "onsite_grains"))
    fail("damping.onsite_grains", repr(*read.find("damping", "onsite_grains")),
         "damping.onsite names its own grains: give them there only");
  r.grains = grain_list(name + ".grains", *t.get("grains"));
  r.values = number_list(vname, values, false);
  for (std::size_t k = 0; k < r.values.size(); ++k)
    if (!(r.values[k] >= 0)) fail(vname, repr(values), fmt::format("{} must be >= 0", r.values[k]));
  if (r.values.size() != r.grains.size())
    fail(name, repr(*v),
         fmt::format("grains has {} entries and {} {}: give one value per grain", r.grains.size(),
                     r.per_mass ? "per_mass" : "values", r.values.size()));
  std::set<long long> seen;
  for (long long g : r.grains)
    if (!seen.insert(g).second)
      fail(name + ".grains", repr(*t.get("grains")), fmt::format("grain {} is given twice: give each grain once", g));
}

namespace {

// What a drive drives: a force on grains (`grains`: a list, or "all": every grain) or a wall.
DriveKind drive_target(const std::string& name, const toml::node* grains, const toml::node* wall,
                       std::vector<long long>& list) {
  if (bool(grains) == bool(wall))
    fail(name, "",
         "give " + name + ".grains (a force on those grains, or \"all\") or " + name +
             ".wall (\"top\" or \"bottom\": a moving wall), one of the two");
  if (grains) {
    if (!(grains->is_string() && grains->as_string()->get() == "all")) list = grain_list(name + ".grains", *grains);
    return DriveKind::Force;
  }
  if (!wall->is_string()) fail(name + ".wall", repr(*wall), "must be a string, not " + type_name(*wall));
  const std::string w = wall->as_string()->get();
  if (w != "top" && w != "bottom") fail(name + ".wall", repr(*wall), "must be \"top\" or \"bottom\"");
  return w == "top" ? DriveKind::TopWall : DriveKind::BottomWall;
}

// A drive's shape and phase convention: "sine" or "cosine", "start" or "absolute".
void drive_shape(const std::string& name, const toml::node* shape, const toml::node* phase, DriveKind kind,
                 bool& cosine, bool& absolute) {
  auto word = [&](const char* key, const toml::node* v, const char* fallback, const char* a, const char* b) {
    if (!v) return std::string(fallback);
    if (!v->is_string()) fail(name + "." + key, repr(*v), "must be a string, not " + type_name(*v));
    const std::string x = v->as_string()->get();
    if (x != a && x != b) fail(name + "." + key, repr(*v), fmt::format("must be \"{}\" or \"{}\"", a, b));
    return x;
  };
  cosine = word("shape", shape, "sine", "sine", "cosine") == "cosine";
  absolute = word("phase", phase, "start", "start", "absolute") == "absolute";
  if (cosine && kind != DriveKind::Force)
    fail(name + ".shape", "\"cosine\"",
         "a wall driven by a cosine would jump by its amplitude at " + name + ".start: walls take \"sine\"");
}

// One [[drive]] entry's number: one value (a sweep is a single [drive] table's), checked as the
// [drive] table's sweep axes check theirs.
double drive_number(const toml::table& t, const std::string& name, const char* key, double fallback, bool zero_ok,
                    bool any_sign = false) {
  const toml::node* v = t.get(key);
  if (!v) return fallback;
  const std::string full = name + "." + key;
  if (v->is_array() || v->is_table())
    fail(full, repr(*v), "a [[drive]] entry takes one value: sweeps are for a single [drive] table");
  const double x = Reader::as_number(full, *v);
  if (!std::isfinite(x) || (!any_sign && !(zero_ok ? x >= 0 : x > 0)))
    fail(full, repr(*v),
         any_sign  ? "must be a finite number"
         : zero_ok ? "must be a finite number >= 0"
                   : "must be a finite number > 0");
  return x;
}

// The [[drive]] entries, each whole; at most one moving wall per end.
void read_drive_entries(const toml::array& entries, Models& md) {
  int walls[2] = {0, 0};  // the entry (from 1) that moves the top wall, the bottom wall
  for (std::size_t k = 0; k < entries.size(); ++k) {
    Models::DriveEntry e;
    e.name = fmt::format("drive[{}]", k + 1);
    const toml::table& t = *entries.get(k)->as_table();
    DriveSpec& d = e.spec;
    d.kind = drive_target(e.name, t.get("grains"), t.get("wall"), e.grains);
    for (const char* key : {"amplitude", "period"})
      if (!t.get(key)) fail(e.name + "." + key, "", "missing: every [[drive]] entry needs it");
    drive_shape(e.name, t.get("shape"), t.get("phase"), d.kind, d.cosine, d.absolute_phase);
    if (d.wall()) {
      int& first = walls[d.kind == DriveKind::TopWall ? 0 : 1];
      if (first > 0)
        fail(e.name + ".wall", repr(*t.get("wall")),
             fmt::format("drive[{}] moves this wall already: each end takes one moving wall", first));
      first = int(k + 1);
    }
    d.amplitude = drive_number(t, e.name, "amplitude", 0, false);
    d.period = drive_number(t, e.name, "period", 1, false);
    d.start = drive_number(t, e.name, "start", 0, true);
    d.end = drive_number(t, e.name, "end", HUGE_VAL, false);
    d.ramp = drive_number(t, e.name, "ramp", 0, false, true);
    md.drive_entries.push_back(std::move(e));
  }
}

}  // namespace

// [drive] (what it drives, drive.grains: a force; drive.wall: a wall's displacement, and its
// shape; its numbers are sweep axes, checked per member in check_drive) or [[drive]], each entry
// whole (reject_unknown has checked that each is a table of known keys).
void read_drive(const Reader& read, Models& md) {
  md.t_end = read.number("run", "t_end", 0);
  if (const toml::node* all = read.find("", "drive"); all && all->is_array()) {
    read_drive_entries(*all->as_array(), md);
    return;
  }
  if (!read.table("drive")) return;
  md.drive = drive_target("drive", read.find("drive", "grains"), read.find("drive", "wall"), md.drive_grains);
  for (const char* key : {"amplitude", "period"})
    if (!read.find("drive", key)) fail(std::string("drive.") + key, "", "missing: [drive] needs it");
  drive_shape("drive", read.find("drive", "shape"), read.find("drive", "phase"), md.drive, md.drive_cosine,
              md.drive_absolute);
}

namespace {

// [damping] against the rest of the member: what the lossy kernels (a Gear step; power-law
// contacts or lattice bonds) can take, and the grains of damping.onsite_grains in this chain.
// damping.onsite's table for this member: one gamma per grain (times its mass for per_mass), shared
// by the members of one chain length and profile.
void onsite_values(MemberSpec& m, Models& md) {
  const OnsiteRecipe& r = md.onsite;
  if (!r.present) return;
  auto& slot = md.onsite_values[{m.grains, m.profile.get(), m.mass}];
  if (!slot) {
    auto gamma = std::make_shared<std::vector<double>>(std::size_t(m.grains), 0.0);
    auto put = [&](long long grain, double value, const char* key) {
      if (grain > m.grains)
        fail(key, fmt::format("{}", grain), fmt::format("is beyond the chain's {} grains", m.grains));
      (*gamma)[std::size_t(grain - 1)] = r.per_mass ? value * m.mass_of(int(grain - 1)) : value;
    };
    if (!r.grains.empty())
      for (std::size_t k = 0; k < r.grains.size(); ++k) put(r.grains[k], r.values[k], "damping.onsite.grains");
    else if (!md.onsite_grains.empty())
      for (long long g : md.onsite_grains) put(g, r.values[0], "damping.onsite_grains");
    else
      for (int i = 0; i < m.grains; ++i) put(i + 1, r.values[0], "damping.onsite");
    for (std::size_t i = 0; i < gamma->size(); ++i)
      if (!std::isfinite((*gamma)[i]))
        fail("damping.onsite", "", fmt::format("grain {} gets gamma {}: not finite", i + 1, (*gamma)[i]));
    slot = gamma;
  }
  m.damping.onsite_values = slot;
  m.damping.onsite = *std::max_element(slot->begin(), slot->end());
}

}  // namespace

void check_damping(MemberSpec& m, Models& md) {
  onsite_values(m, md);
  const DampingSpec& d = m.damping;
  if (!d.any()) return;
  if (m.method == Method::Verlet)
    fail("integrator.method", "\"verlet\"",
         "velocity Verlet cannot take [damping]'s velocity-dependent forces (its second half kick would need the "
         "force at the new velocity, an implicit step): use \"gear4\" or \"gear6\"");
  const bool lattice = m.lattice.potential != Potential::PowerLaw;
  if (lattice && d.kuwabara_kono > 0)
    fail(
        "damping.kuwabara_kono", fmt::format("{}", d.kuwabara_kono),
        "the Kuwabara-Kono term belongs to Hertz contacts, not to lattice bonds (damping.contact is a bond's dashpot)");
  // On-site drag acts on grains: any end takes it. The top's contact is computed apart (elastic).
  if (m.top != End::Free && (d.contact > 0 || d.kuwabara_kono > 0))
    fail("chain.top", m.top == End::Wall ? "\"wall\"" : "\"periodic\"",
         "damping.contact and damping.kuwabara_kono are built for a free top (a wall's or a ring's closing contact "
         "would stay elastic); damping.onsite takes any end");
  if (!lattice && d.kuwabara_kono > 0 && m.p != 1.5)
    fail("damping.kuwabara_kono", fmt::format("{}", d.kuwabara_kono),
         fmt::format("the Kuwabara-Kono contact is viscoelastic Hertz: it needs chain.p = 1.5 (it is {})", m.p));
  if (md.onsite_grains.empty() || d.onsite_values) return;
  auto& slot = md.onsite_lists[m.grains];
  if (!slot) {
    auto list = std::make_shared<std::vector<int>>();
    for (long long g : md.onsite_grains) {
      if (g > m.grains)
        fail("damping.onsite_grains", fmt::format("{}", g), fmt::format("is beyond the chain's {} grains", m.grains));
      list->push_back(int(g - 1));
    }
    std::sort(list->begin(), list->end());
    list->erase(std::unique(list->begin(), list->end()), list->end());
    slot = list;
  }
  m.damping.onsite_grains = slot;
}

namespace {

// One drive against the rest of the member: its window, the wall it moves, its grains in this chain
// (`grains` 1-based, resolved once per chain length into `lists`).
void check_one_drive(MemberSpec& m, DriveSpec& d, const std::string& name, const std::vector<long long>& grains,
                     std::map<int, std::shared_ptr<const std::vector<int>>>& lists, double t_end) {
  if (!(d.end > d.start))
    fail(name + ".end", fmt::format("{}", d.end), fmt::format("must be after {}.start = {}", name, d.start));
  if (d.kind == DriveKind::TopWall && m.top != End::Wall)
    fail(name + ".wall", "\"top\"", "moves the top wall: it needs chain.top = \"wall\"");
  if (d.kind == DriveKind::BottomWall && m.bottom != End::Wall)
    fail(name + ".wall", "\"bottom\"", "moves the bottom wall: it needs chain.bottom = \"wall\"");
  if (d.wall() && drive_start_phase(d) != 0)
    fail(name + ".phase", "\"absolute\"",
         fmt::format("the wall would jump at {}.start = {}, where its absolute phase is not a whole number of "
                     "cycles: start it there, or take phase = \"start\"",
                     name, d.start));
  d.omega_max = drive_omega_max(d, t_end);
  if (grains.empty()) return;
  auto& slot = lists[m.grains];
  if (!slot) {
    auto list = std::make_shared<std::vector<int>>();
    for (long long g : grains) {
      if (g > m.grains)
        fail(name + ".grains", fmt::format("{}", g), fmt::format("is beyond the chain's {} grains", m.grains));
      list->push_back(int(g - 1));
    }
    std::sort(list->begin(), list->end());
    list->erase(std::unique(list->begin(), list->end()), list->end());
    slot = list;
  }
  d.grains = slot;
}

}  // namespace

// [drive] (its numbers set by the sweep axes on the member's one drive) or [[drive]] against the
// rest of the member.
void check_drive(MemberSpec& m, Models& md) {
  if (md.drive != DriveKind::None) {
    m.drives.resize(1);
    DriveSpec& d = m.drives[0];
    d.kind = md.drive;
    d.cosine = md.drive_cosine;
    d.absolute_phase = md.drive_absolute;
    check_one_drive(m, d, "drive", md.drive_grains, md.drive_lists, md.t_end);
    return;
  }
  m.drives.clear();
  for (Models::DriveEntry& e : md.drive_entries) {
    m.drives.push_back(e.spec);
    check_one_drive(m, m.drives.back(), e.name, e.grains, e.lists, md.t_end);
  }
}

}  // namespace detail
}  // namespace chainsim
