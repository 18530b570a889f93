// The scene's TOML layer: values read and quoted as the user wrote them, numbers checked, keys
// known or refused, --set assignments applied, and every error one line naming key and value.
#include "model/scene_toml.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <sstream>
#include <string_view>

namespace chainsim {
namespace detail {
namespace {

// The length of the well-formed UTF-8 sequence at s[i], 0 if there is none (Unicode 15, table
// 3-7: no overlong forms, no surrogates D800..DFFF, nothing above U+10FFFF, none cut short).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto at = [&](std::size_t k) { return k < s.size() ? static_cast<unsigned char>(s[k]) : 0x100u; };
  const unsigned c = at(i);
  if (c < 0x80) return 1;
  unsigned lo = 0x80, hi = 0xBF;  // the range of the second byte
  std::size_t n;
  if (c >= 0xC2 && c <= 0xDF)
    n = 2;
  else if (c >= 0xE0 && c <= 0xEF)
    n = 3, lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
  else if (c >= 0xF0 && c <= 0xF4)
    n = 4, lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
  else
    return 0;
  if (at(i + 1) < lo || at(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (at(i + k) < 0x80 || at(i + k) > 0xBF) return 0;
  return n;
}

}  // namespace

std::size_t invalid_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_length(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

std::string escaped(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const std::size_t n = utf8_length(s, i);
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else if (c == '\t')
      out += "\\t";
    else if (c < 0x20 || c == 0x7F || n == 0)
      out += fmt::format("\\x{:02X}", c);
    else
      out.append(s.substr(i, n));
    i += n == 0 ? 1 : n;
  }
  return out;
}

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

namespace {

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

}  // namespace

QuotedAsWritten::QuotedAsWritten(const Sources& sources) { g_sources = &sources; }
QuotedAsWritten::~QuotedAsWritten() { g_sources = nullptr; }

std::string repr(const toml::node& v) {
  if (g_sources)
    if (const std::string_view lit = g_sources->literal(v);
        !lit.empty() && (!v.is_table() || v.as_table()->is_inline()))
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

namespace {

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

}  // namespace

// Subnormals (down to 4.9e-324) are representable, if with fewer digits, and pass. Iterative:
// dotted keys nest deep.
void check_numbers(const toml::node& root, std::vector<std::string_view> path, const Sources& src) {
  struct Item {
    const toml::node* node;
    std::size_t depth;     // path entries above it
    std::string_view key;  // empty for a list element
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
        fail(joined(path), std::string(lit),
             "underflows to 0: a double holds magnitudes from 4.9e-324 (subnormal) to 1.8e308");
    }
  }
}

namespace {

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
      {"drive", {"grains", "wall", "amplitude", "period", "shape", "phase", "start", "end", "ramp"}},
      {"initial", {"velocity", "displacement", "random", "file", "text_file"}},
      {"initial.velocity", {"grains", "values"}},
      {"initial.displacement", {"grains", "values"}},
      {"initial.random", {"velocity", "displacement", "seed"}},
      {"integrator", {"method", "dt", "precision", "accuracy"}},
      {"run",
       {"t_end", "sample_every", "active_window", "fused_host_kernel", "grain_masses_always", "team_scratch",
        "window_margin", "window_tolerance", "max_members", "max_energy_drift", "checkpoint_every",
        "checkpoint_wall_seconds"}},
      {"observe",
       {"leading_peak", "energy", "front", "pulse", "snapshots", "snapshot_acceleration", "peak_threshold", "series"}},
      {"observe.series", {"grains", "every_steps"}},
      {"output", {"path"}},
  };
  return keys;
}

std::string from_set(const SetKeys& sets, const std::string& name) {
  for (const auto& [key, assignment] : sets)
    if (key == name || key.rfind(name + ".", 0) == 0 || name.rfind(key + ".", 0) == 0)
      return " (from --set " + assignment + ")";
  return "";
}

}  // namespace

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
    if (name == "drive" && sub.is_array()) {  // [[drive]]: each entry a table of [drive]'s keys
      const toml::array& entries = *sub.as_array();
      if (entries.empty()) fail(name, repr(sub), "an empty list of drives: give [drive] or [[drive]] tables");
      for (std::size_t k = 0; k < entries.size(); ++k) {
        const std::string entry = fmt::format("drive[{}]", k + 1);
        if (!entries.get(k)->is_table()) fail(entry, repr(*entries.get(k)), "must be a table ([[drive]])");
        for (auto&& [k2, v2] : *entries.get(k)->as_table())
          if (!keys.at("drive").count(std::string(k2.str())))
            fail(entry + "." + std::string(k2.str()), "", "unknown key in [[drive]]" + from_set(sets, name));
      }
      continue;
    }
    if (keys.count(name)) {
      if (!sub.is_table()) fail(name, repr(sub), "must be a table ([" + name + "])" + from_set(sets, name));
      reject_unknown(*sub.as_table(), name, sets);
    }
  }
}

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
  if (!set_key.empty())
    fail(set_key, std::string(trim(line.substr(std::min(line.size(), std::size_t(8))))), "--set: " + why);
  const std::string where = fmt::format("{}:{}:{}", origin, begin.line, begin.column);
  std::size_t eq_column = 1;  // toml++ counts code points
  for (std::size_t i = 0; i < eq && i < line.size(); ++i)
    eq_column += (static_cast<unsigned char>(line[i]) & 0xC0) != 0x80;
  if (eq != std::string_view::npos && line.find_first_of("[\"'") > eq && begin.column > eq_column) {
    const std::string key(trim(line.substr(0, eq)));
    fail(section.empty() ? key : section + "." + key, std::string(trim(line.substr(eq + 1))),
         fmt::format("not valid TOML: {} ({})", why, where));
  }
  fail(where, "", fmt::format("not valid TOML: {}{}", why, line.empty() ? "" : ": \"" + shown(trim(line)) + "\""));
}

namespace {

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

}  // namespace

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
        why.find("could not be interpreted") != std::string::npos ||
        why.find("not representable") != std::string::npos || why.find("nested") != std::string::npos)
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

}  // namespace detail
}  // namespace chainsim
