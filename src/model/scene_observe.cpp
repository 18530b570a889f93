// [observe]'s ranges: snapshot times as { every = dt } or { linear = [a, b], count = n }, and
// [observe.series], the chosen grains' time series (issue 28).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {
namespace {

constexpr double kMaxSnapshots = 1e6;
// Values of one series quantity (members x stops x grains): 8e8 bytes each, 4 GB for the five.
constexpr double kMaxSeriesValues = 1e8;

// A whole number in [lo, hi] under `name`, or the failure `what`.
long long whole(const std::string& name, const toml::node& v, double lo, double hi, const std::string& what) {
  const double x = Reader::as_number(name, v);
  if (!(x >= lo && x <= hi) || x != std::floor(x)) fail(name, repr(v), what);
  return static_cast<long long>(x);
}

// { first = a, last = b }: grains a to b (1-based), or a list of grain numbers.
std::vector<long long> series_grains(const toml::node& v) {
  const std::string name = "observe.series.grains";
  if (!v.is_table()) return grain_list(name, v);
  const toml::table& t = *v.as_table();
  for (auto&& [key, sub] : t)
    if (key.str() != "first" && key.str() != "last")
      fail(name + "." + std::string(key.str()), repr(sub), "unknown key in a grain range (first, last)");
  if (!t.contains("first") || !t.contains("last"))
    fail(name, repr(v), "a grain range is { first = a, last = b } (1 = the top grain)");
  const char* why = "must be a grain number: grains are numbered from 1 (the top)";
  const long long first = whole(name + ".first", *t.get("first"), 1, 1e8, why);
  const long long last = whole(name + ".last", *t.get("last"), 1, 1e8, why);
  if (last < first) fail(name, repr(v), "an empty range: last must be at least first");
  std::vector<long long> out;
  for (long long n = first; n <= last; ++n) out.push_back(n);
  return out;
}

}  // namespace

std::vector<double> snapshot_range(const toml::node& v, double t_end) {
  const std::string name = "observe.snapshots";
  const toml::table& t = *v.as_table();
  for (auto&& [key, sub] : t)
    if (key.str() != "every" && key.str() != "linear" && key.str() != "count")
      fail(name + "." + std::string(key.str()), repr(sub), "unknown key in a range of times (every; linear, count)");
  const char* form = "a range of times is { every = dt } or { linear = [a, b], count = n }";
  std::vector<double> times;
  if (t.contains("every")) {
    if (t.size() != 1) fail(name, repr(v), form);
    const double every = Reader::as_number(name + ".every", *t.get("every"));
    if (!(every > 0) || !(every <= t_end))
      fail(name + ".every", repr(*t.get("every")), fmt::format("must be > 0 and at most run.t_end = {}", t_end));
    const double n = std::floor(t_end / every * (1 + 1e-12));  // as the samples: k every, t = 0 first
    if (n + 1 > kMaxSnapshots) fail(name + ".every", repr(*t.get("every")), "more than 1e6 snapshots");
    for (long k = 0; k <= long(n); ++k) times.push_back(double(k) * every);
    return times;
  }
  if (!t.contains("linear") || !t.contains("count") || t.size() != 2) fail(name, repr(v), form);
  const toml::node& ends = *t.get("linear");
  if (!ends.is_array() || ends.as_array()->size() != 2)
    fail(name + ".linear", repr(ends), "a range needs two end points [a, b]");
  const double a = Reader::as_number(name + ".linear", *ends.as_array()->get(0));
  const double b = Reader::as_number(name + ".linear", *ends.as_array()->get(1));
  if (!(a >= 0 && b >= a) || !std::isfinite(b))
    fail(name + ".linear", repr(ends), "the end points must be finite times with 0 <= a <= b");
  const long n =
      long(whole(name + ".count", *t.get("count"), 1, kMaxSnapshots, "must be a whole number from 1 to 1e6"));
  for (long k = 0; k < n; ++k) {  // as a sweep's linear range, the end points exact
    const double f = n == 1 ? 0.0 : double(k) / double(n - 1);
    times.push_back(k == 0 ? a : k == n - 1 ? b : a + f * (b - a));
  }
  return times;
}

void read_series(const Reader& read, Scene& scene) {
  const toml::table* table = read.table("observe.series");
  if (!table) return;
  SeriesSpec& series = scene.observe.series;
  const toml::node* g = read.find("observe.series", "grains");
  if (!g) fail("observe.series.grains", "", "missing: the grains to record ([1, 5] or { first = 1, last = 100 })");
  const std::vector<long long> grains = series_grains(*g);
  std::set<long long> seen;
  for (long long n : grains)
    if (!seen.insert(n).second) fail("observe.series.grains", repr(*g), fmt::format("grain {} is listed twice", n));
  for (std::size_t k = 0; k < scene.members.size(); ++k)
    if (*seen.rbegin() > scene.members[k].grains)
      fail("observe.series.grains", repr(*g),
           fmt::format("grain {} is beyond the {} grains of {}", *seen.rbegin(), scene.members[k].grains,
                       scene.members.size() > 1 ? fmt::format("member {}", k) : "the chain"));
  for (long long n : grains) series.grains.push_back(int(n - 1));
  if (const toml::node* k = read.find("observe.series", "every_steps"))
    series.every_steps = whole("observe.series.every_steps", *k, 1, 1e15, "must be a whole number of steps >= 1");
  // Each member's stops: the samples (t = 0 too) and, with every_steps, every k steps.
  double stops = 0;
  const double samples = double(sample_times(scene).size()) + 1;
  for (const MemberSpec& m : scene.members)
    stops = std::max(stops, samples + (series.every_steps > 0 ? double(m.steps / series.every_steps) : 0.0));
  const double values = stops * double(grains.size()) * double(scene.members.size());
  if (values > kMaxSeriesValues)
    fail(series.every_steps > 0 ? "observe.series.every_steps" : "observe.series.grains",
         series.every_steps > 0 ? read.text("observe.series", "every_steps", 0) : repr(*g),
         fmt::format("{:.3g} values per quantity ({:.3g} stops x {} grains x {} members); at most 1e8", values, stops,
                     grains.size(), scene.members.size()));
}

}  // namespace detail
}  // namespace chainsim
