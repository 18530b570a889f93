// [chain.profile]: grains that differ, read into a recipe (model/profile.hpp makes the grains).
#include <fmt/format.h>

#include <cmath>
#include <map>

#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {
namespace {

// [chain.profile] radius = { taper | linear | pattern | list }.
void read_profile_radius(const Reader& read, ProfileRecipe& r) {
  const toml::table* t = read.table("chain.profile.radius");
  if (!t) return;
  const std::string name = "chain.profile.radius";
  if (t->size() != 1)
    fail(name, repr(*read.find("chain.profile", "radius")),
         "give one of { taper = q }, { linear = [top, bottom] }, { pattern = [...] }, { list = [...] }");
  using R = ProfileRecipe::Radius;
  if (t->contains("taper")) r.radius = R::Taper;  // q is a sweep axis
  if (const toml::node* v = t->get("linear")) {
    r.radius = R::Linear, r.radius_values = number_list(name + ".linear", *v, true);
    if (r.radius_values.size() != 2) fail(name + ".linear", repr(*v), "needs two radii [top, bottom]");
  }
  if (const toml::node* v = t->get("pattern"))
    r.radius = R::Pattern, r.radius_values = number_list(name + ".pattern", *v, true);
  if (const toml::node* v = t->get("list")) r.radius = R::List, r.radius_values = number_list(name + ".list", *v, true);
}

// [chain.profile] mass = "from_radius" | "uniform" | { pattern = [...] } | { list = [...] }.
void read_profile_mass(const Reader& read, ProfileRecipe& r) {
  const toml::node* v = read.find("chain.profile", "mass");
  if (!v) return;
  const std::string name = "chain.profile.mass";
  const char* forms = "must be \"from_radius\", \"uniform\", { pattern = [...] } or { list = [...] }";
  using M = ProfileRecipe::Mass;
  if (const auto* s = v->as_string()) {
    if (s->get() != "from_radius" && s->get() != "uniform") fail(name, repr(*v), forms);
    r.mass = s->get() == "uniform" ? M::Uniform : M::FromRadius;
    return;
  }
  const toml::table* t = v->as_table();
  if (!t || t->size() != 1 || !(t->contains("pattern") || t->contains("list"))) fail(name, repr(*v), forms);
  const bool pattern = t->contains("pattern");
  r.mass = pattern ? M::Pattern : M::List;
  r.mass_values = number_list(name + (pattern ? ".pattern" : ".list"), *t->get(pattern ? "pattern" : "list"), true);
}

// [chain.profile] impurities and random.
void read_profile_extras(const Reader& read, ProfileRecipe& r) {
  if (const toml::node* list = read.find("chain.profile", "impurities"); list && list->is_array()) {
    const std::string s = "chain.profile.impurities";
    if (list->as_array()->empty()) fail(s, "[]", "an empty list of impurities: give [{ grain = g, mass = m }, ...]");
    std::map<long long, std::size_t> seen;
    for (const auto& e : *list->as_array()) {
      const toml::table& t = *e.as_table();  // checked by reject_unknown
      const toml::node* g = t.get("grain");
      if (!g) fail(s, repr(e), "an impurity needs its grain (1 = the top)");
      const double x = Reader::as_number(s + ".grain", *g);
      if (!(x >= 1 && x <= 1e8) || x != std::floor(x))
        fail(s + ".grain", repr(*g), "is not a grain number: grains are numbered from 1 (the top)");
      ProfileRecipe::Impurity imp;
      imp.grain = static_cast<long long>(x);
      if (!seen.emplace(imp.grain, r.impurity_list.size()).second)
        fail(s, repr(*list), fmt::format("grain {} is given twice: give each grain once", imp.grain));
      for (const char* key : {"mass", "radius"})
        if (const toml::node* v = t.get(key)) {
          const double y = Reader::as_number(s + "." + key, *v);
          if (!(y > 0) || !std::isfinite(y)) fail(s + "." + key, repr(*v), "must be a finite number > 0");
          (std::string(key) == "mass" ? imp.mass : imp.radius) = y;
        }
      if (imp.mass == 0 && imp.radius == 0) fail(s, repr(e), "give the impurity's mass, radius or both");
      r.impurity_list.push_back(imp);
    }
  } else if (read.table("chain.profile.impurities")) {
    const std::string s = "chain.profile.impurities";
    const toml::node* grains = read.find(s, "grains");
    if (!grains) fail(s + ".grains", "", "missing: the grains (1 = the top) that carry the impurity");
    r.impurity_grains = grain_list(s + ".grains", *grains);
    if (!read.find(s, "mass") && !read.find(s, "radius")) fail(s, "", "give the impurity's mass, radius or both");
    r.impurity_mass = read.number(s, "mass", 0);
    r.impurity_radius = read.number(s, "radius", 0);
    if (read.find(s, "mass") && (!(r.impurity_mass > 0) || !std::isfinite(r.impurity_mass)))
      fail(s + ".mass", read.text(s, "mass", 0), "must be a finite number > 0");
    if (read.find(s, "radius") && (!(r.impurity_radius > 0) || !std::isfinite(r.impurity_radius)))
      fail(s + ".radius", read.text(s, "radius", 0), "must be a finite number > 0");
  }
  if (read.table("chain.profile.random")) {
    const std::string s = "chain.profile.random";
    const std::string kind = read.string(s, "mass", "");
    if (kind != "lognormal" && kind != "uniform")
      fail(s + ".mass", read.find(s, "mass") ? "\"" + kind + "\"" : "",
           "must be \"lognormal\" (mass exp(width z)) or \"uniform\" (mass (1 + width u), u in [-1, 1])");
    r.random = kind == "lognormal" ? ProfileRecipe::Random::Lognormal : ProfileRecipe::Random::Uniform;
    if (!read.find(s, "width")) fail(s + ".width", "", "missing: the spread of the random masses");
    r.random_width = read.number(s, "width", 0);
    const bool uniform = r.random == ProfileRecipe::Random::Uniform;
    if (!(r.random_width >= 0) || !std::isfinite(r.random_width) || (uniform && !(r.random_width < 1)))
      fail(s + ".width", read.text(s, "width", 0),
           uniform ? "must lie in [0, 1): mass (1 + width u) must stay > 0" : "must be a finite number >= 0");
    r.random_seed = seed_of(read, s);
  }
}

// [chain.profile] file = "PATH": /radius and /mass as lists (each where the file has it).
void read_profile_from_file(const Reader& read, ProfileRecipe& r, const SceneFiles& files) {
  const std::string path = read.string("chain.profile", "file", "");
  const std::string shown_path = "\"" + path + "\"";
  if (path.empty())
    fail("chain.profile.file", shown_path, "must be the path of an HDF5 file with /mass and/or /radius");
  if (!files.profile) fail("chain.profile.file", shown_path, kNoReader);
  ProfileArrays arrays;
  try {
    arrays = files.profile(path);
  } catch (const SceneFileError& e) {
    fail("chain.profile.file", shown_path, e.what());
  }
  r.file = path;
  auto take = [&](const std::vector<double>& values, const char* dataset, const char* key) {
    if (values.empty()) return false;
    if (read.find("chain.profile", key))
      fail("chain.profile.file", shown_path,
           fmt::format("has {} and chain.profile.{} is given too: give one of them", dataset, key));
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!(values[i] > 0) || !std::isfinite(values[i]))
        fail("chain.profile.file", shown_path,
             fmt::format("{}[{}] = {}: must be a finite number > 0", dataset, i, values[i]));
    return true;
  };
  if (take(arrays.radius, "/radius", "radius")) {
    r.radius = ProfileRecipe::Radius::List, r.radius_values = arrays.radius;
    r.radius_list_key = "chain.profile.file = " + shown_path + ": /radius";
  }
  if (take(arrays.mass, "/mass", "mass")) {
    r.mass = ProfileRecipe::Mass::List, r.mass_values = arrays.mass;
    r.mass_list_key = "chain.profile.file = " + shown_path + ": /mass";
  }
}

}  // namespace

void read_profile(const Reader& read, ProfileRecipe& r, const SceneFiles& files) {
  read_profile_radius(read, r);
  read_profile_mass(read, r);
  read_profile_extras(read, r);
  if (read.find("chain.profile", "file")) read_profile_from_file(read, r, files);
}

}  // namespace detail
}  // namespace chainsim
