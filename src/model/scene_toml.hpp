// The scene's TOML layer (model/ internal: the scene's parser alone includes it): the texts the
// nodes came from, a value quoted as written, the reader of one key, and the errors, one line
// naming the key and the value: "chain.p = -1: must be > 0".
#pragma once

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "model/scene.hpp"
#include "model/toml.hpp"

namespace chainsim {
namespace detail {

// Byte offset of the first byte that is not well-formed UTF-8, or npos. toml++ checks too; this
// names the byte, and covers the bare --set strings that toml++ never sees.
std::size_t invalid_utf8(std::string_view s);
// Control characters and ill-formed bytes escaped, so that a message stays one line of text
// whatever the user wrote.
std::string escaped(std::string_view s);
// A value as quoted in a message: one line, at most ~100 bytes (cut on a character boundary).
std::string shown(std::string_view s);
// Throws the SceneError "KEY = VALUE: WHY" ("KEY: WHY" where value is empty).
[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why);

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

// While it lives, repr() quotes a node as written in `sources` (a parse, on its own thread).
class QuotedAsWritten {
 public:
  explicit QuotedAsWritten(const Sources& sources);
  ~QuotedAsWritten();
  QuotedAsWritten(const QuotedAsWritten&) = delete;
  QuotedAsWritten& operator=(const QuotedAsWritten&) = delete;
};

// A node as the user wrote it (one line), else as TOML would write it.
std::string repr(const toml::node& v);
// "a string", "a number", ...: what a node is, for "must be X, not Y".
std::string type_name(const toml::node& v);

// toml++ refuses numbers beyond the int64 and double ranges, but a decimal that underflows comes
// back as 0 (1e-400): refuse it by the key and the text written.
void check_numbers(const toml::node& root, std::vector<std::string_view> path, const Sources& src);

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

// The --set assignments by key, to say where a bad key came from.
using SetKeys = std::vector<std::pair<std::string, std::string>>;

// Every key of `t` (the section `section`, "" for the root) must be one the scene admits.
void reject_unknown(const toml::table& t, const std::string& section, const SetKeys& sets);

// A list of finite numbers (each > 0 where `positive`), at least one.
std::vector<double> number_list(const std::string& name, const toml::node& v, bool positive);
// Grain numbers, 1-based (the range up to N is checked per member, where N is known).
std::vector<long long> grain_list(const std::string& name, const toml::node& v);
// SECTION.seed: a whole number from 0 to 9.2e18 (0 where not given).
std::uint64_t seed_of(const Reader& read, const std::string& section);

// A toml++ parse error as one line naming the key and the text: "run.t_end = 1e400: ...".
[[noreturn]] void parse_failed(const toml::parse_error& e, std::string_view text, const std::string& origin,
                               const std::string& set_key);

// One --set KEY=VALUE applied to the scene's tree: VALUE is TOML, or a bare string; its text is
// kept in `texts` (the nodes' sources point into it) and its key in `set_keys`.
void set_override(toml::table& root, const std::string& assignment, std::deque<std::string>& texts, Sources& sources,
                  SetKeys& set_keys);

}  // namespace detail
}  // namespace chainsim
