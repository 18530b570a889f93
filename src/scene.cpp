#include "scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <toml.hpp>

namespace chainsim {
namespace {

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why) {
  if (value.empty()) throw SceneError(fmt::format("{}: {}", key, why));
  throw SceneError(fmt::format("{} = {}: {}", key, value, why));
}

// Byte offset of the first invalid UTF-8 sequence, or npos. TOML is UTF-8; checking first also
// keeps malformed bytes away from toml11 3.7.1, whose literal-string parser reads past the end of
// its buffer on them (found by tests/fuzz).
std::size_t invalid_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const int extra = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : -1;
    if (extra < 0 || (extra == 1 && c < 0xC2) || (extra > 0 && i + extra >= s.size())) return i;
    for (int k = 1; k <= extra; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return i;
    i += extra + 1;
  }
  return std::string::npos;
}

std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::string out;
  for (char ch : s)
    if (!(ch == ' ' && !out.empty() && out.back() == ' ')) out += ch;
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::string repr(const toml::value& v) {
  if (v.is_string()) return fmt::format("\"{}\"", v.as_string().str);
  if (v.is_floating()) return fmt::format("{}", v.as_floating());
  if (v.is_integer()) return fmt::format("{}", v.as_integer());
  if (v.is_boolean()) return v.as_boolean() ? "true" : "false";
  if (v.is_array()) {
    std::string out = "[";
    for (const auto& e : v.as_array()) out += (out.size() > 1 ? ", " : "") + repr(e);
    return out + "]";
  }
  return one_line(toml::format(v, 0));
}

std::string type_name(const toml::value& v) {
  if (v.is_string()) return "a string";
  if (v.is_floating() || v.is_integer()) return "a number";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "a list";
  if (v.is_table()) return "a table";
  return "a date or time";
}

// Reads one key of the scene, remembering which keys were consumed (the rest are unknown).
class Reader {
 public:
  explicit Reader(const toml::value& root) : root_(root) {}

  const toml::value* find(const std::string& section, const std::string& key) const {
    const toml::value* t = table(section);
    if (!t) return nullptr;
    const auto& tab = t->as_table();
    auto it = tab.find(key);
    return it == tab.end() ? nullptr : &it->second;
  }
  const toml::value* table(const std::string& section) const {
    const toml::value* t = &root_;
    std::stringstream path(section);
    for (std::string part; std::getline(path, part, '.');) {
      if (!t->is_table()) return nullptr;
      auto it = t->as_table().find(part);
      if (it == t->as_table().end()) return nullptr;
      t = &it->second;
    }
    return t->is_table() ? t : nullptr;
  }

  double number(const std::string& section, const std::string& key, double fallback) {
    const toml::value* v = find(section, key);
    if (!v) return fallback;
    return as_number(section + "." + key, *v);
  }
  bool boolean(const std::string& section, const std::string& key, bool fallback) {
    const toml::value* v = find(section, key);
    if (!v) return fallback;
    if (!v->is_boolean()) fail(section + "." + key, repr(*v), "must be true or false, not " + type_name(*v));
    return v->as_boolean();
  }
  std::string string(const std::string& section, const std::string& key, const std::string& fallback) {
    const toml::value* v = find(section, key);
    if (!v) return fallback;
    if (!v->is_string()) fail(section + "." + key, repr(*v), "must be a string, not " + type_name(*v));
    return v->as_string().str;
  }

  static double as_number(const std::string& name, const toml::value& v) {
    if (v.is_floating()) return v.as_floating();
    if (v.is_integer()) return double(v.as_integer());
    fail(name, repr(v), "must be a number, not " + type_name(v));
  }

 private:
  const toml::value& root_;
};

// The keys each section admits; anything else is an error naming the key.
const std::map<std::string, std::set<std::string>>& known_keys() {
  static const std::map<std::string, std::set<std::string>> keys = {
      {"", {"chain", "kick", "integrator", "run", "observe", "output"}},
      {"chain", {"grains", "diameter", "mass", "b", "eta", "p", "gravity", "material"}},
      {"chain.material", {"radius", "young", "poisson"}},
      {"kick", {"v_i"}},
      {"integrator", {"method", "dt", "precision", "accuracy"}},
      {"run", {"t_end", "sample_every", "active_window", "fused_host_kernel", "team_scratch", "window_margin", "window_tolerance",
               "max_members", "max_energy_drift", "checkpoint_every", "checkpoint_wall_seconds"}},
      {"observe", {"leading_peak", "energy", "front", "pulse", "snapshots", "peak_threshold"}},
      {"output", {"path"}},
  };
  return keys;
}

void reject_unknown(const toml::value& v, const std::string& section) {
  const auto& keys = known_keys();
  auto allowed = keys.find(section);
  for (const auto& [k, sub] : v.as_table()) {
    const std::string name = section.empty() ? k : section + "." + k;
    if (allowed == keys.end() || !allowed->second.count(k))
      fail(name, "", section.empty() ? "unknown section" : "unknown key in [" + section + "]");
    if (keys.count(name)) {
      if (!sub.is_table()) fail(name, repr(sub), "must be a table ([" + name + "])");
      reject_unknown(sub, name);
    }
  }
}

// A sweepable key: a number, a list, or { log = [a, b], count = n } / { linear = [a, b], count = n }.
std::vector<toml::value> sweep_values(const std::string& name, const toml::value& v) {
  if (v.is_array()) {
    if (v.as_array().empty()) fail(name, repr(v), "an empty list sweeps nothing");
    for (const auto& e : v.as_array())
      if (e.is_array() || e.is_table()) fail(name, repr(v), "a sweep list holds plain values");
    return std::vector<toml::value>(v.as_array().begin(), v.as_array().end());
  }
  if (!v.is_table()) return {v};
  const auto& t = v.as_table();
  const bool log = t.count("log"), linear = t.count("linear");
  if (log == linear || !t.count("count") || t.size() != 2)
    fail(name, repr(v), "a range is { log = [a, b], count = n } or { linear = [a, b], count = n }");
  const toml::value& ends = t.at(log ? "log" : "linear");
  if (!ends.is_array() || ends.as_array().size() != 2)
    fail(name, repr(v), "a range needs two end points [a, b]");
  const double a = Reader::as_number(name, ends.as_array()[0]);
  const double b = Reader::as_number(name, ends.as_array()[1]);
  const toml::value& cv = t.at("count");
  if (!cv.is_integer() || cv.as_integer() < 1 || cv.as_integer() > 1000000)
    fail(name, repr(v), "count must be an integer from 1 to 1000000");
  const long n = long(cv.as_integer());
  if (log && !(a > 0 && b > 0)) fail(name, repr(v), "a log range needs positive end points");
  std::vector<toml::value> out;
  for (long k = 0; k < n; ++k) {
    const double f = n == 1 ? 0.0 : double(k) / double(n - 1);
    double x = log ? std::exp(std::log(a) + f * (std::log(b) - std::log(a))) : a + f * (b - a);
    if (k == n - 1 && n > 1) x = b;  // end points exact
    if (k == 0) x = a;
    out.emplace_back(x);
  }
  return out;
}

// Sweepable keys in expansion order: the first varies slowest, the last fastest.
struct Axis {
  std::string section, key;
  std::function<void(MemberSpec&, const std::string& name, const toml::value&)> apply;
};

double positive(const std::string& name, const toml::value& v) {
  const double x = Reader::as_number(name, v);
  if (!(x > 0) || !std::isfinite(x)) fail(name, repr(v), "must be a finite number > 0");
  return x;
}
double non_negative(const std::string& name, const toml::value& v) {
  const double x = Reader::as_number(name, v);
  if (!(x >= 0) || !std::isfinite(x)) fail(name, repr(v), "must be a finite number >= 0");
  return x;
}

const std::vector<Axis>& axes() {
  static const std::vector<Axis> list = {
      {"chain", "grains",
       [](MemberSpec& m, const std::string& n, const toml::value& v) {
         const double x = Reader::as_number(n, v);
         if (x != std::floor(x)) fail(n, repr(v), "must be a whole number of grains");
         if (x < 2) fail(n, repr(v), "a chain needs at least 2 grains");
         if (x > 1e8) fail(n, repr(v), "more than 1e8 grains per chain is not supported");
         m.grains = int(x);
       }},
      {"chain", "diameter", [](MemberSpec& m, const std::string& n, const toml::value& v) { m.diameter = positive(n, v); }},
      {"chain", "mass", [](MemberSpec& m, const std::string& n, const toml::value& v) { m.mass = positive(n, v); }},
      {"chain", "p", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         m.p = positive(n, v);
         if (m.p > 20) fail(n, repr(v), "contact exponents above 20 are not supported");
       }},
      {"chain", "b", [](MemberSpec& m, const std::string& n, const toml::value& v) { m.eta = positive(n, v); }},
      {"chain", "eta", [](MemberSpec& m, const std::string& n, const toml::value& v) { m.eta = positive(n, v); }},
      {"chain", "gravity", [](MemberSpec& m, const std::string& n, const toml::value& v) { m.gravity = non_negative(n, v); }},
      {"kick", "v_i", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         m.v_i = non_negative(n, v);
       }},
      {"integrator", "method", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         if (!v.is_string()) fail(n, repr(v), "must be a string: \"gear4\", \"gear6\" or \"verlet\"");
         const std::string s = v.as_string().str;
         if (s != "gear4" && s != "gear6" && s != "verlet")
           fail(n, repr(v), "unknown method (gear4, gear6, verlet)");
         m.method = s;
       }},
      {"integrator", "precision", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         if (!v.is_string() || (v.as_string().str != "double" && v.as_string().str != "float"))
           fail(n, repr(v), "must be \"double\" or \"float\"");
         m.precision = v.as_string().str == "float" ? Precision::Float : Precision::Double;
       }},
      {"integrator", "dt", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         if (v.is_string() && v.as_string().str == "auto") {
           m.auto_dt = true;
           return;
         }
         if (v.is_string()) fail(n, repr(v), "must be a number or \"auto\"");
         m.dt = positive(n, v);
       }},
      {"integrator", "accuracy", [](MemberSpec& m, const std::string& n, const toml::value& v) {
         m.accuracy = positive(n, v);
         if (m.accuracy >= 1) fail(n, repr(v), "a relative accuracy must be < 1");
       }},
  };
  return list;
}

void set_override(toml::value& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    fail("--set", "\"" + assignment + "\"", "expected key=value, e.g. kick.v_i=[0.01,6]");
  const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  toml::value value;
  try {
    std::istringstream in("value = " + text);
    value = toml::parse(in, "--set").as_table().at("value");
  } catch (const std::exception&) {
    value = toml::value(text);  // a bare word: a string (e.g. output.path=out/a.h5)
  }
  toml::value* t = &root;
  std::stringstream path(key);
  std::vector<std::string> parts;
  for (std::string part; std::getline(path, part, '.');) parts.push_back(part);
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    auto& tab = t->as_table();
    if (!tab.count(parts[i])) tab[parts[i]] = toml::table{};
    t = &tab[parts[i]];
    if (!t->is_table()) fail(key, text, "--set: " + parts[i] + " is not a table");
  }
  t->as_table()[parts.back()] = value;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& origin,
                  const std::vector<std::string>& overrides) {
  if (const std::size_t bad = invalid_utf8(text); bad != std::string::npos)
    throw SceneError(fmt::format("{}: not valid UTF-8 (byte {}); a scene file is UTF-8 text", origin, bad));
  for (const auto& o : overrides)
    if (invalid_utf8(o) != std::string::npos) throw SceneError("--set: not valid UTF-8");
  toml::value root;
  try {
    std::istringstream in(text);
    root = toml::parse(in, origin);
  } catch (const toml::syntax_error& e) {
    throw SceneError(fmt::format("{}: not valid TOML: {}", origin, one_line(e.what())));
  } catch (const std::exception& e) {
    throw SceneError(fmt::format("{}: cannot read scene: {}", origin, one_line(e.what())));
  }
  for (const auto& o : overrides) set_override(root, o);
  reject_unknown(root, "");

  Reader read(root);
  Scene scene;
  scene.text = text;
  for (const auto& o : overrides) scene.text += "\n# --set " + o;

  // Stiffness: exactly one of b, eta, [chain.material].
  const bool has_b = read.find("chain", "b"), has_eta = read.find("chain", "eta"),
             has_material = read.find("chain", "material");
  if (int(has_b) + int(has_eta) + int(has_material) > 1)
    fail("chain", "", "give only one of b, eta and [chain.material]");

  // The sweep axes, in the fixed expansion order.
  std::vector<std::pair<const Axis*, std::vector<toml::value>>> sweeps;
  for (const Axis& axis : axes()) {
    const toml::value* v = read.find(axis.section, axis.key);
    if (!v) continue;
    sweeps.emplace_back(&axis, sweep_values(axis.section + "." + axis.key, *v));
    if (sweeps.back().second.size() > 1) scene.swept.push_back(axis.section + "." + axis.key);
  }
  if (!read.find("kick", "v_i")) fail("kick.v_i", "", "missing: the kick velocity of the top grain");
  if (!read.find("integrator", "dt")) fail("integrator.dt", "", "missing: the time step");

  scene.run.max_members = long(read.number("run", "max_members", double(scene.run.max_members)));
  if (scene.run.max_members < 1) fail("run.max_members", std::to_string(scene.run.max_members), "must be >= 1");
  double count = 1;
  for (const auto& s : sweeps) count *= double(s.second.size());
  if (count > double(scene.run.max_members))
    fail("run.max_members", std::to_string(scene.run.max_members),
         fmt::format("the sweeps make {} members; raise run.max_members to run them", count));

  // Material (paper Eq. 2-3, equal spheres): b = (2 / 5D) sqrt(R / 2), D = (3/2)(1 - s^2)/E.
  double material_b = 0;
  if (has_material) {
    const double radius = read.number("chain.material", "radius", NAN);
    const double young = read.number("chain.material", "young", NAN);
    const double poisson = read.number("chain.material", "poisson", NAN);
    if (!(radius > 0)) fail("chain.material.radius", fmt::format("{}", radius), "must be > 0");
    if (!(young > 0)) fail("chain.material.young", fmt::format("{}", young), "must be > 0");
    if (!(poisson > -1 && poisson < 0.5)) fail("chain.material.poisson", fmt::format("{}", poisson), "must lie in (-1, 0.5)");
    const double D = 1.5 * (1 - poisson * poisson) / young;
    material_b = 2.0 / (5.0 * D) * std::sqrt(radius / 2.0);
  }

  // Cartesian product, last axis fastest.
  std::vector<std::size_t> index(sweeps.size(), 0);
  for (long n = 0; n < long(count); ++n) {
    MemberSpec m;
    bool eta_given = false;
    for (std::size_t a = 0; a < sweeps.size(); ++a) {
      const Axis& axis = *sweeps[a].first;
      axis.apply(m, axis.section + "." + axis.key, sweeps[a].second[index[a]]);
      if (axis.key == "eta") eta_given = true;
    }
    if (has_material) {
      if (m.p != 1.5) fail("chain.material", "", "the Hertz material law needs chain.p = 1.5");
      m.eta = 2.5 * material_b;
    } else if (!eta_given) {
      // V = b delta^(p+1), so f = (p + 1) b delta^p: eta = 5b/2 for Hertz (paper, after Eq. 3).
      const double b = has_b ? m.eta : 5657.0;
      m.eta = (m.p + 1.0) * b;
    }
    if (m.auto_dt) m.dt = auto_time_step(m);
    const TimeScales ts = time_scales(m);
    const double omega_dt = std::max(ts.linear, ts.kick) * m.dt;
    if (omega_dt > 1 && scene.warnings.size() < 5)  // Gear4 goes unstable near omega dt = 0.85
      scene.warnings.push_back(fmt::format("integrator.dt = {}: omega dt = {:.2g} for member {} (v_i = {}, p = {}); "
                                           "expect it to be stopped as unstable (dt = \"auto\" picks a stable one)",
                                           m.dt, omega_dt, scene.members.size(), m.v_i, m.p));
    scene.members.push_back(m);
    for (std::size_t a = sweeps.size(); a-- > 0;) {
      if (++index[a] < sweeps[a].second.size()) break;
      index[a] = 0;
    }
  }

  RunSpec& run = scene.run;
  if (!read.find("run", "t_end")) fail("run.t_end", "", "missing: how long to simulate");
  run.t_end = read.number("run", "t_end", 0);
  if (!(run.t_end > 0) || !std::isfinite(run.t_end)) fail("run.t_end", fmt::format("{}", run.t_end), "must be a finite number > 0");
  run.sample_every = read.number("run", "sample_every", run.t_end / 100);
  if (!(run.sample_every > 0) || run.sample_every > run.t_end)
    fail("run.sample_every", fmt::format("{}", run.sample_every), "must be > 0 and at most run.t_end");
  if (run.t_end / run.sample_every > 1e6)
    fail("run.sample_every", fmt::format("{}", run.sample_every), "more than 1e6 samples");
  run.active_window = read.boolean("run", "active_window", run.active_window);
  run.fused_host_kernel = read.boolean("run", "fused_host_kernel", run.fused_host_kernel);
  run.team_scratch = read.string("run", "team_scratch", run.team_scratch);
  if (run.team_scratch != "auto" && run.team_scratch != "on" && run.team_scratch != "off")
    fail("run.team_scratch", "\"" + run.team_scratch + "\"", "must be \"auto\", \"on\" or \"off\"");
  const double margin = read.number("run", "window_margin", run.window_margin);
  if (!(margin >= 1 && margin <= 1e6) || margin != std::floor(margin))
    fail("run.window_margin", fmt::format("{}", margin), "must be a whole number of grains >= 1");
  run.window_margin = int(margin);
  run.window_tolerance = read.number("run", "window_tolerance", run.window_tolerance);
  if (!(run.window_tolerance > 0 && run.window_tolerance < 1))
    fail("run.window_tolerance", fmt::format("{}", run.window_tolerance), "must lie in (0, 1)");
  run.max_energy_drift = read.number("run", "max_energy_drift", run.max_energy_drift);
  if (!(run.max_energy_drift > 0)) fail("run.max_energy_drift", fmt::format("{}", run.max_energy_drift), "must be > 0");
  run.checkpoint_every = read.number("run", "checkpoint_every", run.checkpoint_every);
  if (!(run.checkpoint_every >= 0)) fail("run.checkpoint_every", fmt::format("{}", run.checkpoint_every), "must be >= 0 (0: off)");
  run.checkpoint_wall_seconds = read.number("run", "checkpoint_wall_seconds", run.checkpoint_wall_seconds);
  if (!(run.checkpoint_wall_seconds >= 0))
    fail("run.checkpoint_wall_seconds", fmt::format("{}", run.checkpoint_wall_seconds), "must be >= 0 (0: off)");
  for (auto& m : scene.members)
    if (m.auto_dt) m.dt = std::min(m.dt, energy_time_step(m, run.t_end, run.max_energy_drift));
  for (const auto& m : scene.members)
    if (m.dt >= run.t_end)
      fail("integrator.dt", fmt::format("{}", m.dt), fmt::format("must be smaller than run.t_end = {}", run.t_end));

  ObserveSpec& obs = scene.observe;
  obs.leading_peak = read.boolean("observe", "leading_peak", obs.leading_peak);
  obs.energy = read.boolean("observe", "energy", obs.energy);
  obs.front = read.boolean("observe", "front", obs.front);
  obs.pulse = read.boolean("observe", "pulse", obs.pulse);
  obs.peak_threshold = read.number("observe", "peak_threshold", obs.peak_threshold);
  if (!(obs.peak_threshold > 0 && obs.peak_threshold < 1))
    fail("observe.peak_threshold", fmt::format("{}", obs.peak_threshold), "must lie in (0, 1)");
  if (const toml::value* snaps = read.find("observe", "snapshots")) {
    if (!snaps->is_array()) fail("observe.snapshots", repr(*snaps), "must be a list of times");
    for (const auto& t : snaps->as_array()) {
      const double x = Reader::as_number("observe.snapshots", t);
      if (!(x >= 0) || !std::isfinite(x))
        fail("observe.snapshots", repr(*snaps), fmt::format("time {} must be finite and >= 0", x));
      if (x > run.t_end)  // e.g. --set run.t_end shortened a scene: not an error, but say so
        scene.warnings.push_back(fmt::format("observe.snapshots: t = {} lies beyond run.t_end = {}, skipped", x, run.t_end));
      else
        obs.snapshots.push_back(x);
    }
  }

  scene.output_path = read.string("output", "path", "");
  return scene;
}

TimeScales time_scales(const MemberSpec& m) {
  const double p = m.p, eta = m.eta, mass = m.mass;
  auto omega = [&](double overlap) { return overlap > 0 ? 2 * std::sqrt(p * eta * std::pow(overlap, p - 1) / mass) : 0.0; };
  TimeScales t;
  // Linear waves: the stiffest static contact (the deepest for p >= 1, the top one for p < 1).
  if (m.gravity > 0) t.linear = omega(std::pow(mass * m.gravity * (p >= 1 ? m.grains : 1) / eta, 1 / p));
  // The kick: a two-grain collision, m v^2 / 2 = eta o^(p+1) / (p+1); it only sets a scale of
  // its own when it is nonlinear, o beyond the top's static overlap (paper Eq. 9 against Eq. 7).
  const double o = std::pow((p + 1) * mass * m.v_i * m.v_i / (2 * eta), 1 / (p + 1));
  const double top = m.gravity > 0 ? std::pow(mass * m.gravity / eta, 1 / p) : 0.0;
  if (m.v_i > 0 && o > top) t.kick = omega(o);
  return t;
}

double auto_time_step(const MemberSpec& m) {
  const TimeScales t = time_scales(m);
  if (!(t.linear > 0 || t.kick > 0) || !std::isfinite(t.linear + t.kick))
    fail("integrator.dt", "\"auto\"", "needs a time scale: a kick (v_i > 0) or gravity");
  // Peak error ~ c (omega dt)^q, measured per method on the weak-kick (linear) and the v_i = 1e3
  // (kick) cases; C = 0.8 c^(-1/q) (verlet's linear 0.6: a strong pulse
  // in a precompressed chain, v_i = 6, needs it). gear6 loses its fifth order when contacts open (v_i >~ 1).
  struct Fit { double C, q; };
  Fit linear{0.8 * 5.1, 4}, kick{0.8 * 1.5, 4};
  if (m.method == "gear6") linear = {0.8 * 7.8, 5}, kick = {0.8 * 0.43, 4};
  if (m.method == "verlet") linear = {0.6 * 5.4, 2}, kick = {0.8 * 18, 2};
  auto step = [&](double omega, Fit f) {
    return omega > 0 ? std::min(0.5, f.C * std::pow(m.accuracy, 1 / f.q)) / omega : HUGE_VAL;
  };
  return std::min(step(t.linear, linear), step(t.kick, kick));
}

double energy_time_step(const MemberSpec& m, double t_end, double max_energy_drift) {
  // Measured on a 2-grain chain (p 1.01, v_i 1e-6: both modes fully excited, the worst case)
  // at dt 2e-3 .. 2.5e-4: |drift| grows linearly in time at c omega (omega dt)^5, gear4 c =
  // 6.5e-3, gear6 1.4e-3. Long chains excite the top mode far less (paper-fig2 at the accuracy
  // step drifted 1.6e-4 where this predicts 1e-1), so the bound costs them steps it need not.
  if (m.method == "verlet") return HUGE_VAL;  // symplectic: bounded energy error, no drift
  const double omega = time_scales(m).linear;
  if (!(omega > 0) || !(t_end > 0)) return HUGE_VAL;
  const double c = m.method == "gear6" ? 1.4e-3 : 6.5e-3;
  return std::pow(0.25 * max_energy_drift / (c * omega * t_end), 0.2) / omega;
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(fmt::format("{}: cannot open scene file", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_scene(buffer.str(), path, overrides);
}

std::vector<double> sample_times(const Scene& scene) {
  const RunSpec& run = scene.run;
  std::vector<double> times;
  const long n = long(std::floor(run.t_end / run.sample_every * (1 + 1e-12)));
  for (long k = 1; k <= n; ++k) times.push_back(double(k) * run.sample_every);
  times.insert(times.end(), scene.observe.snapshots.begin(), scene.observe.snapshots.end());
  times.push_back(run.t_end);
  std::sort(times.begin(), times.end());
  std::vector<double> unique;
  for (double t : times)
    if (t > 0 && (unique.empty() || t - unique.back() > 1e-12 * run.t_end)) unique.push_back(t);
  if (unique.empty() || unique.back() < run.t_end) unique.push_back(run.t_end);
  return unique;
}

}  // namespace chainsim
