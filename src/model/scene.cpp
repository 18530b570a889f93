#include "model/scene.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string_view>
#include <tuple>

#include "model/toml.hpp"

#include "model/chain.hpp"
#include "model/profile.hpp"
#include "model/scene_files.hpp"  // the readers of the files a scene names

namespace chainsim {
namespace {

// A scene is a few kB; 1 MiB still holds an explicit 100000-member sweep list. The cap bounds
// the parse (toml++ is linear: ~0.3 s for 1 MiB of list) and the depth of the tree it builds.
constexpr std::size_t kMaxSceneBytes = std::size_t(1) << 20;
// Step counters are int64; 1e15 leaves a margin of 9000 and keeps t = k dt within 2^53 steps.
constexpr double kMaxSteps = 1e15;
// toml++ builds, walks and destroys its tree recursively, and dotted keys (a.a.a... = 1) nest
// tables without the 256 limit: 1 MiB of them is 5e5 levels, ~30 MB of stack (over 256 MB under
// ASan). The parse runs on a thread whose stack is reserved that large (touched pages only).
constexpr std::size_t kParserStack = std::size_t(1) << 30;

// The length of the well-formed UTF-8 sequence at s[i], 0 if there is none (Unicode 15, table
// 3-7: no overlong forms, no surrogates D800..DFFF, nothing above U+10FFFF, none cut short).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto at = [&](std::size_t k) { return k < s.size() ? static_cast<unsigned char>(s[k]) : 0x100u; };
  const unsigned c = at(i);
  if (c < 0x80) return 1;
  unsigned lo = 0x80, hi = 0xBF;  // the range of the second byte
  std::size_t n;
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c >= 0xE0 && c <= 0xEF) n = 3, lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
  else if (c >= 0xF0 && c <= 0xF4) n = 4, lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
  else return 0;
  if (at(i + 1) < lo || at(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (at(i + k) < 0x80 || at(i + k) > 0xBF) return 0;
  return n;
}

// Byte offset of the first byte that is not well-formed UTF-8, or npos. toml++ checks too; this
// names the byte, and covers the bare --set strings that toml++ never sees.
std::size_t invalid_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_length(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

// Control characters and ill-formed bytes escaped, so that a message stays one line of text
// whatever the user wrote.
std::string escaped(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const std::size_t n = utf8_length(s, i);
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c == 0x7F || n == 0) out += fmt::format("\\x{:02X}", c);
    else out.append(s.substr(i, n));
    i += n == 0 ? 1 : n;
  }
  return out;
}

// A value as quoted in a message: one line, at most ~100 bytes (cut on a character boundary).
std::string shown(std::string_view s) {
  std::string out = escaped(s);
  constexpr std::size_t keep = 96;
  if (out.size() <= keep + 24) return out;
  std::size_t cut = keep;
  while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;
  return out.substr(0, cut) + fmt::format("... ({} bytes)", s.size());
}

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why) {
  if (value.empty()) throw SceneError(fmt::format("{}: {}", escaped(key), escaped(why)));
  throw SceneError(fmt::format("{} = {}: {}", escaped(key), shown(value), escaped(why)));
}

// The texts the nodes were parsed from (the scene, each --set), to quote what the user wrote.
class Sources {
 public:
  void add(const toml::node& root, std::string_view text) {
    std::vector<std::size_t> starts{0};
    for (std::size_t i = 0; i < text.size(); ++i)
      if (text[i] == '\n') starts.push_back(i + 1);
    docs_[root.source().path.get()] = {text, std::move(starts)};
  }
  // The literal of a node as written, or "" where it has none (a range's points, a bare --set).
  std::string_view literal(const toml::node& n) const {
    const toml::source_region& r = n.source();
    auto d = docs_.find(r.path.get());
    if (d == docs_.end() || !r.begin || !r.end) return {};
    const std::size_t b = d->second.offset(r.begin), e = d->second.offset(r.end);
    return b < e && e <= d->second.text.size() ? d->second.text.substr(b, e - b) : std::string_view{};
  }
  // The line the position lies on, without its newline.
  std::string_view line(const toml::node& root, toml::source_position p) const {
    auto d = docs_.find(root.source().path.get());
    if (d == docs_.end() || p.line < 1 || p.line > d->second.starts.size()) return {};
    const Doc& doc = d->second;
    const std::size_t b = doc.starts[p.line - 1];
    const std::size_t e = p.line < doc.starts.size() ? doc.starts[p.line] - 1 : doc.text.size();
    return doc.text.substr(b, e - b);
  }

 private:
  struct Doc {
    std::string_view text;
    std::vector<std::size_t> starts;  // byte offset of each line
    // toml++ counts columns in code points, from 1.
    std::size_t offset(toml::source_position p) const {
      if (p.line < 1 || p.line > starts.size()) return text.size() + 1;
      std::size_t i = starts[p.line - 1];
      for (auto col = p.column; col > 1 && i < text.size(); --col)
        for (++i; i < text.size() && (static_cast<unsigned char>(text[i]) & 0xC0) == 0x80;) ++i;
      return i;
    }
  };
  std::map<const std::string*, Doc> docs_;
};

// The parse's sources, for repr() (set while a parse runs, on that parse's own thread).
thread_local const Sources* g_sources = nullptr;

// A literal as one line: a list written across lines keeps single spaces.
std::string one_line(std::string_view s) {
  std::string out;
  for (char ch : s) {
    const bool space = ch == '\n' || ch == '\r' || ch == ' ' || ch == '\t';
    if (space && (out.empty() || out.back() == ' ')) continue;
    out += space ? ' ' : ch;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::string repr(const toml::node& v) {
  if (g_sources)
    if (const std::string_view lit = g_sources->literal(v); !lit.empty() && (!v.is_table() || v.as_table()->is_inline()))
      return one_line(lit);
  if (const auto* s = v.as_string()) return fmt::format("\"{}\"", s->get());
  if (const auto* f = v.as_floating_point()) return fmt::format("{}", f->get());
  if (const auto* i = v.as_integer()) return fmt::format("{}", i->get());
  if (const auto* b = v.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = v.as_array()) {
    std::string out = "[";
    for (const auto& e : *a) {
      out += (out.size() > 1 ? ", " : "") + repr(e);
      if (out.size() > 200) return out + ", ...]";
    }
    return out + "]";
  }
  if (v.is_table()) return "{...}";  // a [table] or dotted keys: not worth quoting (nor formatting: deep ones are huge)
  return "a date or time";
}

std::string type_name(const toml::node& v) {
  if (v.is_string()) return "a string";
  if (v.is_number()) return "a number";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "a list";
  if (v.is_table()) return "a table";
  return "a date or time";
}

std::string joined(const std::vector<std::string_view>& path) {
  std::string out;
  for (auto p : path) out += (out.empty() ? "" : ".") + std::string(p);
  return out;
}

// Whether a decimal literal's mantissa has a digit other than 0 (1e-400 does; 0.0e-400 does not).
bool nonzero_mantissa(std::string_view lit) {
  for (char ch : lit) {
    if (ch == 'e' || ch == 'E') break;
    if (ch >= '1' && ch <= '9') return true;
  }
  return false;
}

// toml++ refuses numbers beyond the int64 and double ranges, but a decimal that underflows comes
// back as 0 (1e-400): refuse it by the key and the text written. Subnormals (down to 4.9e-324)
// are representable, if with fewer digits, and pass. Iterative: dotted keys nest deep.
void check_numbers(const toml::node& root, std::vector<std::string_view> path, const Sources& src) {
  struct Item {
    const toml::node* node;
    std::size_t depth;      // path entries above it
    std::string_view key;   // empty for a list element
  };
  std::vector<Item> todo{{&root, path.size(), {}}};
  while (!todo.empty()) {
    const Item it = todo.back();
    todo.pop_back();
    path.resize(it.depth);
    if (!it.key.empty()) path.push_back(it.key);
    if (const auto* t = it.node->as_table()) {
      for (auto&& [k, v] : *t) todo.push_back({&v, path.size(), k.str()});
    } else if (const auto* a = it.node->as_array()) {
      for (const auto& e : *a) todo.push_back({&e, path.size(), {}});
    } else if (const auto* f = it.node->as_floating_point(); f && f->get() == 0) {
      const std::string_view lit = src.literal(*f);
      if (nonzero_mantissa(lit))
        fail(joined(path), std::string(lit), "underflows to 0: a double holds magnitudes from 4.9e-324 (subnormal) to 1.8e308");
    }
  }
}

// Reads one key of the scene, remembering which keys were consumed (the rest are unknown).
class Reader {
 public:
  explicit Reader(const toml::table& root) : root_(root) {}

  const toml::node* find(const std::string& section, const std::string& key) const {
    const toml::table* t = table(section);
    return t ? t->get(key) : nullptr;
  }
  const toml::table* table(const std::string& section) const {
    const toml::table* t = &root_;
    std::stringstream path(section);
    for (std::string part; std::getline(path, part, '.');) {
      const toml::node* n = t->get(part);
      if (!n || !n->is_table()) return nullptr;
      t = n->as_table();
    }
    return t;
  }

  double number(const std::string& section, const std::string& key, double fallback) const {
    const toml::node* v = find(section, key);
    if (!v) return fallback;
    return as_number(section + "." + key, *v);
  }
  // What the user wrote for a key, or the default's value.
  std::string text(const std::string& section, const std::string& key, double fallback) const {
    const toml::node* v = find(section, key);
    return v ? repr(*v) : fmt::format("{}", fallback);
  }
  // A whole number in [lo, hi], given as an integer or an integral float; checked before the cast.
  long long integer(const std::string& section, const std::string& key, long long fallback, double lo, double hi,
                    const std::string& what) const {
    const toml::node* v = find(section, key);
    if (!v) return fallback;
    const std::string name = section + "." + key;
    const double x = as_number(name, *v);
    if (const auto* i = v->as_integer(); i && double(i->get()) >= lo && double(i->get()) <= hi) return i->get();
    if (!(x >= lo && x <= hi) || x != std::floor(x)) fail(name, repr(*v), what);
    return static_cast<long long>(x);
  }
  bool boolean(const std::string& section, const std::string& key, bool fallback) const {
    const toml::node* v = find(section, key);
    if (!v) return fallback;
    if (!v->is_boolean()) fail(section + "." + key, repr(*v), "must be true or false, not " + type_name(*v));
    return v->as_boolean()->get();
  }
  std::string string(const std::string& section, const std::string& key, const std::string& fallback) const {
    const toml::node* v = find(section, key);
    if (!v) return fallback;
    if (!v->is_string()) fail(section + "." + key, repr(*v), "must be a string, not " + type_name(*v));
    return v->as_string()->get();
  }

  static double as_number(const std::string& name, const toml::node& v) {
    if (const auto* f = v.as_floating_point()) return f->get();
    if (const auto* i = v.as_integer()) return double(i->get());
    fail(name, repr(v), "must be a number, not " + type_name(v));
  }

 private:
  const toml::table& root_;
};

// The keys each section admits; anything else is an error naming the key.
const std::map<std::string, std::set<std::string>>& known_keys() {
  static const std::map<std::string, std::set<std::string>> keys = {
      {"", {"chain", "kick", "striker", "initial", "damping", "drive", "integrator", "run", "observe", "output"}},
      {"chain",
       {"grains", "diameter", "mass", "b", "eta", "p", "gravity", "material", "potential", "top", "bottom",
        "precompression", "fput", "toda", "morse", "lennard_jones", "profile"}},
      {"chain.material", {"radius", "young", "poisson"}},
      {"chain.fput", {"k1", "k2", "k3"}},
      {"chain.toda", {"a", "b"}},
      {"chain.morse", {"depth", "alpha"}},
      {"chain.lennard_jones", {"epsilon", "spacing"}},
      {"chain.profile",
       {"radius", "mass", "impurities", "random", "file"}},  // mass: a string or a table, checked by hand
      {"chain.profile.radius", {"taper", "linear", "pattern", "list"}},
      {"chain.profile.impurities", {"grains", "mass", "radius"}},
      {"chain.profile.random", {"mass", "width", "seed"}},
      {"kick", {"v_i"}},
      {"striker", {"mass", "velocity", "radius"}},
      {"damping", {"onsite", "onsite_grains", "contact", "kuwabara_kono"}},
      {"drive", {"grains", "wall", "amplitude", "period", "shape", "start", "end", "ramp"}},
      {"initial", {"velocity", "displacement", "random", "file", "text_file"}},
      {"initial.velocity", {"grains", "values"}},
      {"initial.displacement", {"grains", "values"}},
      {"initial.random", {"velocity", "displacement", "seed"}},
      {"integrator", {"method", "dt", "precision", "accuracy"}},
      {"run",
       {"t_end", "sample_every", "active_window", "fused_host_kernel", "grain_masses_always", "team_scratch",
        "window_margin", "window_tolerance", "max_members", "max_energy_drift", "checkpoint_every",
        "checkpoint_wall_seconds"}},
      {"observe", {"leading_peak", "energy", "front", "pulse", "snapshots", "peak_threshold"}},
      {"output", {"path"}},
  };
  return keys;
}

// The --set assignments by key, to say where a bad key came from.
using SetKeys = std::vector<std::pair<std::string, std::string>>;

std::string from_set(const SetKeys& sets, const std::string& name) {
  for (const auto& [key, assignment] : sets)
    if (key == name || key.rfind(name + ".", 0) == 0 || name.rfind(key + ".", 0) == 0)
      return " (from --set " + assignment + ")";
  return "";
}

void reject_unknown(const toml::table& t, const std::string& section, const SetKeys& sets) {
  const auto& keys = known_keys();
  auto allowed = keys.find(section);
  for (auto&& [key, sub] : t) {
    const std::string k(key.str());
    const std::string name = section.empty() ? k : section + "." + k;
    if (allowed == keys.end() || !allowed->second.count(k))
      fail(name, "", (section.empty() ? "unknown section" : "unknown key in [" + section + "]") + from_set(sets, name));
    if (name == "chain.profile.impurities" && sub.is_array()) {  // [{ grain, mass, radius }, ...]
      for (const auto& e : *sub.as_array()) {
        if (!e.is_table()) fail(name, repr(sub), "a list of impurities holds tables: [{ grain = 3, mass = 2.0 }, ...]");
        for (auto&& [k2, v2] : *e.as_table())
          if (k2.str() != "grain" && k2.str() != "mass" && k2.str() != "radius")
            fail(name + "." + std::string(k2.str()), "",
                 "unknown key in an impurity (grain, mass, radius)" + from_set(sets, name));
      }
      continue;
    }
    if (keys.count(name)) {
      if (!sub.is_table()) fail(name, repr(sub), "must be a table ([" + name + "])" + from_set(sets, name));
      reject_unknown(*sub.as_table(), name, sets);
    }
  }
}

// One value of a sweep: a node of the scene (its text is the user's) or a point of a range.
struct Value {
  const toml::node* node = nullptr;
  double x = 0;
};

double as_number(const std::string& name, const Value& v) { return v.node ? Reader::as_number(name, *v.node) : v.x; }
std::string repr(const Value& v) { return v.node ? repr(*v.node) : fmt::format("{}", v.x); }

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
  if (!ends.is_array() || ends.as_array()->size() != 2)
    fail(name, repr(v), "a range needs two end points [a, b]");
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

const std::vector<Axis>& axes() {
  static const std::vector<Axis> list = {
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
      {"damping", "onsite",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.onsite = non_negative(n, v); }},
      {"damping", "contact",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.contact = non_negative(n, v); }},
      {"damping", "kuwabara_kono",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.damping.kuwabara_kono = non_negative(n, v); }},
      {"drive", "amplitude",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.drive.amplitude = positive(n, v); }},
      {"drive", "period", [](MemberSpec& m, const std::string& n, const Value& v) { m.drive.period = positive(n, v); }},
      {"drive", "start",
       [](MemberSpec& m, const std::string& n, const Value& v) { m.drive.start = non_negative(n, v); }},
      {"drive", "end", [](MemberSpec& m, const std::string& n, const Value& v) { m.drive.end = positive(n, v); }},
      {"drive", "ramp", [](MemberSpec& m, const std::string& n, const Value& v) { m.drive.ramp = finite(n, v); }},
      {"integrator", "method",
       [](MemberSpec& m, const std::string& n, const Value& v) {
         const std::string* s = string_of(v);
         if (!s) fail(n, repr(v), "must be a string: \"gear4\", \"gear6\" or \"verlet\"");
         if (*s != "gear4" && *s != "gear6" && *s != "verlet")
           fail(n, repr(v), "unknown method (gear4, gear6, verlet)");
         m.method = *s;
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
  return list;
}

// A toml++ parse error as one line naming the key and the text: "run.t_end = 1e400: ...".
[[noreturn]] void parse_failed(const toml::parse_error& e, std::string_view text, const std::string& origin,
                               const std::string& set_key) {
  std::string why(e.description());
  const auto begin = e.source().begin;
  // Numbers toml++ could not hold: it has checked the syntax, so this is the range.
  const std::size_t q = why.find('\'');
  if (why.find("floating-point") != std::string::npos && why.find("could not be interpreted") != std::string::npos &&
      q != std::string::npos)
    why = why.substr(q, why.find('\'', q + 1) - q + 1) + " is out of range: a double holds magnitudes up to 1.8e308";
  else if (why.find("not representable in 64 bits") != std::string::npos && q != std::string::npos)
    why = why.substr(q, why.find('\'', q + 1) - q + 1) +
          " is out of range: integers are 64-bit, -9223372036854775808 to 9223372036854775807";
  auto trim = [](std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
  };
  // The line, to name the key and quote what was written; the last [header] above it, for the
  // key's section (a message's guess: a header-like line in a multi-line string would fool it).
  std::string section;
  std::size_t b = 0;
  for (std::uint32_t l = 1; l < begin.line; ++l) {
    const std::size_t nl = text.find('\n', b);
    if (nl == std::string_view::npos) break;
    const std::string_view header = trim(text.substr(b, nl - b));
    if (!header.empty() && header.front() == '[' && header.find(']') != std::string_view::npos) {
      const std::size_t from = header.find_first_not_of('[');
      section = std::string(trim(header.substr(from, header.find(']') - from)));
    }
    b = nl + 1;
  }
  const std::string_view line = text.substr(b, text.find('\n', b) - b);
  const std::size_t eq = line.find('=');
  if (!set_key.empty()) fail(set_key, std::string(trim(line.substr(std::min(line.size(), std::size_t(8))))), "--set: " + why);
  const std::string where = fmt::format("{}:{}:{}", origin, begin.line, begin.column);
  std::size_t eq_column = 1;  // toml++ counts code points
  for (std::size_t i = 0; i < eq && i < line.size(); ++i) eq_column += (static_cast<unsigned char>(line[i]) & 0xC0) != 0x80;
  if (eq != std::string_view::npos && line.find_first_of("[\"'") > eq && begin.column > eq_column) {
    const std::string key(trim(line.substr(0, eq)));
    fail(section.empty() ? key : section + "." + key, std::string(trim(line.substr(eq + 1))),
         fmt::format("not valid TOML: {} ({})", why, where));
  }
  fail(where, "", fmt::format("not valid TOML: {}{}", why, line.empty() ? "" : ": \"" + shown(trim(line)) + "\""));
}

// "kick.v_i" and the like: bare keys (A-Z a-z 0-9 _ -) joined by dots, as docs/scenes.md's --set says.
bool dotted_key(std::string_view key) {
  if (key.empty()) return false;
  bool empty_part = true;
  for (char c : key) {
    if (c == '.') {
      if (empty_part) return false;
      empty_part = true;
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') {
      empty_part = false;
    } else {
      return false;
    }
  }
  return !empty_part;
}

void set_override(toml::table& root, const std::string& assignment, std::deque<std::string>& texts, Sources& sources,
                  SetKeys& set_keys) {
  const std::string quoted = "\"" + assignment + "\"";
  if (invalid_utf8(assignment) != std::string::npos) fail("--set", quoted, "not valid UTF-8");
  for (char ch : assignment)
    if ((static_cast<unsigned char>(ch) < 0x20 && ch != '\t') || ch == 0x7F)
      fail("--set", quoted, "a control character (newline?) in a --set; give one key=value per --set");
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) fail("--set", quoted, "expected key=value, e.g. kick.v_i=[0.01,6]");
  std::string key = assignment.substr(0, eq);
  while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.pop_back();
  while (!key.empty() && (key.front() == ' ' || key.front() == '\t')) key.erase(0, 1);
  const std::string text = assignment.substr(eq + 1);
  if (!dotted_key(key))
    fail("--set", quoted, "\"" + key + "\" is not a dotted key (letters, digits, _ and - between dots, e.g. kick.v_i)");
  set_keys.emplace_back(key, assignment);
  std::vector<std::string> parts;
  std::stringstream path(key);
  for (std::string part; std::getline(path, part, '.');) parts.push_back(part);

  const std::string& doc_text = texts.emplace_back("value = " + text);
  toml::table doc;
  bool bare = false;
  try {
    doc = toml::parse(std::string_view(doc_text), std::string_view("--set"));
    if (doc.size() != 1 || !doc.contains("value")) bare = true;  // e.g. "x = 1" after the =
  } catch (const toml::parse_error& e) {
    // A bare word is a string (e.g. output.path=out/a.h5); what looks like TOML must be TOML.
    const std::size_t first = text.find_first_not_of(" \t");
    const std::string why(e.description());
    if ((first != std::string::npos && std::string_view("[{\"'").find(text[first]) != std::string_view::npos) ||
        why.find("could not be interpreted") != std::string::npos || why.find("not representable") != std::string::npos ||
        why.find("nested") != std::string::npos)
      parse_failed(e, doc_text, "--set", key);
    bare = true;
  }
  if (!bare) {
    sources.add(doc, doc_text);
    check_numbers(*doc.get("value"), std::vector<std::string_view>(parts.begin(), parts.end()), sources);
  }
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* next = t->get(parts[i]);
    if (!next) next = &t->insert_or_assign(parts[i], toml::table{}).first->second;
    if (!next->is_table()) fail(key, text, "--set: " + parts[i] + " is not a table");
    t = next->as_table();
  }
  if (bare) {
    t->insert_or_assign(parts.back(), text);
    return;
  }
  // Moved, not copied: a node's copy drops its source (where the user's text is).
  doc.get("value")->visit([&](auto& v) { t->insert_or_assign(parts.back(), std::move(v)); });
}

// Runs f on a thread with a stack of `bytes` (reserved, touched as used); on the caller's
// thread if none can be made.
void on_big_stack(std::size_t bytes, const std::function<void()>& f) {
  struct Job {
    const std::function<void()>* f;
    std::exception_ptr error;
  } job{&f, nullptr};
  pthread_attr_t attr;
  pthread_t thread;
  const bool made = pthread_attr_init(&attr) == 0 && pthread_attr_setstacksize(&attr, bytes) == 0 &&
                    pthread_create(&thread, &attr, [](void* p) -> void* {
                      auto* j = static_cast<Job*>(p);
                      try {
                        (*j->f)();
                      } catch (...) {
                        j->error = std::current_exception();
                      }
                      return nullptr;
                    }, &job) == 0;
  pthread_attr_destroy(&attr);
  if (!made) return f();
  pthread_join(thread, nullptr);
  if (job.error) std::rethrow_exception(job.error);
}

// What time_scales (and the overlap check) needs from a member's grains and static chain: O(N) to find, so kept for the
// last few chains (a sweep over v_i asks for one chain's ~5 times per member).
struct ChainStatics {
  double lightest = 0, heaviest = 0;  // grain masses
  double fastest = 0;                 // the initial state's largest |velocity|
  double k_linear = 0, eta_max = 0;   // power law: the stiffest static contact's p eta delta^(p-1), the largest eta
  double top = 0;                     // the top contact's static overlap
  int overlapping = -1;               // the first contact whose static overlap reaches its grains' radii together
};

ChainStatics find_statics(const MemberSpec& m) {
  ChainStatics c;
  c.lightest = c.heaviest = m.mass;
  if (m.profile) {
    c.lightest = *std::min_element(m.profile->mass.begin(), m.profile->mass.end());
    c.heaviest = *std::max_element(m.profile->mass.begin(), m.profile->mass.end());
  }
  if (m.initial)
    for (double v : m.initial->velocity) c.fastest = std::max(c.fastest, std::abs(v));
  if (m.lattice.potential != Potential::PowerLaw) return c;
  const std::vector<double> overlaps = static_overlaps(m);
  const int contacts = m.bottom == End::Free ? m.grains - 1 : m.grains;
  for (int i = 0; i < contacts; ++i) {
    const double eta = contact_eta(m, i);
    c.eta_max = std::max(c.eta_max, eta);
    if (overlaps[i] > 0) c.k_linear = std::max(c.k_linear, m.p * eta * std::pow(overlaps[i], m.p - 1));
    const double reach = m.radius_of(i) + m.radius_of(i + 1 < m.grains ? i + 1 : i);
    if (c.overlapping < 0 && !(overlaps[i] < reach)) c.overlapping = i;
  }
  c.top = overlaps[0];
  return c;
}

ChainStatics statics_of(const MemberSpec& m) {
  struct Entry {
    std::weak_ptr<const GrainProfile> profile;  // weak: a profile freed and another made at its address never matches
    std::weak_ptr<const InitialState> initial;
    std::tuple<int, double, double, double, double, double, double, End, Potential> chain;
    ChainStatics statics;
  };
  thread_local std::vector<Entry> cache;
  const auto chain = std::make_tuple(m.grains, m.diameter, m.mass, m.eta, m.p, m.gravity, m.precompression, m.bottom,
                                     m.lattice.potential);
  for (const Entry& e : cache)
    if (e.chain == chain && e.profile.lock() == m.profile && e.initial.lock() == m.initial) return e.statics;
  if (cache.size() >= 8) cache.clear();
  cache.push_back({m.profile, m.initial, chain, find_statics(m)});
  return cache.back().statics;
}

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

// A key the scene gives that a member's checked quantities may come from, and its default: a check
// whose quantity several keys make names the key whose default would pass it.
struct Suspect {
  std::string key, value;                  // the key and its text (as written, or this member's value)
  double x = 1;                            // its magnitude (1 where it has none)
  std::function<void(MemberSpec&)> reset;  // puts the key's default (or nothing) into a copy of the member
};
using Suspects = std::function<std::vector<Suspect>()>;  // made only once a check fails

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

// A striker's contact is Hertz's between two spheres: its overlap, the two-body collision's at the
// reduced mass or its weight's at rest, must stay below the smaller sphere's diameter (where that
// sphere would lie inside the other: the probe's rule for the grains' contacts). A small striker is
// soft (eta ~ sqrt(R*)): the overlap bounds striker.radius from below. A large one meets grain 1
// as a plane does (R* -> grain 1's radius): no bound above.
double striker_overlap(const MemberSpec& m) {
  const double big = m.striker.mass, small = m.mass_of(0), mu = big * small / (big + small), v = m.striker.velocity;
  const double eta = striker_eta(m), p = m.p;
  const double collision = std::pow((p + 1) * mu * v * v / (2 * eta), 1 / (p + 1));
  return std::max(collision, m.gravity > 0 ? std::pow(big * m.gravity / eta, 1 / p) : 0.0);
}

void check_striker(const MemberSpec& m, const std::string& member,
                   const std::function<std::string(const std::string&, double)>& text) {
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

// A member's quantities must be finite in its precision, and its static chain must not overlap
// itself: refused here, with the reason, rather than run and stopped at step 0. A quantity that
// several keys make names the key it comes from (`suspects`).
void check_physics(const MemberSpec& m, std::size_t index, bool swept, const std::string& eta_key,
                   const std::function<std::string(const std::string&, double)>& text, const Suspects& suspects) {
  const std::string member = swept ? fmt::format(" (member {})", index) : "";
  const double limit = m.precision == Precision::Float ? double(FLT_MAX) : DBL_MAX;
  const char* kind = m.precision == Precision::Float ? "float" : "double";
  auto too_big = [&](double x) { return !(std::abs(x) <= limit); };
  const std::string beyond = fmt::format("beyond a {} ({:.2g}){}", kind, limit, member);
  auto refuse = [&](const std::function<bool(const MemberSpec&)>& fails, const std::string& key, double x,
                    const std::string& why) { fail_from(m, suspects, fails, key, text(key, x), why); };
  const std::pair<std::string, double> given[] = {
      {"chain.mass", m.mass}, {"chain.diameter", m.diameter}, {"chain.gravity", m.gravity}, {"kick.v_i", m.v_i}};
  for (const auto& [key, x] : given)
    if (too_big(x)) fail(key, text(key, x), fmt::format("beyond a {} ({:.2g}){}", kind, limit, member));
  if (too_big(m.eta))
    fail(eta_key, text(eta_key, m.eta), fmt::format("makes eta = {:.3g}, beyond a {} ({:.2g}){}", m.eta, kind, limit, member));
  const double N = m.grains;
  double weight = m.mass * m.gravity * N;  // the load on the bottom contact
  if (m.profile) {
    double total = 0, heaviest = 0;
    for (double x : m.profile->mass) total += x, heaviest = std::max(heaviest, x);
    if (too_big(heaviest) || too_big(total))
      fail("chain.profile", "",
           fmt::format("a grain's mass {:.3g} or the chain's {:.3g} ({}) is beyond a {} ({:.2g}){}", heaviest, total,
                       m.profile->summary, kind, limit, member));
    weight = total * m.gravity;
  }
  const double column = 0.5 * weight * m.diameter * N;  // potential energy of the column
  if (too_big(weight) || too_big(column)) {
    auto fails = [&](const MemberSpec& c) {
      double w = c.mass * c.gravity * double(c.grains);
      if (c.profile) {
        double total = 0;
        for (double x : c.profile->mass) total += x;
        w = total * c.gravity;
      }
      return too_big(w) || too_big(0.5 * w * c.diameter * double(c.grains));
    };
    refuse(fails, "chain.mass", m.mass,
           fmt::format("the weight m g N = {:.3g} or the column's energy m g D N^2 / 2 = {:.3g} (chain.grains = {}, "
                       "chain.gravity = {}, chain.diameter = {}{}) is beyond a {} ({:.2g})",
                       weight, column, m.grains, m.gravity, m.diameter, member, kind, limit));
  }
  const double top_mass = m.mass_of(0);  // chain.mass for the uniform chain
  const double kinetic = 0.5 * top_mass * m.v_i * m.v_i;
  if (too_big(kinetic))
    refuse([&](const MemberSpec& c) { return too_big(0.5 * c.mass_of(0) * c.v_i * c.v_i); }, "kick.v_i", m.v_i,
           fmt::format("the kick's energy m v_i^2 / 2 = {:.3g} (chain.mass = {}{}) is beyond a {} ({:.2g})", kinetic,
                       top_mass, member, kind, limit));
  if (m.striker.present) {
    if (too_big(m.striker.radius)) fail("striker.radius", text("striker.radius", m.striker.radius), beyond);
    if (too_big(m.striker.mass)) fail("striker.mass", text("striker.mass", m.striker.mass), beyond);
    const double striker = 0.5 * m.striker.mass * m.striker.velocity * m.striker.velocity;
    if (too_big(striker))
      refuse(
          [&](const MemberSpec& c) { return too_big(0.5 * c.striker.mass * c.striker.velocity * c.striker.velocity); },
          "striker.velocity", m.striker.velocity,
          fmt::format("the striker's energy M v^2 / 2 = {:.3g} (striker.mass = {}{}) is beyond a {} ({:.2g})", striker,
                      m.striker.mass, member, kind, limit));
  }
  if (m.initial) {  // finite in double (the keys are), but perhaps not in float
    auto largest = [](const std::shared_ptr<const InitialState>& s, bool velocity) {
      double x = 0;
      if (s)
        for (double y : velocity ? s->velocity : s->displacement) x = std::max(x, std::abs(y));
      return x;
    };
    for (const bool velocity : {true, false})
      if (const double x = largest(m.initial, velocity); too_big(x))
        fail_from(
            m, suspects, [&](const MemberSpec& c) { return too_big(largest(c.initial, velocity)); }, "initial", "",
            fmt::format("a grain's initial {} {:.3g} ({}) is {}", velocity ? "velocity" : "displacement", x,
                        m.initial->summary, beyond));
  }
  // The kick's collision force, eta o^p at its overlap o (m v_i^2 / 2 = eta o^(p+1) / (p+1)).
  auto kick_force_of = [](const MemberSpec& c) {
    const double o = std::pow((c.p + 1) * c.mass_of(0) * c.v_i * c.v_i / (2 * c.eta), 1 / (c.p + 1));
    return c.eta * std::pow(o, c.p);
  };
  const double kick_force = kick_force_of(m);
  const TimeScales ts = time_scales(m);
  if (too_big(kick_force) || too_big(ts.linear) || too_big(ts.kick)) {
    const std::string what =
        too_big(kick_force) ? fmt::format("the contact force at the kick eta o^p = {:.3g}", kick_force)
        : too_big(ts.linear)
            ? fmt::format("the fastest frequency of the chain (its stiffest mode, losses or drive) = {:.3g}", ts.linear)
            : fmt::format("the frequency of the signal's collision = {:.3g}", ts.kick);
    auto fails = [&](const MemberSpec& c) {
      const TimeScales t = time_scales(c);
      return too_big(kick_force_of(c)) || too_big(t.linear) || too_big(t.kick);
    };
    refuse(fails, eta_key, m.eta, fmt::format("makes {}, {}", what, beyond));
  }
  check_striker(m, member, text);
  if (m.profile || m.precompression > 0) return check_static_overlaps(m, member);
  const double bottom = m.gravity > 0 ? std::pow(weight / m.eta, 1 / m.p) : 0.0;  // its static overlap
  if (!(bottom < m.diameter))
    fail("chain", "",
         fmt::format("the static chain overlaps itself{}: the bottom contact's overlap (m g N / eta)^(1/p) = {:.4g} is not "
                     "below chain.diameter = {} (chain.mass = {}, chain.gravity = {}, chain.grains = {}, eta = {:.6g}, "
                     "chain.p = {}); lighten or stiffen the chain",
                     member, bottom, m.diameter, m.mass, m.gravity, m.grains, m.eta, m.p));
}

// Material (paper Eq. 2-3, equal spheres): b = (2 / 5D) sqrt(R / 2), D = (3/2)(1 - s^2)/E.
double material_hertz_b(const Reader& read) {
  for (const char* key : {"radius", "young", "poisson"})
    if (!read.find("chain.material", key))
      fail(std::string("chain.material.") + key, "", "missing: [chain.material] needs radius, young and poisson");
  const double radius = read.number("chain.material", "radius", NAN);
  const double young = read.number("chain.material", "young", NAN);
  const double poisson = read.number("chain.material", "poisson", NAN);
  if (!(radius > 0) || !std::isfinite(radius))
    fail("chain.material.radius", read.text("chain.material", "radius", radius), "must be a finite number > 0");
  if (!(young > 0) || !std::isfinite(young))
    fail("chain.material.young", read.text("chain.material", "young", young), "must be a finite number > 0");
  if (!(poisson > -1 && poisson < 0.5))
    fail("chain.material.poisson", read.text("chain.material", "poisson", poisson), "must lie in (-1, 0.5)");
  const double D = 1.5 * (1 - poisson * poisson) / young;
  const double b = 2.0 / (5.0 * D) * std::sqrt(radius / 2.0);
  if (!std::isfinite(b) || !(b > 0))
    fail("chain.material", "", fmt::format("radius {}, young {} and poisson {} give b = {}: not a finite number > 0",
                                           radius, young, poisson, b));
  return b;
}

// How a member's stiffness was given: exactly one of chain.b, chain.eta, [chain.material].
struct Stiffness {
  bool has_b = false, has_eta = false, has_material = false;
  double material_b = 0;
  const char* key() const { return has_material ? "chain.material" : has_b ? "chain.b" : "chain.eta"; }
};

// ---- Chain models beyond the paper (docs/scenes.md "Chain models: scene keys"): read once, per member
// finished and checked in finish_member.

// A list of finite numbers (each > 0 where `positive`), at least one.
std::vector<double> number_list(const std::string& name, const toml::node& v, bool positive) {
  if (!v.is_array() || v.as_array()->empty()) fail(name, repr(v), "must be a list of numbers, at least one");
  std::vector<double> out;
  for (const auto& e : *v.as_array()) {
    const double x = Reader::as_number(name, e);
    if (!std::isfinite(x) || (positive && !(x > 0)))
      fail(name, repr(v), fmt::format("{} must be a finite number{}", repr(e), positive ? " > 0" : ""));
    out.push_back(x);
  }
  return out;
}

// Grain numbers, 1-based (the range up to N is checked per member, where N is known).
std::vector<long long> grain_list(const std::string& name, const toml::node& v) {
  if (!v.is_array() || v.as_array()->empty())
    fail(name, repr(v), "must be a list of grain numbers (1 = the top grain)");
  std::vector<long long> out;
  for (const auto& e : *v.as_array()) {
    const double x = Reader::as_number(name, e);
    if (!(x >= 1 && x <= 1e8) || x != std::floor(x))
      fail(name, repr(v), fmt::format("{} is not a grain number: grains are numbered from 1 (the top)", repr(e)));
    out.push_back(static_cast<long long>(x));
  }
  return out;
}

std::uint64_t seed_of(const Reader& read, const std::string& section) {
  return std::uint64_t(read.integer(section, "seed", 0, 0, 9.2e18, "must be a whole number from 0 to 9.2e18"));
}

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

// What a parser given no reader of a file says of the key that names one.
constexpr const char* kNoReader = "this program reads no files a scene names";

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

// damping.onsite as a table, one gamma per grain (not a sweep): { grains = [...], values = [...] }
// (gammas), { grains = [...], per_mass = [...] } or { per_mass = g } (gamma_i = g m_i: a drag that
// is an acceleration, PULSEDYN's; on every grain or on damping.onsite_grains).
struct OnsiteRecipe {
  bool present = false, per_mass = false;
  std::vector<long long> grains;  // 1-based; empty: every grain (or onsite_grains), one value
  std::vector<double> values;
};

// damping.onsite is a per-grain table rather than a number, a list or a range (the sweeps).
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

End end_of(const Reader& read, const std::string& key, const std::string& fallback) {
  const std::string s = read.string("chain", key, fallback);
  if (s == "free") return End::Free;
  if (s == "wall") return End::Wall;
  if (s == "periodic") return End::Periodic;
  fail("chain." + key, "\"" + s + "\"", "must be \"free\", \"wall\" or \"periodic\"");
}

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
  DriveKind drive = DriveKind::None;
  bool drive_cosine = false;
  std::vector<long long> drive_grains;                                 // drive.grains, 1-based; empty: every grain
  std::map<int, std::shared_ptr<const std::vector<int>>> drive_lists;  // per chain length
  double t_end = 0;  // run.t_end (the drive's fastest frequency needs it)
  ProfileRecipe profile;
  InitialRecipe initial;
  // The members that agree on these share one profile / one initial state.
  std::map<std::tuple<int, double, double, double>, std::shared_ptr<const GrainProfile>> profiles;
  std::map<int, std::shared_ptr<const InitialState>> initials;
};

// Per-grain values the scene may hold (two doubles per grain and object): 3.2 GB at 2e8. A sweep
// over chain.grains with a profile could otherwise fill memory before the first step; checked
// from the sweep values before any is made (every combination of the Cartesian product exists).
constexpr double kMaxStoredGrains = 2e8;

void check_stored_grains(const std::vector<std::pair<const Axis*, std::vector<Value>>>& sweeps, const Models& md) {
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

Models read_models(const Reader& read, bool kick_given, const SceneFiles& files) {
  Models md;
  const std::string potential = read.string("chain", "potential", "power_law");
  const std::pair<const char*, Potential> names[] = {{"power_law", Potential::PowerLaw},
                                                     {"fput", Potential::Fput},
                                                     {"toda", Potential::Toda},
                                                     {"morse", Potential::Morse},
                                                     {"lennard_jones", Potential::LennardJones}};
  bool known = false;
  for (const auto& [n, p] : names)
    if (potential == n) md.potential = p, known = true;
  if (!known)
    fail("chain.potential", "\"" + potential + "\"",
         "must be \"power_law\", \"fput\", \"toda\", \"morse\" or \"lennard_jones\"");
  for (const auto& [n, p] : names)
    if (p != Potential::PowerLaw && p != md.potential && read.table(std::string("chain.") + n))
      fail(std::string("chain.") + n, "",
           fmt::format("given, but chain.potential = \"{}\": give the table of the chosen potential", potential));
  const std::pair<const char*, std::vector<const char*>> required[] = {
      {"toda", {"a", "b"}}, {"morse", {"depth", "alpha"}}, {"lennard_jones", {"epsilon"}}};
  for (const auto& [n, keys] : required)
    if (potential == n)
      for (const char* k : keys)
        if (!read.find(std::string("chain.") + n, k))
          fail(fmt::format("chain.{}.{}", n, k), "",
               fmt::format("missing: chain.potential = \"{}\" needs it", potential));
  // A lattice chain's ends are free unless given: a wall is what a user asks for (a power-law
  // chain's bottom is its floor).
  const bool lattice = md.potential != Potential::PowerLaw;
  md.top = end_of(read, "top", "free");
  md.bottom = end_of(read, "bottom", lattice ? "free" : "wall");

  md.has_profile = read.table("chain.profile") != nullptr;
  if (md.has_profile) {
    read_profile_radius(read, md.profile);
    read_profile_mass(read, md.profile);
    read_profile_extras(read, md.profile);
    if (read.find("chain.profile", "file")) read_profile_from_file(read, md.profile, files);
  }
  md.has_initial = read.table("initial") != nullptr;
  if (md.has_initial) md.initial = read_initial(read, md.warnings, files);
  read_onsite_table(read, md.onsite);
  if (const toml::node* g = read.find("damping", "onsite_grains")) {
    md.onsite_grains = grain_list("damping.onsite_grains", *g);
    if (!read.find("damping", "onsite"))
      fail("damping.onsite_grains", repr(*g), "names the grains of damping.onsite, which is missing");
  }
  read_drive(read, md);
  md.has_striker = read.table("striker") != nullptr;
  if (md.has_striker && read.table("kick"))
    fail("striker", "", "give [kick] or [striker], not both: the striker replaces the kick");
  if (md.has_striker && !read.find("striker", "velocity")) fail("striker.velocity", "", "missing: the striker's speed");
  if (!md.has_striker && !md.has_initial && !kick_given && md.drive == DriveKind::None)
    fail("kick.v_i", "",
         "missing: the kick velocity of the top grain (or a [striker], an [initial] state or a [drive])");
  return md;
}

// The spacing of every Lennard-Jones bond at t = 0 must lie outside the core, where the force
// is ~1e4 epsilon / spacing and dt = "auto" would be meaningless: above 0.8 of the rest spacing.
void check_lennard_jones_start(const MemberSpec& m) {
  if (m.lattice.potential != Potential::LennardJones || !m.initial) return;
  const std::vector<double>& psi = m.initial->displacement;  // positive downward
  const double s = m.lattice.spacing;
  auto check = [&](double d, const std::string& bond) {
    if (!(d > 0.8 * s))
      fail("initial", "",
           fmt::format("the bond {} starts at spacing d = {:.6g} <= 0.8 chain.lennard_jones.spacing = {}: inside the "
                       "Lennard-Jones core ({})",
                       bond, d, s, m.initial->summary));
  };
  const int n = m.grains;
  for (int i = 0; i + 1 < n; ++i) check(s - (psi[i] - psi[i + 1]), fmt::format("of grains {} and {}", i + 1, i + 2));
  if (m.top == End::Wall) check(s + psi[0], "of the top wall and grain 1");
  if (m.bottom == End::Wall) check(s - psi[n - 1], fmt::format("of grain {} and the bottom wall", n));
  if (m.bottom == End::Periodic) check(s - (psi[n - 1] - psi[0]), fmt::format("of grain {} and grain 1 (the ring)", n));
}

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

void check_damping(MemberSpec& m, Models& md) {
  onsite_values(m, md);
  const DampingSpec& d = m.damping;
  if (!d.any()) return;
  if (m.method == "verlet")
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

// The drive's fastest angular frequency before run.t_end (or its end).
double drive_omega_max(const DriveSpec& d, double t_end) {
  const double until = std::max(0.0, std::min(d.end, t_end > 0 ? t_end : d.end) - d.start);
  const double f0 = 1 / d.period;
  return 2 * M_PI * std::max(std::fabs(f0), std::isfinite(until) ? std::fabs(f0 + d.ramp * until) : 0.0);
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

// The model fields of one member after its sweep values: defaults that depend on the chain, the
// shared profile and initial state, and the rules that join keys. `text` quotes a key's value.
void finish_member(Draft& m, Models& md, const std::function<std::string(const std::string&, double)>& text) {
  m.lattice.potential = md.potential;
  m.top = md.top, m.bottom = md.bottom;
  if (md.potential == Potential::Fput && m.lattice.k1 == 0) m.lattice.k1 = 1;  // the default: harmonic, k = 1
  if (md.potential == Potential::LennardJones && m.lattice.spacing == 0)
    fail("chain.lennard_jones.spacing", "",
         "missing: the bond's rest spacing s, where V(d) = epsilon ((s/d)^12 - 2 (s/d)^6 + 1) has its minimum "
         "(chain.diameter is not taken for it)");
  m.striker.present = md.has_striker;
  if (!m.striker_mass_given) m.striker.mass = m.mass;
  if (!m.striker_radius_given) m.striker.radius = m.diameter / 2;
  const bool lattice = md.potential != Potential::PowerLaw, vertical = m.gravity > 0;
  const std::string gravity = text("chain.gravity", m.gravity);
  if ((m.top == End::Periodic) != (m.bottom == End::Periodic))
    fail(m.top == End::Periodic ? "chain.top" : "chain.bottom", "\"periodic\"",
         "periodic closes the chain into a ring: give it for both chain.top and chain.bottom");
  if (m.top == End::Periodic && vertical)
    fail("chain.gravity", gravity, "a ring has no floor: periodic ends need chain.gravity = 0");
  if (m.striker.present && m.top != End::Free)
    fail("chain.top", m.top == End::Wall ? "\"wall\"" : "\"periodic\"",
         "the [striker] comes onto grain 1 from above: it needs chain.top = \"free\" (it would pass through a top "
         "wall; a ring has no top)");
  if (m.precompression > 0 && vertical)
    fail("chain.precompression", text("chain.precompression", m.precompression),
         fmt::format(
             "a static force F0 is for horizontal chains (chain.gravity = {}: the weights precompress a vertical "
             "one); set chain.gravity = 0",
             gravity));
  if (lattice && vertical)
    fail("chain.potential", text("chain.potential", 0),
         fmt::format("lattice chains are horizontal here: set chain.gravity = 0 (it is {})", gravity));
  if (!lattice && vertical && m.top == End::Wall)
    fail("chain.top", "\"wall\"",
         "a wall on top of a vertical (chain.gravity > 0) power-law chain is not supported yet");
  if (!lattice && vertical && m.bottom == End::Free)
    fail("chain.bottom", "\"free\"",
         fmt::format("nothing holds a vertical chain up (chain.gravity = {}): a free bottom needs "
                     "chain.gravity = 0",
                     gravity));
  if (md.has_profile) {
    auto& slot = md.profiles[{m.grains, m.diameter, m.mass, m.taper}];
    if (!slot) slot = make_profile(md.profile, m.grains, m.diameter, m.mass, m.taper);
    m.profile = slot;
  }
  if (md.has_initial) {
    auto& slot = md.initials[m.grains];
    if (!slot) slot = make_initial(md.initial, m.grains);
    m.initial = slot;
  }
  check_lennard_jones_start(m);
  check_damping(m, md);
  check_drive(m, md);
}

// The keys the scene gives that a member's checked quantities come from, each with its default
// (check_physics names the one behind a quantity beyond the precision).
std::vector<Suspect> suspects_of(const Reader& read, const Models& md, const Stiffness& stiffness, const MemberSpec& m,
                                 const std::function<std::string(const std::string&, double)>& text) {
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
  const double t_end = md.t_end;
  add("drive.period", m.drive.period, [t_end](MemberSpec& c) {
    c.drive.period = 1;
    c.drive.omega_max = drive_omega_max(c.drive, t_end);
  });
  add("drive.ramp", m.drive.ramp, [t_end](MemberSpec& c) {
    c.drive.ramp = 0;
    c.drive.omega_max = drive_omega_max(c.drive, t_end);
  });
  return out;
}

// The members: the Cartesian product of the sweep axes (last axis fastest), each with its eta,
// its physics checked and its dt chosen where it is "auto".
void expand_members(const Reader& read, const std::vector<std::pair<const Axis*, std::vector<Value>>>& sweeps,
                    long count, const Stiffness& stiffness, Models& models, Scene& scene) {
  // A key's text as written where it is one value, else this member's value.
  const auto text = [&](const std::string& key, double value) {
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
      scene.warnings.push_back(fmt::format("integrator.dt = {}: omega dt = {:.2g} for member {} (v_i = {}, p = {}); "
                                           "expect it to be stopped as unstable (dt = \"auto\" picks a stable one)",
                                           m.dt, omega_dt, scene.members.size(), m.v_i, m.p));
    scene.members.push_back(m);
    for (std::size_t a = sweeps.size(); a-- > 0;) {
      if (++index[a] < sweeps[a].second.size()) break;
      index[a] = 0;
    }
  }
}

// [run]: duration, sampling, the active window, health limits and checkpoints.
void read_run(const Reader& read, Scene& scene) {
  RunSpec& run = scene.run;
  if (!read.find("run", "t_end")) fail("run.t_end", "", "missing: how long to simulate");
  run.t_end = read.number("run", "t_end", 0);
  const std::string t_end_text = read.text("run", "t_end", 0);
  if (!(run.t_end > 0) || !std::isfinite(run.t_end)) fail("run.t_end", t_end_text, "must be a finite number > 0");
  run.sample_every = read.number("run", "sample_every", run.t_end / 100);
  const std::string sample_text = read.text("run", "sample_every", run.sample_every);
  if (!(run.sample_every > 0) || run.sample_every > run.t_end)
    fail("run.sample_every", sample_text, fmt::format("must be > 0 and at most run.t_end = {}", t_end_text));
  if (run.t_end / run.sample_every > 1e6)
    fail("run.sample_every", sample_text, fmt::format("more than 1e6 samples in run.t_end = {}", t_end_text));
  run.active_window = read.boolean("run", "active_window", run.active_window);
  run.fused_host_kernel = read.boolean("run", "fused_host_kernel", run.fused_host_kernel);
  run.grain_masses_always = read.boolean("run", "grain_masses_always", run.grain_masses_always);
  run.team_scratch = read.string("run", "team_scratch", run.team_scratch);
  if (run.team_scratch != "auto" && run.team_scratch != "on" && run.team_scratch != "off")
    fail("run.team_scratch", "\"" + run.team_scratch + "\"", "must be \"auto\", \"on\" or \"off\"");
  run.window_margin = int(read.integer("run", "window_margin", run.window_margin, 1, 1e6,
                                       "must be a whole number of grains from 1 to 1e6"));
  run.window_tolerance = read.number("run", "window_tolerance", run.window_tolerance);
  if (!(run.window_tolerance > 0 && run.window_tolerance < 1))
    fail("run.window_tolerance", read.text("run", "window_tolerance", run.window_tolerance), "must lie in (0, 1)");
  run.max_energy_drift = read.number("run", "max_energy_drift", run.max_energy_drift);
  if (!(run.max_energy_drift > 0) || !std::isfinite(run.max_energy_drift))
    fail("run.max_energy_drift", read.text("run", "max_energy_drift", run.max_energy_drift), "must be a finite number > 0");
  run.checkpoint_every = read.number("run", "checkpoint_every", run.checkpoint_every);
  if (!(run.checkpoint_every >= 0))
    fail("run.checkpoint_every", read.text("run", "checkpoint_every", run.checkpoint_every), "must be >= 0 (0: off)");
  run.checkpoint_wall_seconds = read.number("run", "checkpoint_wall_seconds", run.checkpoint_wall_seconds);
  if (!(run.checkpoint_wall_seconds >= 0))
    fail("run.checkpoint_wall_seconds", read.text("run", "checkpoint_wall_seconds", run.checkpoint_wall_seconds),
         "must be >= 0 (0: off)");
  for (auto& m : scene.members)
    if (m.auto_dt) m.dt = std::min(m.dt, energy_time_step(m, run.t_end, run.max_energy_drift));
}

// The step and sample counts must fit: a run of 1e300 steps would do nothing and report ok.
void check_step_counts(const Reader& read, Scene& scene) {
  RunSpec& run = scene.run;
  const std::string t_end_text = read.text("run", "t_end", 0);
  const bool sample_given = read.find("run", "sample_every");
  const std::string sample_text = read.text("run", "sample_every", run.sample_every);
  const toml::node* dt_node = read.find("integrator", "dt");
  const bool dt_swept = dt_node && (dt_node->is_array() || dt_node->is_table());
  for (std::size_t k = 0; k < scene.members.size(); ++k) {
    const MemberSpec& m = scene.members[k];
    const std::string member = scene.members.size() > 1 ? fmt::format(" for member {}", k) : "";
    const std::string dt_text =
        m.auto_dt ? fmt::format("\"auto\" (= {:.3g}{} from integrator.accuracy = {})", m.dt, member,
                                read.text("integrator", "accuracy", m.accuracy))
                  : (dt_swept || !dt_node ? fmt::format("{}", m.dt) : repr(*dt_node)) + (dt_swept ? member : "");
    if (m.dt >= run.t_end)
      fail("integrator.dt", dt_text, fmt::format("must be smaller than run.t_end = {}", t_end_text));
    const double steps = run.t_end / m.dt;
    if (!(steps <= kMaxSteps))
      fail("integrator.dt", dt_text,
           fmt::format("run.t_end = {} takes {:.3g} steps; at most 1e15 are supported (int64 step counts, with margin)",
                       t_end_text, steps));
    if (sample_given && run.sample_every < m.dt)
      fail("run.sample_every", sample_text,
           fmt::format("shorter than integrator.dt = {}: samples would repeat a step; make it at least the step", dt_text));
  }
  // Left out, sample_every is t_end / 100, but never below a step (no sample twice at one step).
  if (!sample_given)
    for (const auto& m : scene.members) run.sample_every = std::max(run.sample_every, m.dt);
  for (auto& m : scene.members) m.steps = std::llround(run.t_end / m.dt);
}

// A drive that starts at or after run.t_end never acts: a mistake, refused; where a sweep leaves
// it acting in some members, those that it does not are named in a warning.
void check_drive_start(const Reader& read, Scene& scene) {
  std::size_t driven = 0, idle = 0, first = 0;
  for (std::size_t k = 0; k < scene.members.size(); ++k) {
    const DriveSpec& d = scene.members[k].drive;
    if (!d.any()) continue;
    ++driven;
    if (d.start >= scene.run.t_end && idle++ == 0) first = k;
  }
  if (idle == 0) return;
  const toml::node* start = read.find("drive", "start");
  const bool swept = start && (start->is_array() || start->is_table());
  const double at = scene.members[first].drive.start;
  const std::string start_text = swept || !start ? fmt::format("{}", at) : repr(*start);
  const std::string t_end = read.text("run", "t_end", scene.run.t_end);
  if (idle == driven)
    fail("drive.start", start_text,
         fmt::format("not before run.t_end = {}{}: the drive would never act; start it earlier or run longer", t_end,
                     swept ? " in any member" : ""));
  scene.warnings.push_back(
      fmt::format("drive.start: {} of {} driven members start at or after run.t_end = {} (the "
                  "first: member {}, drive.start = {}): they run undriven",
                  idle, driven, t_end, first, start_text));
}

// [observe]: which observers run, and the snapshot times.
void read_observe(const Reader& read, Scene& scene) {
  const RunSpec& run = scene.run;
  ObserveSpec& obs = scene.observe;
  obs.leading_peak = read.boolean("observe", "leading_peak", obs.leading_peak);
  obs.energy = read.boolean("observe", "energy", obs.energy);
  obs.front = read.boolean("observe", "front", obs.front);
  obs.pulse = read.boolean("observe", "pulse", obs.pulse);
  obs.peak_threshold = read.number("observe", "peak_threshold", obs.peak_threshold);
  if (!(obs.peak_threshold > 0 && obs.peak_threshold < 1))
    fail("observe.peak_threshold", read.text("observe", "peak_threshold", obs.peak_threshold), "must lie in (0, 1)");
  if (const toml::node* snaps = read.find("observe", "snapshots")) {
    if (!snaps->is_array()) fail("observe.snapshots", repr(*snaps), "must be a list of times");
    if (snaps->as_array()->size() > 1000000) fail("observe.snapshots", repr(*snaps), "more than 1e6 snapshots");
    std::vector<double> beyond;  // e.g. --set run.t_end shortened a scene: not an error, but say so (once)
    for (const auto& t : *snaps->as_array()) {
      const double x = Reader::as_number("observe.snapshots", t);
      if (!(x >= 0) || !std::isfinite(x))
        fail("observe.snapshots", repr(*snaps), fmt::format("time {} must be finite and >= 0", repr(t)));
      if (x > run.t_end)
        beyond.push_back(x);
      else
        obs.snapshots.push_back(x);
    }
    if (beyond.size() == 1)
      scene.warnings.push_back(
          fmt::format("observe.snapshots: t = {} lies beyond run.t_end = {}, skipped", beyond[0], run.t_end));
    else if (beyond.size() > 1)
      scene.warnings.push_back(fmt::format(
          "observe.snapshots: {} times (t = {} to {}) lie beyond run.t_end = {}, skipped", beyond.size(),
          *std::min_element(beyond.begin(), beyond.end()), *std::max_element(beyond.begin(), beyond.end()), run.t_end));
  }
}

Scene parse_here(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides,
                 const SceneFiles& files) {
  std::size_t size = text.size();
  for (const auto& o : overrides) size += o.size();
  if (size > kMaxSceneBytes)
    throw SceneError(fmt::format("{}: {} bytes{}; a scene is at most 1 MiB ({} bytes): sweep with "
                                 "{{ log = [a, b], count = n }} rather than long lists",
                                 escaped(origin), size, overrides.empty() ? "" : " with its --set values", kMaxSceneBytes));
  if (const std::size_t bad = invalid_utf8(text); bad != std::string::npos)
    throw SceneError(fmt::format("{}: not valid UTF-8 (byte {}); a scene file is UTF-8 text", escaped(origin), bad));
  Sources sources;
  g_sources = &sources;
  struct Reset {
    ~Reset() { g_sources = nullptr; }
  } reset;
  std::deque<std::string> texts;  // the --set documents, which the nodes' sources point into
  toml::table root;
  try {
    root = toml::parse(std::string_view(text), std::string_view(origin));
  } catch (const toml::parse_error& e) {
    parse_failed(e, text, origin, "");
  }
  sources.add(root, text);
  check_numbers(root, {}, sources);
  SetKeys set_keys;
  for (const auto& o : overrides) set_override(root, o, texts, sources, set_keys);
  reject_unknown(root, "", set_keys);

  Reader read(root);
  Scene scene;
  scene.text = text;
  for (const auto& o : overrides) scene.text += "\n# --set " + o;

  Stiffness stiffness;
  stiffness.has_b = read.find("chain", "b"), stiffness.has_eta = read.find("chain", "eta");
  stiffness.has_material = read.find("chain", "material");
  if (int(stiffness.has_b) + int(stiffness.has_eta) + int(stiffness.has_material) > 1)
    fail("chain", "", "give only one of b, eta and [chain.material]");

  // The sweep axes, in the fixed expansion order.
  std::vector<std::pair<const Axis*, std::vector<Value>>> sweeps;
  for (const Axis& axis : axes()) {
    const toml::node* v = read.find(axis.section, axis.key);
    if (!v || (axis.section == "damping" && axis.key == "onsite" && per_grain_onsite(*v))) continue;
    sweeps.emplace_back(&axis, sweep_values(axis.section + "." + axis.key, *v));
    if (sweeps.back().second.size() > 1) scene.swept.push_back(axis.section + "." + axis.key);
  }
  Models models = read_models(read, read.find("kick", "v_i"), files);
  if (!models.profile.file.empty()) scene.input_files.emplace_back("chain.profile.file", models.profile.file);
  if (!models.initial.file.empty()) scene.input_files.emplace_back("initial.file", models.initial.file);
  if (!models.initial.text_file.empty()) scene.input_files.emplace_back("initial.text_file", models.initial.text_file);
  scene.warnings.insert(scene.warnings.end(), models.warnings.begin(), models.warnings.end());
  if (!read.find("integrator", "dt")) fail("integrator.dt", "", "missing: the time step");

  scene.run.max_members = long(read.integer("run", "max_members", scene.run.max_members, 1, 1e12,
                                            "must be a whole number from 1 to 1e12"));
  double count = 1;
  for (const auto& s : sweeps) count *= double(s.second.size());
  if (count > double(scene.run.max_members))
    fail("run.max_members", read.text("run", "max_members", double(scene.run.max_members)),
         fmt::format("the sweeps make {} members; raise run.max_members to run them", count));

  if (stiffness.has_material) stiffness.material_b = material_hertz_b(read);
  expand_members(read, sweeps, long(count), stiffness, models, scene);
  read_run(read, scene);
  check_step_counts(read, scene);
  check_drive_start(read, scene);
  read_observe(read, scene);
  scene.output_path = read.string("output", "path", "");
  return scene;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides,
                  const SceneFiles& files) {
  Scene scene;
  // The tree is built, read and destroyed on the big stack (see kParserStack).
  on_big_stack(kParserStack, [&] { scene = parse_here(text, origin, overrides, files); });
  return scene;
}

namespace {

// The energy the signal can put into one contact, the kick's m_1 v_i^2 / 2 or, for a striker,
// that of the top grain leaving an elastic two-body collision at 2 M v / (M + m_1) (for M = m_1
// the kick's); an initial state's fastest grain against a neighbour moving oppositely.
double signal_energy(const MemberSpec& m, const ChainStatics& c) {
  const double m1 = m.mass_of(0);
  double v1 = m.v_i;
  if (m.striker.present) v1 = 2 * m.striker.mass * m.striker.velocity / (m.striker.mass + m1);
  // reduced mass m / 2 at relative speed 2 v for the initial state
  return std::max(0.5 * m1 * v1 * v1, c.heaviest * c.fastest * c.fastest);
}

// The compression r > 0 at which a lattice bond holds energy e, V(-r) = e; where V stops
// growing before (FPUT with k2 > 0, k3 = 0: the bond breaks) the top of its barrier.
double bond_compression(const LatticeSpec& l, double e) {
  double lo = 0, hi;
  if (l.potential == Potential::LennardJones) {
    hi = l.spacing;  // V -> infinity as the spacing closes
  } else {
    hi = std::sqrt(2 * e / bond_stiffness(l, 0));  // the harmonic estimate
    for (int k = 0; k < 200 && bond_energy(l, -hi) < e; ++k) {
      if (bond_energy(l, -2 * hi) <= bond_energy(l, -hi)) return hi;
      hi *= 2;
    }
  }
  for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (bond_energy(l, -mid) < e ? lo : hi) = mid;
  }
  return hi;
}

// The fastest decay the explicit step must resolve: gamma / m of the lightest grain on its own and
// 4 gamma_c / m for a dashpot between two (its relative motion; a contact's or a bond's), the
// Kuwabara-Kono one at `overlap`.
double fastest_decay(const MemberSpec& m, double lightest, double overlap) {
  const DampingSpec& d = m.damping;
  if (!d.onsite_values) return (d.onsite + 4 * (d.contact + d.kuwabara_kono * std::sqrt(overlap))) / lightest;
  double onsite = 0;  // gamma_i / m_i of the fastest grain
  for (std::size_t i = 0; i < d.onsite_values->size(); ++i)
    onsite = std::max(onsite, (*d.onsite_values)[i] / m.mass_of(int(i)));
  return onsite + 4 * (d.contact + d.kuwabara_kono * std::sqrt(overlap)) / lightest;
}

// time_scales beyond the paper's chain: per-grain masses (the lightest grain against the
// stiffest contact), precompression, a striker, lattice bonds.
TimeScales model_time_scales(const MemberSpec& m) {
  const ChainStatics c = statics_of(m);
  const double e = signal_energy(m, c), lightest = c.lightest;
  TimeScales t;
  if (m.lattice.potential != Potential::PowerLaw) {
    const double k0 = bond_stiffness(m.lattice, 0);
    t.linear = 2 * std::sqrt(k0 / lightest);
    if (e > 0) {
      const double r = bond_compression(m.lattice, e);
      const double k = std::max(bond_stiffness(m.lattice, -r), bond_stiffness(m.lattice, r));
      if (k > k0) t.kick = 2 * std::sqrt(k / lightest);  // a kick only stiffer than the linear chain counts
    }
    if (m.damping.any()) t.linear = std::max(t.linear, fastest_decay(m, lightest, 0.0));
    return t;
  }
  const double p = m.p;
  if (c.k_linear > 0) t.linear = 2 * std::sqrt(c.k_linear / lightest);
  // All of the signal's energy in the stiffest contact, e = eta o^(p+1) / (p+1); a scale of its
  // own where it is nonlinear, beyond the top's static overlap (as for the paper's chain).
  const double o = std::pow((p + 1) * e / c.eta_max, 1 / (p + 1));
  if (e > 0 && o > c.top) t.kick = 2 * std::sqrt(p * c.eta_max * std::pow(o, p - 1) / lightest);
  if (m.striker.present) {
    const double big = m.striker.mass, small = m.mass_of(0), mu = big * small / (big + small), v = m.striker.velocity;
    const double eta = striker_eta(m), os = std::pow((p + 1) * mu * v * v / (2 * eta), 1 / (p + 1));
    t.kick = std::max(t.kick, 2 * std::sqrt(p * eta * std::pow(os, p - 1) / std::min(big, small)));
  }
  if (m.damping.any()) {
    // The Kuwabara-Kono decay at the largest overlap: the kick's, or the deepest static one.
    const double deepest = m.gravity > 0 ? std::pow(m.grains * m.mass * m.gravity / m.eta, 1 / p) : 0.0;
    t.linear = std::max(t.linear, fastest_decay(m, lightest, std::max(e > 0 ? o : 0.0, deepest)));
  }
  return t;
}

}  // namespace

TimeScales time_scales(const MemberSpec& m) {
  if (m.profile || m.lattice.potential != Potential::PowerLaw || m.striker.present || m.precompression > 0 ||
      m.initial || m.damping.any() || m.drive.any()) {
    TimeScales t = model_time_scales(m);
    t.linear = std::max(t.linear, m.drive.omega_max);  // the drive's own period, resolved as a mode's
    return t;
  }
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

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides, const SceneFiles& files) {
  // Checked on the opened file, opened without blocking: a FIFO or a device would wait for ever.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw SceneError(fmt::format("{}: cannot open scene file: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw SceneError(fmt::format("{}: not a regular file (a directory, FIFO or device): give a scene file", path));
  }
  std::string text;
  char chunk[1 << 14];
  ssize_t n = 0;
  while ((n = ::read(fd, chunk, sizeof chunk)) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) text.append(chunk, std::size_t(n));
  const int err = errno;
  ::close(fd);
  if (n < 0) throw SceneError(fmt::format("{}: cannot read scene file: {}", path, std::strerror(err)));
  return parse_scene(text, path, overrides, files);
}

bool DampingSpec::onsite_at(int grain) const {
  if (onsite_values) return grain >= 0 && grain < int(onsite_values->size()) && (*onsite_values)[grain] > 0;
  if (!(onsite > 0)) return false;
  return !onsite_grains || std::binary_search(onsite_grains->begin(), onsite_grains->end(), grain);
}

double DampingSpec::onsite_gamma(int grain) const {
  if (onsite_values) return grain >= 0 && grain < int(onsite_values->size()) ? (*onsite_values)[grain] : 0.0;
  return onsite_at(grain) ? onsite : 0.0;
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
