#include "scene.hpp"

#include <fmt/format.h>
#include <pthread.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <deque>
#include <exception>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string_view>

// toml++ header-only: nothing new to load at run time (the MPI and GPU bundles stay as they are),
// and the fuzzer's sanitizers see the parser's code too. It bounds nesting (256 values deep) and
// validates UTF-8, which toml11 3.7.1 did not (stack overflow, heap over-read, quadratic time).
#define TOML_HEADER_ONLY 1
#include <toml++/toml.h>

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

// Sweepable keys in expansion order: the first varies slowest, the last fastest.
struct Axis {
  std::string section, key;
  std::function<void(MemberSpec&, const std::string& name, const Value&)> apply;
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
      {"chain", "p", [](MemberSpec& m, const std::string& n, const Value& v) {
         m.p = positive(n, v);
         if (m.p > 20) fail(n, repr(v), "contact exponents above 20 are not supported");
       }},
      {"chain", "b", [](MemberSpec& m, const std::string& n, const Value& v) { m.eta = positive(n, v); }},
      {"chain", "eta", [](MemberSpec& m, const std::string& n, const Value& v) { m.eta = positive(n, v); }},
      {"chain", "gravity", [](MemberSpec& m, const std::string& n, const Value& v) { m.gravity = non_negative(n, v); }},
      {"kick", "v_i", [](MemberSpec& m, const std::string& n, const Value& v) {
         m.v_i = non_negative(n, v);
       }},
      {"integrator", "method", [](MemberSpec& m, const std::string& n, const Value& v) {
         const std::string* s = string_of(v);
         if (!s) fail(n, repr(v), "must be a string: \"gear4\", \"gear6\" or \"verlet\"");
         if (*s != "gear4" && *s != "gear6" && *s != "verlet")
           fail(n, repr(v), "unknown method (gear4, gear6, verlet)");
         m.method = *s;
       }},
      {"integrator", "precision", [](MemberSpec& m, const std::string& n, const Value& v) {
         const std::string* s = string_of(v);
         if (!s || (*s != "double" && *s != "float")) fail(n, repr(v), "must be \"double\" or \"float\"");
         m.precision = *s == "float" ? Precision::Float : Precision::Double;
       }},
      {"integrator", "dt", [](MemberSpec& m, const std::string& n, const Value& v) {
         if (const std::string* s = string_of(v)) {
           if (*s != "auto") fail(n, repr(v), "must be a number or \"auto\"");
           m.auto_dt = true;
           return;
         }
         m.dt = positive(n, v);
       }},
      {"integrator", "accuracy", [](MemberSpec& m, const std::string& n, const Value& v) {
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

// "kick.v_i" and the like: bare keys (A-Z a-z 0-9 _ -) joined by dots, as the README's --set says.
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

// A member's quantities must be finite in its precision, and its static chain must not overlap
// itself: refused here, with the reason, rather than run and stopped at step 0.
void check_physics(const MemberSpec& m, std::size_t index, bool swept, const std::string& eta_key,
                   const std::function<std::string(const std::string&, double)>& text) {
  const std::string member = swept ? fmt::format(" (member {})", index) : "";
  const double limit = m.precision == Precision::Float ? double(FLT_MAX) : DBL_MAX;
  const char* kind = m.precision == Precision::Float ? "float" : "double";
  auto too_big = [&](double x) { return !(std::abs(x) <= limit); };
  const std::pair<std::string, double> given[] = {
      {"chain.mass", m.mass}, {"chain.diameter", m.diameter}, {"chain.gravity", m.gravity}, {"kick.v_i", m.v_i}};
  for (const auto& [key, x] : given)
    if (too_big(x)) fail(key, text(key, x), fmt::format("beyond a {} ({:.2g}){}", kind, limit, member));
  if (too_big(m.eta))
    fail(eta_key, text(eta_key, m.eta), fmt::format("makes eta = {:.3g}, beyond a {} ({:.2g}){}", m.eta, kind, limit, member));
  const double N = m.grains;
  const double weight = m.mass * m.gravity * N;         // the load on the bottom contact
  const double column = 0.5 * weight * m.diameter * N;  // potential energy of the column
  if (too_big(weight) || too_big(column))
    fail("chain.mass", text("chain.mass", m.mass),
         fmt::format("the weight m g N = {:.3g} or the column's energy m g D N^2 / 2 = {:.3g} (chain.grains = {}, "
                     "chain.gravity = {}, chain.diameter = {}{}) is beyond a {} ({:.2g})",
                     weight, column, m.grains, m.gravity, m.diameter, member, kind, limit));
  const double kinetic = 0.5 * m.mass * m.v_i * m.v_i;
  if (too_big(kinetic))
    fail("kick.v_i", text("kick.v_i", m.v_i),
         fmt::format("the kick's energy m v_i^2 / 2 = {:.3g} (chain.mass = {}{}) is beyond a {} ({:.2g})", kinetic,
                     m.mass, member, kind, limit));
  // The kick's collision force, eta o^p at its overlap o (m v_i^2 / 2 = eta o^(p+1) / (p+1)).
  const double o = std::pow((m.p + 1) * m.mass * m.v_i * m.v_i / (2 * m.eta), 1 / (m.p + 1));
  const double kick_force = m.eta * std::pow(o, m.p);
  const TimeScales ts = time_scales(m);
  if (too_big(kick_force) || too_big(ts.linear) || too_big(ts.kick))
    fail(eta_key, text(eta_key, m.eta),
         fmt::format("the contact force at the kick eta o^p = {:.3g} or a contact's frequency ({:.3g}, {:.3g}) "
                     "(chain.p = {}, chain.mass = {}{}) is beyond a {} ({:.2g})",
                     kick_force, ts.linear, ts.kick, m.p, m.mass, member, kind, limit));
  const double bottom = m.gravity > 0 ? std::pow(weight / m.eta, 1 / m.p) : 0.0;  // its static overlap
  if (!(bottom < m.diameter))
    fail("chain", "",
         fmt::format("the static chain overlaps itself{}: the bottom contact's overlap (m g N / eta)^(1/p) = {:.4g} is not "
                     "below chain.diameter = {} (chain.mass = {}, chain.gravity = {}, chain.grains = {}, eta = {:.6g}, "
                     "chain.p = {}); lighten or stiffen the chain",
                     member, bottom, m.diameter, m.mass, m.gravity, m.grains, m.eta, m.p));
}

Scene parse_here(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides) {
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

  // Stiffness: exactly one of b, eta, [chain.material].
  const bool has_b = read.find("chain", "b"), has_eta = read.find("chain", "eta"),
             has_material = read.find("chain", "material");
  if (int(has_b) + int(has_eta) + int(has_material) > 1)
    fail("chain", "", "give only one of b, eta and [chain.material]");

  // The sweep axes, in the fixed expansion order.
  std::vector<std::pair<const Axis*, std::vector<Value>>> sweeps;
  for (const Axis& axis : axes()) {
    const toml::node* v = read.find(axis.section, axis.key);
    if (!v) continue;
    sweeps.emplace_back(&axis, sweep_values(axis.section + "." + axis.key, *v));
    if (sweeps.back().second.size() > 1) scene.swept.push_back(axis.section + "." + axis.key);
  }
  if (!read.find("kick", "v_i")) fail("kick.v_i", "", "missing: the kick velocity of the top grain");
  if (!read.find("integrator", "dt")) fail("integrator.dt", "", "missing: the time step");

  scene.run.max_members = long(read.integer("run", "max_members", scene.run.max_members, 1, 1e12,
                                            "must be a whole number from 1 to 1e12"));
  double count = 1;
  for (const auto& s : sweeps) count *= double(s.second.size());
  if (count > double(scene.run.max_members))
    fail("run.max_members", read.text("run", "max_members", double(scene.run.max_members)),
         fmt::format("the sweeps make {} members; raise run.max_members to run them", count));

  // Material (paper Eq. 2-3, equal spheres): b = (2 / 5D) sqrt(R / 2), D = (3/2)(1 - s^2)/E.
  double material_b = 0;
  if (has_material) {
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
    material_b = 2.0 / (5.0 * D) * std::sqrt(radius / 2.0);
    if (!std::isfinite(material_b) || !(material_b > 0))
      fail("chain.material", "", fmt::format("radius {}, young {} and poisson {} give b = {}: not a finite number > 0",
                                             radius, young, poisson, material_b));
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
    // A key's text as written where it is one value, else this member's value.
    check_physics(m, scene.members.size(), count > 1,
                  has_material ? "chain.material" : has_b ? "chain.b" : "chain.eta", [&](const std::string& key, double value) {
      const std::size_t dot = key.find('.');
      const toml::node* v = read.find(key.substr(0, dot), key.substr(dot + 1));
      return v && !v->is_array() && !v->is_table() ? repr(*v) : fmt::format("{}", value);
    });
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
  const std::string t_end_text = read.text("run", "t_end", 0);
  if (!(run.t_end > 0) || !std::isfinite(run.t_end)) fail("run.t_end", t_end_text, "must be a finite number > 0");
  const bool sample_given = read.find("run", "sample_every");
  run.sample_every = read.number("run", "sample_every", run.t_end / 100);
  const std::string sample_text = read.text("run", "sample_every", run.sample_every);
  if (!(run.sample_every > 0) || run.sample_every > run.t_end)
    fail("run.sample_every", sample_text, fmt::format("must be > 0 and at most run.t_end = {}", t_end_text));
  if (run.t_end / run.sample_every > 1e6)
    fail("run.sample_every", sample_text, fmt::format("more than 1e6 samples in run.t_end = {}", t_end_text));
  run.active_window = read.boolean("run", "active_window", run.active_window);
  run.fused_host_kernel = read.boolean("run", "fused_host_kernel", run.fused_host_kernel);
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

  // The step and sample counts must fit: a run of 1e300 steps would do nothing and report ok.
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
    for (const auto& t : *snaps->as_array()) {
      const double x = Reader::as_number("observe.snapshots", t);
      if (!(x >= 0) || !std::isfinite(x))
        fail("observe.snapshots", repr(*snaps), fmt::format("time {} must be finite and >= 0", repr(t)));
      if (x > run.t_end)  // e.g. --set run.t_end shortened a scene: not an error, but say so
        scene.warnings.push_back(fmt::format("observe.snapshots: t = {} lies beyond run.t_end = {}, skipped", x, run.t_end));
      else
        obs.snapshots.push_back(x);
    }
  }

  scene.output_path = read.string("output", "path", "");
  return scene;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides) {
  Scene scene;
  // The tree is built, read and destroyed on the big stack (see kParserStack).
  on_big_stack(kParserStack, [&] { scene = parse_here(text, origin, overrides); });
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
