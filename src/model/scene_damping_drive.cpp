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

// [drive]: what it drives (drive.grains: a force; drive.wall: a wall's displacement) and its
// shape; its numbers are sweep axes, checked per member in check_drive.
void read_drive(const Reader& read, Models& md) {
  if (!read.table("drive")) return;
  const toml::node* grains = read.find("drive", "grains");
  const toml::node* wall = read.find("drive", "wall");
  if (bool(grains) == bool(wall))
    fail("drive", "",
         "give drive.grains (a force on those grains, or \"all\") or drive.wall (\"top\" or \"bottom\": a "
         "moving wall), one of the two");
  for (const char* key : {"amplitude", "period"})
    if (!read.find("drive", key)) fail(std::string("drive.") + key, "", "missing: [drive] needs it");
  if (grains) {
    md.drive = DriveKind::Force;
    if (!(grains->is_string() && grains->as_string()->get() == "all"))
      md.drive_grains = grain_list("drive.grains", *grains);
  } else {
    const std::string w = read.string("drive", "wall", "");
    if (w != "top" && w != "bottom") fail("drive.wall", repr(*wall), "must be \"top\" or \"bottom\"");
    md.drive = w == "top" ? DriveKind::TopWall : DriveKind::BottomWall;
  }
  const std::string shape = read.string("drive", "shape", "sine");
  if (shape != "sine" && shape != "cosine") fail("drive.shape", "\"" + shape + "\"", "must be \"sine\" or \"cosine\"");
  md.drive_cosine = shape == "cosine";
  if (md.drive_cosine && md.drive != DriveKind::Force)
    fail("drive.shape", "\"cosine\"",
         "a wall driven by a cosine would jump by its amplitude at drive.start: walls take \"sine\"");
  md.t_end = read.number("run", "t_end", 0);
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

// [drive] against the rest of the member: its window, the wall it moves, its grains in this chain.
void check_drive(MemberSpec& m, Models& md) {
  if (md.drive == DriveKind::None) return;
  DriveSpec& d = m.drive;
  d.kind = md.drive;
  d.cosine = md.drive_cosine;
  if (!(d.end > d.start))
    fail("drive.end", fmt::format("{}", d.end), fmt::format("must be after drive.start = {}", d.start));
  if (d.kind == DriveKind::TopWall && m.top != End::Wall)
    fail("drive.wall", "\"top\"", "moves the top wall: it needs chain.top = \"wall\"");
  if (d.kind == DriveKind::BottomWall && m.bottom != End::Wall)
    fail("drive.wall", "\"bottom\"", "moves the bottom wall: it needs chain.bottom = \"wall\"");
  d.omega_max = drive_omega_max(d, md.t_end);
  if (md.drive_grains.empty()) return;
  auto& slot = md.drive_lists[m.grains];
  if (!slot) {
    auto list = std::make_shared<std::vector<int>>();
    for (long long g : md.drive_grains) {
      if (g > m.grains)
        fail("drive.grains", fmt::format("{}", g), fmt::format("is beyond the chain's {} grains", m.grains));
      list->push_back(int(g - 1));
    }
    std::sort(list->begin(), list->end());
    list->erase(std::unique(list->begin(), list->end()), list->end());
    slot = list;
  }
  d.grains = slot;
}

}  // namespace detail
}  // namespace chainsim
