#include "model/pulsedyn.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>

#include "model/state_file.hpp"
#include "model/toml.hpp"

namespace chainsim {

namespace {

// PULSEDYN's own pi (main.cpp: pi = 3.14159): its force's frequency is 2 * 3.14159 / period.
constexpr double kPulsedynPi = 3.14159;

struct Line {
  std::size_t number = 0;
  std::string text;
  std::vector<std::string> words;
};

class Importer {
 public:
  Importer(const std::string& name) : name_(name) {}

  [[noreturn]] void refuse(const Line& l, const std::string& why) const {
    std::string shown = l.text;
    if (shown.size() > 100) shown = shown.substr(0, 97) + "...";
    throw PulsedynError(fmt::format("{}:{}: {}: {}", name_, l.number, shown, why));
  }
  double number(const Line& l, std::size_t k, const char* what) const {
    if (k >= l.words.size()) refuse(l, fmt::format("missing {}", what));
    std::string_view w = l.words[k];
    if (!w.empty() && w.front() == '+') w.remove_prefix(1);
    double x = 0;
    const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), x);
    if (w.empty() || ec != std::errc() || end != w.data() + w.size() || !std::isfinite(x))
      refuse(l, fmt::format("{} \"{}\" is not a finite number", what, l.words[k]));
    return x;
  }
  long long whole(const Line& l, std::size_t k, const char* what, double lo) const {
    const double x = number(l, k, what);
    if (x != std::floor(x) || x < lo || x > 1e8)
      refuse(l, fmt::format("{} {} must be a whole number >= {}", what, x, lo));
    return static_cast<long long>(x);
  }
  // A particle number (1-based) or "all" (0).
  long long particle(const Line& l, std::size_t k) const {
    if (k < l.words.size() && l.words[k] == "all") return 0;
    return whole(l, k, "the particle", 1);
  }
  void at_most(const Line& l, std::size_t n) const {
    if (l.words.size() > n)
      refuse(l, fmt::format("{} fields after the command: PULSEDYN reads {}", l.words.size() - 1, n - 1));
  }

  std::string name_;
};

struct Force {
  std::string type;
  double amp = 0, t1 = 0, t2 = 0, t3 = 0, ramp = 0;
  const Line* line = nullptr;
  bool operator==(const Force& o) const {
    return type == o.type && amp == o.amp && t1 == o.t1 && t2 == o.t2 && t3 == o.t3 && ramp == o.ramp;
  }
};

// One initial quantity of one grain, as the lines leave it: a value or a random draw.
struct Init {
  bool random = false;
  double value = 0, low = 0, high = 0;
  const Line* line = nullptr;
};

toml::array numbers(const std::vector<double>& xs) {
  toml::array a;
  for (double x : xs) a.push_back(x);
  return a;
}
toml::array integers(const std::vector<long long>& xs) {
  toml::array a;
  for (long long x : xs) a.push_back(static_cast<std::int64_t>(x));
  return a;
}

// What the lines say, PULSEDYN's defaults (main.cpp) where a command is absent.
struct Commands {
  long long size = 100;
  const Line* size_line = nullptr;
  double dt = 0.01;
  long long recsteps = 100, printint = 0;
  std::string method = "gear5", model = "fput";
  double k[3] = {0.2, 0.0, 1.0};
  const Line* model_line = nullptr;
  std::string left = "periodic", right = "periodic";
  std::vector<std::tuple<long long, double, const Line*>> masses, drags;  // (particle or 0 = all, value), in order
  std::vector<std::pair<long long, Force>> forces;
  std::vector<std::tuple<long long, std::string, Init>> inits;  // (particle, pos | vel, what)
  std::optional<std::string> init_file;
  const Line* init_file_line = nullptr;
  const Line* first_init = nullptr;
};

std::vector<Line> command_lines(const std::string& text) {
  std::vector<Line> lines;
  std::size_t number = 0;
  std::istringstream stream(text);
  for (std::string raw; std::getline(stream, raw);) {
    ++number;
    if (!raw.empty() && raw.back() == '\r') raw.pop_back();
    Line l{number, raw, {}};
    std::istringstream words(raw);
    for (std::string w; words >> w;) l.words.push_back(w);
    if (l.words.empty() || l.words[0].front() == '#') continue;  // blank, or a comment
    lines.push_back(std::move(l));
  }
  return lines;
}

void read_model(const Importer& in, const Line& l, Commands& c) {
  in.at_most(l, 5);
  if (l.words.size() < 2) in.refuse(l, "missing the model (fput, toda, morse, lennardjones)");
  c.model = l.words[1];
  if (c.model != "fput" && c.model != "toda" && c.model != "morse" && c.model != "lennardjones")
    in.refuse(l, "unknown model: PULSEDYN knows fput, toda, morse and lennardjones");
  for (std::size_t j = 2; j < l.words.size(); ++j) c.k[j - 2] = in.number(l, j, "a model parameter");
  c.model_line = &l;
}

void read_force(const Importer& in, const Line& l, Commands& c) {
  in.at_most(l, 8);
  if (l.words.size() < 7) in.refuse(l, "a force is: force: PARTICLE|all TYPE AMPLITUDE T1 PERIOD T3 [RAMP]");
  Force f;
  f.type = l.words[2];
  if (f.type != "sine" && f.type != "cosine")
    in.refuse(l, "the force's type must be sine or cosine (PULSEDYN applies no force of any other type)");
  f.amp = in.number(l, 3, "the amplitude");
  f.t1 = in.number(l, 4, "the start t1");
  f.t2 = in.number(l, 5, "the period");
  f.t3 = in.number(l, 6, "the end t3");
  f.ramp = l.words.size() > 7 ? in.number(l, 7, "the ramp") : 0.0;
  f.line = &l;
  c.forces.emplace_back(in.particle(l, 1), f);
}

void read_boundary(const Importer& in, const Line& l, Commands& c) {
  in.at_most(l, 3);
  if (l.words.size() < 3) in.refuse(l, "a boundary is: boundary: left|right fixed|open|periodic");
  const std::string& kind = l.words[2];
  if (kind != "fixed" && kind != "open" && kind != "periodic")
    in.refuse(l, "the boundary must be fixed, open or periodic");
  if (l.words[1] == "left")
    c.left = kind;
  else if (l.words[1] == "right")
    c.right = kind;
  else
    in.refuse(l, "the side must be left or right");
}

void read_init(const Importer& in, const Line& l, Commands& c) {
  if (l.words.size() >= 2 && l.words[1] == "file") {
    in.at_most(l, 3);
    if (l.words.size() < 3) in.refuse(l, "missing the file's name");
    if (c.first_init)
      in.refuse(l,
                "init lines above init: file (PULSEDYN's file overrides them, chainsim's lists override the file): "
                "put them below it");
    if (c.init_file) in.refuse(l, "a second init: file");
    c.init_file = l.words[2];
    c.init_file_line = &l;
    return;
  }
  in.at_most(l, 6);
  const long long p = in.whole(l, 1, "the particle", 1);
  if (l.words.size() < 4) in.refuse(l, "an init is: init: PARTICLE pos|vel|acc VALUE (or random LOW HIGH)");
  const std::string& what = l.words[2];
  if (what != "pos" && what != "vel" && what != "acc") in.refuse(l, "the quantity must be pos, vel or acc");
  Init v;
  v.line = &l;
  if (l.words[3] == "random") {
    v.random = true;
    v.low = in.number(l, 4, "the low end");
    v.high = in.number(l, 5, "the high end");
    if (!(v.low <= v.high)) in.refuse(l, "the low end must not exceed the high end");
  } else {
    in.at_most(l, 4);
    v.value = in.number(l, 3, "the value");
  }
  if (what == "acc" && (v.random || v.value != 0))
    in.refuse(l, "an initial acceleration: chainsim takes the acceleration from the forces of the state");
  if (what == "acc") return;
  if (!c.first_init) c.first_init = &l;
  c.inits.emplace_back(p, what, v);
}

// PULSEDYN's commands, each read into Commands by its line.
using Command = void (*)(const Importer& in, const Line& l, Commands& c);
const std::map<std::string, Command>& commands() {
  static const std::map<std::string, Command> table = {
      {"model:", read_model},
      {"force:", read_force},
      {"dissipation:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 3);
         const double g = in.number(l, 2, "the dissipation");
         if (g < 0) in.refuse(l, "a negative dissipation feeds energy in: chainsim's drag is >= 0");
         c.drags.emplace_back(in.particle(l, 1), g, &l);
       }},
      {"mass:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 3);
         const double m = in.number(l, 2, "the mass");
         if (!(m > 1e-11)) in.refuse(l, "a mass <= 0 (PULSEDYN silently takes 1 there): give a mass > 0");
         c.masses.emplace_back(in.particle(l, 1), m, &l);
       }},
      {"boundary:", read_boundary},
      {"init:", read_init},
      {"recsteps:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 2);
         c.recsteps = in.whole(l, 1, "the number of records", 2);
       }},
      {"systemsize:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 2);
         c.size = in.whole(l, 1, "the system size", 2);
         c.size_line = &l;
       }},
      {"timestep:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 2);
         c.dt = in.number(l, 1, "the time step");
         if (!(c.dt > 0)) in.refuse(l, "the time step must be > 0");
       }},
      {"printint:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 2);
         c.printint = in.whole(l, 1, "the printing interval", 1);
       }},
      {"method:",
       [](const Importer& in, const Line& l, Commands& c) {
         in.at_most(l, 2);
         if (l.words.size() < 2) in.refuse(l, "missing the method (gear5, velocityverlet)");
         c.method = l.words[1];
         if (c.method != "gear5" && c.method != "velocityverlet")
           in.refuse(l, "the method must be gear5 or velocityverlet");
       }},
  };
  return table;
}

void check_particle(const Importer& in, long long p, const Line& l, long long size) {
  if (p > size) in.refuse(l, fmt::format("particle {} beyond the system's {}", p, size));
}

// init: file sets the system size to its rows (a later systemsize: would cut or pad it).
void read_init_file(const Importer& in, Commands& c, toml::table& initial, PulsedynScene& out) {
  StateColumns s;
  try {
    s = read_state_columns(*c.init_file);
  } catch (const StateFileError& e) {
    in.refuse(*c.init_file_line, e.what());
  }
  if (c.size_line && c.size_line->number > c.init_file_line->number && c.size != long(s.position.size()))
    in.refuse(*c.size_line, fmt::format("differs from the {} rows of the init file above it", s.position.size()));
  c.size = long(s.position.size());
  if (c.size < 2) in.refuse(*c.init_file_line, "a chain needs at least 2 particles");
  initial.insert("text_file", *c.init_file);
  for (double a : s.acceleration)
    if (a != 0) {
      out.notes.push_back(
          fmt::format("{}: its acceleration column is not used: chainsim takes the acceleration "
                      "from the forces of the state",
                      *c.init_file));
      break;
    }
}

// Per-particle values from the lines in order, "all" (particle 0) resetting every particle.
std::vector<double> per_particle(const Importer& in, const std::vector<std::tuple<long long, double, const Line*>>& set,
                                 long long size, double fallback) {
  std::vector<double> values(std::size_t(size), fallback);
  for (const auto& [p, x, l] : set) {
    check_particle(in, p, *l, size);
    if (p == 0)
      std::fill(values.begin(), values.end(), x);
    else
      values[std::size_t(p - 1)] = x;
  }
  return values;
}

// [chain]: the grains (the commonest mass, the others impurities), the ends, the potential.
toml::table chain_table(const Importer& in, const Commands& c, const std::vector<double>& mass) {
  toml::table chain;
  const std::size_t n = mass.size();
  std::map<double, std::size_t> count;
  for (double m : mass) ++count[m];
  double base = mass[0];
  for (const auto& [m, k] : count)
    if (k > count[base]) base = m;
  chain.insert("grains", static_cast<std::int64_t>(c.size));
  chain.insert("mass", base);
  chain.insert("gravity", 0.0);
  chain.insert("potential", c.model == "lennardjones" ? "lennard_jones" : c.model);
  toml::array impurities;
  for (std::size_t i = 0; i < n; ++i)
    if (mass[i] != base) impurities.push_back(toml::table{{"grain", std::int64_t(i + 1)}, {"mass", mass[i]}});
  if (!impurities.empty()) chain.insert("profile", toml::table{{"impurities", std::move(impurities)}});

  // The ends: periodic on one side closes the ring (PULSEDYN sets both).
  const bool ring = c.left == "periodic" || c.right == "periodic";
  auto end_of = [&](const std::string& b) {
    return ring ? "periodic" : b == "fixed" ? "wall" : b == "open" ? "free" : "periodic";
  };
  chain.insert("top", end_of(c.left));
  chain.insert("bottom", end_of(c.right));

  // The potential: PULSEDYN's k1, k2, k3 (its defaults 0.2, 0, 1 for every model).
  const double* k = c.k;
  auto need = [&](bool ok, const std::string& why) {
    if (ok) return;
    if (c.model_line) in.refuse(*c.model_line, why);
    throw PulsedynError(fmt::format("{}: {} (PULSEDYN's default model parameters)", in.name_, why));
  };
  if (c.model == "fput") {
    // V = k1 r^2 + k2 r^3 + k3 r^4 there, k1 r^2 / 2 + k2 r^3 / 3 + k3 r^4 / 4 here.
    need(k[0] > 0, "chainsim's FPUT needs k1 > 0 (the harmonic term)");
    chain.insert("fput", toml::table{{"k1", 2 * k[0]}, {"k2", 3 * k[1]}, {"k3", 4 * k[2]}});
  } else if (c.model == "toda") {
    need(k[0] > 0 && k[1] > 0, "Toda's a = k1 and b = k2 must be > 0");
    chain.insert("toda", toml::table{{"a", k[0]}, {"b", k[1]}});
  } else if (c.model == "morse") {
    need(k[0] > 0 && k[1] > 0, "Morse's depth = k1 and alpha = k2 must be > 0");
    chain.insert("morse", toml::table{{"depth", k[0]}, {"alpha", k[1]}});
  } else {
    need(k[0] > 0 && k[1] > 0, "Lennard-Jones's spacing = k1 and epsilon = k2 must be > 0");
    chain.insert("lennard_jones", toml::table{{"epsilon", k[1]}, {"spacing", k[0]}});
  }
  return chain;
}

// Dissipation, an acceleration -gamma v: chainsim's gamma_i = gamma m_i (per_mass), [damping].
void insert_damping(const Importer& in, const Commands& c, const std::vector<Line>& lines, bool verlet,
                    toml::table& root) {
  const std::vector<double> drag = per_particle(in, c.drags, c.size, 0.0);
  const std::size_t n = drag.size();
  const bool any_drag = std::any_of(drag.begin(), drag.end(), [](double g) { return g > 0; });
  if (any_drag && verlet)
    for (const Line& l : lines)
      if (l.words[0] == "dissipation:")
        in.refuse(l, "PULSEDYN's velocityverlet applies no dissipation (nor does chainsim's verlet): use gear5");
  if (!any_drag) return;
  toml::table onsite;
  if (std::all_of(drag.begin(), drag.end(), [&](double g) { return g == drag[0]; })) {
    onsite.insert("per_mass", drag[0]);
  } else {
    std::vector<long long> grains;
    std::vector<double> values;
    for (std::size_t i = 0; i < n; ++i)
      if (drag[i] > 0) grains.push_back(long(i + 1)), values.push_back(drag[i]);
    onsite.insert("grains", integers(grains));
    onsite.insert("per_mass", numbers(values));
  }
  onsite.is_inline(true);
  root.insert("damping", toml::table{{"onsite", std::move(onsite)}});
}

// One PULSEDYN force on the particles it drives, all of one mass: one chainsim drive (its force
// amplitude is the acceleration times that mass). Its phase counts from t = 0 (phase = "absolute"
// where it starts later).
toml::table drive_of(const Importer& in, const Force& f, const std::vector<long long>& particles, double mass,
                     std::size_t n) {
  const Line& l = *f.line;
  if (f.amp < 0) in.refuse(l, "a negative amplitude: chainsim's amplitude is > 0 (its phase cannot shift by pi)");
  if (!(f.t2 > 0)) in.refuse(l, "the period must be > 0");
  if (!(f.t3 > f.t1)) in.refuse(l, "t3 <= t1: the force never acts");
  toml::table drive;
  if (particles.size() == n)
    drive.insert("grains", "all");
  else
    drive.insert("grains", integers(particles));
  drive.insert("amplitude", f.amp * mass);
  // PULSEDYN: amp sin((2 3.14159 / period + ramp t) t); chainsim: sin(2 pi (t / P + rho t^2 / 2)).
  drive.insert("period", f.t2 * M_PI / kPulsedynPi);
  drive.insert("shape", f.type);
  if (f.t1 > 0) {
    drive.insert("phase", "absolute");
    drive.insert("start", f.t1);
  }
  drive.insert("end", f.t3);
  if (f.ramp != 0) drive.insert("ramp", f.ramp / M_PI);
  return drive;
}

// Forces: one per particle (a later line replaces it), an acceleration as the drag is. The
// particles under one force and of one mass make one drive: [drive] where there is one, else
// [[drive]], in the order of their first particles. Returns whether there is any.
bool insert_drive(const Importer& in, const Commands& c, const std::vector<double>& mass, bool verlet,
                  toml::table& root) {
  const std::size_t n = mass.size();
  std::vector<std::optional<Force>> force(n);
  for (const auto& [p, f] : c.forces) {
    check_particle(in, p, *f.line, c.size);
    if (p == 0)
      std::fill(force.begin(), force.end(), f);
    else
      force[std::size_t(p - 1)] = f;
  }
  struct Group {
    const Force* force;
    double mass;
    std::vector<long long> particles;
  };
  std::vector<Group> groups;
  for (std::size_t i = 0; i < n; ++i) {
    if (!force[i] || force[i]->amp == 0) continue;
    const Force& f = *force[i];
    if (verlet) in.refuse(*f.line, "PULSEDYN's velocityverlet applies no force: use gear5");
    auto same = [&](const Group& g) { return *g.force == f && g.mass == mass[i]; };
    auto it = std::find_if(groups.begin(), groups.end(), same);
    if (it == groups.end()) it = groups.insert(groups.end(), Group{&f, mass[i], {}});
    it->particles.push_back(static_cast<long long>(i + 1));
  }
  if (groups.empty()) return false;
  if (groups.size() == 1) {
    root.insert("drive", drive_of(in, *groups[0].force, groups[0].particles, groups[0].mass, n));
    return true;
  }
  toml::array drives;
  for (const Group& g : groups) drives.push_back(drive_of(in, *g.force, g.particles, g.mass, n));
  root.insert("drive", std::move(drives));
  return true;
}

// Initial values: each (particle, quantity) as its last line leaves it; lists, or one random range
// on every grain.
void insert_initial_values(const Importer& in, const Commands& c, toml::table& initial, PulsedynScene& out) {
  const std::size_t n = std::size_t(c.size);
  std::map<std::pair<std::string, long long>, Init> state;
  for (const auto& [p, what, v] : c.inits) {
    check_particle(in, p, *v.line, c.size);
    state[{what, p}] = v;
  }
  for (const char* what : {"pos", "vel"}) {
    std::vector<long long> grains;
    std::vector<double> values;
    const Init* random = nullptr;
    std::size_t randoms = 0;
    for (const auto& [key, v] : state) {
      if (key.first != what) continue;
      if (!v.random) {
        grains.push_back(key.second), values.push_back(v.value);
        continue;
      }
      if (random && (random->low != v.low || random->high != v.high))
        in.refuse(*v.line, fmt::format("random in [{}, {}] where line {} has [{}, {}]: chainsim draws one range on "
                                       "every grain",
                                       v.low, v.high, random->line->number, random->low, random->high));
      random = &v, ++randoms;
    }
    const char* key = std::string(what) == "pos" ? "displacement" : "velocity";
    if (random) {
      if (c.init_file)
        in.refuse(*random->line,
                  "random values beside init: file (PULSEDYN replaces the file's, chainsim adds to "
                  "them)");
      if (randoms != n)
        in.refuse(*random->line, fmt::format("random values on {} of the {} particles: chainsim draws them on every "
                                             "grain",
                                             randoms, n));
      toml::table* r = initial.get_as<toml::table>("random");
      if (!r) r = initial.insert("random", toml::table{{"seed", 0}}).first->second.as_table();
      toml::table range{{"low", random->low}, {"high", random->high}};
      range.is_inline(true);
      r->insert(key, std::move(range));
      out.notes.push_back(
          fmt::format("random {}: chainsim's seeded draw, uniform in [{}, {}) (not PULSEDYN's "
                      "rand() % 100 steps)",
                      key, random->low, random->high));
    }
    if (!grains.empty()) {
      toml::table t{{"grains", integers(grains)}, {"values", numbers(values)}};
      t.is_inline(true);
      initial.insert(key, std::move(t));
    }
  }
  if (toml::table* r = initial.get_as<toml::table>("random")) r->is_inline(true);
}

}  // namespace

PulsedynScene import_pulsedyn(const std::string& text, const std::string& name, const std::string& output) {
  Importer in(name);
  PulsedynScene out;
  const std::vector<Line> lines = command_lines(text);
  Commands c;
  for (const Line& l : lines) {
    const auto command = commands().find(l.words[0]);
    if (command == commands().end())
      in.refuse(l,
                "not a PULSEDYN command (model:, force:, dissipation:, mass:, boundary:, init:, recsteps:, "
                "systemsize:, timestep:, printint:, method:; a comment starts with #)");
    command->second(in, l, c);
  }

  toml::table root, initial;
  if (c.init_file) read_init_file(in, c, initial, out);
  const std::vector<double> mass = per_particle(in, c.masses, c.size, 1.0);
  root.insert("chain", chain_table(in, c, mass));
  const bool verlet = c.method == "velocityverlet";
  insert_damping(in, c, lines, verlet, root);
  const bool driven = insert_drive(in, c, mass, verlet, root);
  insert_initial_values(in, c, initial, out);
  if (!initial.empty())
    root.insert("initial", std::move(initial));
  else if (!driven)
    root.insert("kick", toml::table{{"v_i", 0.0}});  // at rest: nothing moves, as in PULSEDYN

  root.insert("integrator", toml::table{{"method", verlet ? "verlet" : "gear6"}, {"dt", c.dt}});
  // PULSEDYN records every printint steps (default int(1 / dt), 10 where that is 0), recsteps
  // records in all, the first after printint steps: (recsteps - 1) printint steps.
  long long printint = c.printint;
  if (printint == 0) printint = 1 / c.dt >= 1 ? static_cast<long long>(1 / c.dt) : 10;
  const double steps = double(c.recsteps - 1) * double(printint);
  root.insert("run", toml::table{{"t_end", steps * c.dt}, {"sample_every", double(printint) * c.dt}});
  root.insert("observe", toml::table{{"leading_peak", false}, {"energy", true}});
  root.insert("output", toml::table{{"path", output}});
  std::ostringstream s;
  s << toml::toml_formatter(root) << "\n";
  out.toml = s.str();
  return out;
}

}  // namespace chainsim
