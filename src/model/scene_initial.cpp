// [initial]: the state at t = 0 beside the kick, read into a recipe (model/profile.hpp makes it).
#include <fmt/format.h>

#include <cmath>
#include <map>

#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {
namespace {

// [initial] velocity / displacement = { grains = [...], values = [...] }.
void read_initial_list(const Reader& read, const std::string& what, std::vector<long long>& grains,
                       std::vector<double>& values) {
  const std::string s = "initial." + what;
  if (!read.table(s)) return;
  const toml::node* g = read.find(s, "grains");
  const toml::node* v = read.find(s, "values");
  if (!g || !v) fail(s, "", "give both grains (1 = the top) and values");
  grains = grain_list(s + ".grains", *g);
  values = number_list(s + ".values", *v, false);
  if (grains.size() != values.size())
    fail(s, repr(*read.find("initial", what)),
         fmt::format("grains has {} entries and values {}: give one value per grain", grains.size(), values.size()));
  // A grain given twice would take its last value: which one was meant is the user's to say.
  std::map<long long, std::size_t> first;
  for (std::size_t k = 0; k < grains.size(); ++k)
    if (const auto [at, fresh] = first.emplace(grains[k], k); !fresh)
      fail(s + ".grains", repr(*g),
           fmt::format("grain {} is given twice (values {} and {}): give each grain once", grains[k],
                       repr(*v->as_array()->get(at->second)), repr(*v->as_array()->get(k))));
}

// initial.file: the last snapshot of member 0 of a chainsim output (read by the results reader,
// in its child process: a damaged file is a one-line error, not a crash).
void read_initial_file(const Reader& read, InitialRecipe& r, const SceneFiles& files) {
  r.file = read.string("initial", "file", "");
  const std::string shown_path = "\"" + r.file + "\"";
  if (r.file.empty()) fail("initial.file", shown_path, "must be the path of a chainsim output");
  if (!files.last_snapshot) fail("initial.file", shown_path, kNoReader);
  LastSnapshot last;
  try {
    last = files.last_snapshot(r.file);
  } catch (const SceneFileError& e) {
    fail("initial.file", shown_path, e.what());
  }
  if (last.members == 0 || last.snapshots == 0)
    fail("initial.file", shown_path, "holds no snapshots: run it with observe.snapshots = [t]");
  r.file_velocity = std::move(last.velocity);
  r.file_displacement = std::move(last.displacement);
  for (std::size_t i = 0; i < r.file_velocity.size(); ++i)
    if (!std::isfinite(r.file_velocity[i]) || !std::isfinite(r.file_displacement[i]))
      fail("initial.file", shown_path,
           fmt::format(
               "member 0's last snapshot (t = {}) has no finite state at grain {}: did the member stop before it?",
               last.time, i + 1));
}

// initial.text_file: columns of position and velocity (and acceleration, not used), one row per grain.
void read_initial_text(const Reader& read, InitialRecipe& r, std::vector<std::string>& warnings,
                       const SceneFiles& files) {
  r.text_file = read.string("initial", "text_file", "");
  const std::string shown_path = "\"" + r.text_file + "\"";
  if (r.text_file.empty()) fail("initial.text_file", shown_path, "must be the path of a text file of columns");
  if (read.find("initial", "file"))
    fail("initial.text_file", shown_path, "give initial.file or initial.text_file, not both: each is a whole state");
  if (!files.state_columns) fail("initial.text_file", shown_path, kNoReader);
  StateColumns c;
  try {
    c = files.state_columns(r.text_file);
  } catch (const StateFileError& e) {
    fail("initial.text_file", shown_path, e.what());
  }
  r.text_displacement = std::move(c.position);
  r.text_velocity = std::move(c.velocity);
  if (!c.acceleration.empty())
    warnings.push_back(
        fmt::format("initial.text_file = {}: its acceleration column is not used (chainsim takes the "
                    "acceleration from the forces of the state)",
                    shown_path));
}

}  // namespace

InitialRecipe read_initial(const Reader& read, std::vector<std::string>& warnings, const SceneFiles& files) {
  InitialRecipe r;
  if (read.find("initial", "file")) read_initial_file(read, r, files);
  if (read.find("initial", "text_file")) read_initial_text(read, r, warnings, files);
  read_initial_list(read, "velocity", r.velocity_grains, r.velocity_values);
  read_initial_list(read, "displacement", r.displacement_grains, r.displacement_values);
  if (read.table("initial.random")) {
    const std::string s = "initial.random";
    r.random = true;
    // { low = a, high = b }: uniform in [a, b); a number x: uniform in [-x, x]
    auto range = [&](const char* key, bool& given, double& low, double& high) {
      const toml::node* v = read.find(s, key);
      if (!v || !v->is_table()) return false;
      const toml::table& t = *v->as_table();
      const std::string name = s + "." + key;
      if (t.size() != 2 || !t.contains("low") || !t.contains("high"))
        fail(name, repr(*v), "a range is { low = a, high = b } (or a number x: uniform in [-x, x])");
      low = Reader::as_number(name + ".low", *t.get("low"));
      high = Reader::as_number(name + ".high", *t.get("high"));
      if (!std::isfinite(low) || !std::isfinite(high) || !(low <= high))
        fail(name, repr(*v), "needs finite low <= high");
      return given = true;
    };
    if (!range("velocity", r.velocity_range, r.velocity_low, r.velocity_high)) {
      r.random_velocity = read.number(s, "velocity", 0);
      if (!(r.random_velocity >= 0) || !std::isfinite(r.random_velocity))
        fail(s + ".velocity", read.text(s, "velocity", 0), "must be a finite number >= 0 (uniform in [-x, x])");
    }
    if (!range("displacement", r.displacement_range, r.displacement_low, r.displacement_high)) {
      r.random_displacement = read.number(s, "displacement", 0);
      if (!(r.random_displacement >= 0) || !std::isfinite(r.random_displacement))
        fail(s + ".displacement", read.text(s, "displacement", 0), "must be a finite number >= 0 (uniform in [-x, x])");
    }
    r.random_seed = seed_of(read, s);
  }
  return r;
}

}  // namespace detail
}  // namespace chainsim
