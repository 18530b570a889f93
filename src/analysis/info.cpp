// A human-readable summary of a run's results (`chainsim info FILE`), and status names.
#include "analysis/info.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "analysis/model_analysis.hpp"
#include "ensemble/laws.hpp"
#include "io/results_schema.hpp"

namespace chainsim {

const char* status_name(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::Running: return "running";
    case Status::NonFinite: return "non-finite";
    case Status::Overlap: return "overlap";
    case Status::EnergyDrift: return "energy-drift";
    case Status::Interrupted: return "interrupted";
  }
  return "unknown";
}

namespace {

// A code read from a file may be one this build does not know.
std::string status_text(int code) {
  const std::string name = status_name(static_cast<Status>(code));
  return name == "unknown" ? fmt::format("unknown({})", code) : name;
}

std::string or_unknown(const std::string& s) { return s.empty() ? "?" : s; }

// Newlines become spaces: a table cell or a summary must not be broken by a newline in a message.
std::string newlines_as_spaces(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return s;
}

std::string number(double x) { return std::isnan(x) ? "-" : fmt::format("{:.4g}", x); }

struct Column {
  std::string header;
  bool right_aligned;
  std::vector<std::string> cells;
};

// Columns are measured in code points, so UTF-8 names (say "Hertz–Mindlin") stay aligned.
std::size_t display_width(const std::string& s) {
  return static_cast<std::size_t>(
      std::count_if(s.begin(), s.end(), [](char ch) { return (ch & 0xC0) != 0x80; }));
}

void print_table(const std::vector<Column>& columns, std::ostream& os) {
  std::vector<std::size_t> width;
  for (const Column& c : columns) {
    std::size_t w = display_width(c.header);
    for (const std::string& s : c.cells) w = std::max(w, display_width(s));
    width.push_back(w);
  }
  const std::size_t rows = columns.empty() ? 0 : columns.front().cells.size();
  auto line = [&](auto cell) {
    std::string out = " ";
    for (std::size_t c = 0; c < columns.size(); ++c) {
      const std::string& s = cell(c);
      const std::string pad(width[c] - display_width(s), ' ');
      if (columns[c].right_aligned)
        out += " " + pad + s;
      else if (c + 1 == columns.size())
        out += " " + s;  // no trailing blanks
      else
        out += " " + s + pad;
    }
    os << out << '\n';
  };
  line([&](std::size_t c) -> const std::string& { return columns[c].header; });
  for (std::size_t r = 0; r < rows; ++r)
    line([&](std::size_t c) -> const std::string& { return columns[c].cells[r]; });
}

std::string list_times(const std::vector<double>& t) {
  constexpr std::size_t kShown = 8;
  std::string s;
  for (std::size_t i = 0; i < std::min(t.size(), kShown); ++i) s += (i ? ", " : "") + number(t[i]);
  if (t.size() > kShown) s += fmt::format(", ... ({} in all)", t.size());
  return s;
}

// The first line: provenance and whether the run finished; the second: timing and the scene.
void print_provenance(const RunResults& r, std::ostream& os) {
  os << fmt::format("chainsim {} (git {}), Kokkos {}, backend {}: {}\n", or_unknown(r.chainsim_version),
                    or_unknown(r.git_revision), or_unknown(r.kokkos_version), or_unknown(r.backend),
                    r.complete ? "complete" : "INCOMPLETE (checkpoint of an unfinished run)");
  const auto scene_lines = std::count(r.scene_text.begin(), r.scene_text.end(), '\n') +
                           (!r.scene_text.empty() && r.scene_text.back() != '\n' ? 1 : 0);
  std::string timing = fmt::format("wall time {:.3g} s, {:.3g} grain steps", r.wall_seconds, r.grain_steps);
  if (r.wall_seconds > 0) timing += fmt::format(" ({:.3g} grain steps/s)", r.grain_steps / r.wall_seconds);
  os << fmt::format("{}; scene text {} line{}\n", timing, scene_lines, scene_lines == 1 ? "" : "s");
}

// Members by status, in code order.
void print_status_counts(const RunResults& r, std::ostream& os) {
  const std::size_t m = r.member_count();
  std::map<int, std::size_t> by_status;
  for (std::size_t i = 0; i < std::min(m, r.status_code.size()); ++i) ++by_status[r.status_code[i]];
  std::string counts;
  for (const auto& [code, n] : by_status)
    counts += fmt::format("{}{} {}", counts.empty() ? "" : ", ", n, status_text(code));
  os << fmt::format("{} member{}{}{}\n", m, m == 1 ? "" : "s", counts.empty() ? "" : ": ", counts);
}

// observe.series: its grains (a range where they are one) and its stops.
std::string series_text(const RunResults& r) {
  const std::vector<std::int64_t>& g = r.series_grains;
  bool range = g.size() > 2;
  for (std::size_t k = 1; k < g.size(); ++k) range = range && g[k] == g[k - 1] + 1;
  std::string grains;
  if (range)
    grains = fmt::format("{} to {}", g.front(), g.back());
  else
    for (std::size_t k = 0; k < g.size(); ++k) grains += fmt::format("{}{}", k ? ", " : "", g[k]);
  return fmt::format("series (grain{} {}; {} stops)", g.size() == 1 ? "" : "s", grains, r.series_time.cols);
}

// The observers present, from the schema: each observer's group with its extent (the first
// dataset's columns: grains or samples; the snapshot times).
void print_observers(const RunResults& r, std::ostream& os) {
  std::vector<std::string> observers;
  const schema::Presence* listed = nullptr;
  for (const schema::Dataset& d : schema::datasets()) {
    if (!d.presence->observer || d.presence == listed || !d.present(r)) continue;
    listed = d.presence;
    const std::string group = d.group().substr(1);
    const schema::Field f = d.of(r);
    if (d.shape == schema::Shape::K)
      observers.push_back(fmt::format("{} at t = {}{}", group, list_times(*std::get<std::vector<double>*>(f)),
                                      r.has_snapshot_acceleration ? ", with acceleration" : ""));
    else if (d.shape == schema::Shape::G)
      observers.push_back(series_text(r));
    else if (const Table* const* t = std::get_if<Table*>(&f))
      observers.push_back(
          fmt::format("{} ({} {})", group, (*t)->cols, d.shape == schema::Shape::MxS ? "samples" : "grains"));
    else
      observers.push_back(group);
  }
  std::string obs;
  for (const auto& o : observers) obs += (obs.empty() ? "" : "; ") + o;
  os << "observers: " << (obs.empty() ? "none" : obs) << '\n';
}

void print_checkpoint(const RunResults& r, std::ostream& os) {
  if (!r.checkpoint.present) return;
  // read_results has verified the checksums of a checkpoint that has them (or refused the file).
  const Checkpoint& c = r.checkpoint;
  os << fmt::format(
      "checkpoint: after sample {}, {} state blob{}; {}\n", c.samples_done, c.blobs.size(),
      c.blobs.size() == 1 ? "" : "s",
      c.unchecked ? "no checksums (written by an older chainsim): --resume refuses it" : "checksums hold");
}

// The member table's observer columns: a one-cell summary of a per-grain or per-sample dataset
// each, shown where the file has the dataset.
struct Summary {
  const char* dataset;
  const char* header;
  std::string (*cell)(const RunResults& r, const Table& t, std::size_t member);
};
// A member's last sample with a value (NaN where none has one).
double last_value(const Table& t, std::size_t i) {
  for (std::size_t s = t.cols; s-- > 0;)
    if (!std::isnan(t(i, s))) return t(i, s);
  return NAN;
}

const Summary kSummaries[] = {
    {"/peaks/value", "peaks",
     [](const RunResults& r, const Table& t, std::size_t i) {
       const auto found = std::count_if(t.row(i), t.row(i) + t.cols, [](double x) { return !std::isnan(x); });
       return fmt::format("{}/{}", found, i < r.members.grains.size() ? r.members.grains[i] : 0);
     }},
    {"/pulse/max_compression", "max compr.",
     [](const RunResults&, const Table& t, std::size_t i) {
       double largest = NAN;  // fmax skips NaN grains
       for (std::size_t g = 0; g < t.cols; ++g) largest = std::fmax(largest, t(i, g));
       return number(largest);
     }},
    {"/energy/drift", "max|drift|",
     [](const RunResults&, const Table& t, std::size_t i) {
       double worst = NAN;  // fmax skips NaN samples
       for (std::size_t s = 0; s < t.cols; ++s) worst = std::fmax(worst, std::fabs(t(i, s)));
       return std::isnan(worst) ? std::string("-") : fmt::format("{:.2e}", worst);
     }},
    {"/striker/velocity", "striker v_end/v",  // the restitution, sign kept (< 0: it bounced back)
     [](const RunResults& r, const Table& t, std::size_t i) {
       const double v = last_value(t, i);
       if (std::isnan(v) || i >= r.striker_speed.size()) return std::string("-");
       return fmt::format("{:+.4f}", v / r.striker_speed[i]);
     }},
    {"/losses/dissipated", "dissipated",  // what the losses took by the end, of E(0) where /energy has it
     [](const RunResults& r, const Table& t, std::size_t i) {
       const double d = last_value(t, i);
       if (std::isnan(d)) return std::string("-");
       const bool share =
           r.has_energy && r.energy_total.rows == t.rows && r.energy_total.cols > 0 && r.energy_total(i, 0) > 0;
       return share ? fmt::format("{:.4g} ({:.1f}%)", d, 100 * d / r.energy_total(i, 0)) : fmt::format("{:.4g}", d);
     }},
    {"/drive/work", "work",  // what the drive put in by the end
     [](const RunResults&, const Table& t, std::size_t i) {
       const double w = last_value(t, i);
       return std::isnan(w) ? std::string("-") : fmt::format("{:.4g}", w);
     }},
    {"/front/grain", "front",
     [](const RunResults&, const Table& t, std::size_t i) {
       const double g = last_value(t, i);
       return std::isnan(g) ? std::string("-") : fmt::format("{:.0f}", g);
     }},
};

// A member's kernel family (kernels/families.hpp), as the ensemble picks it (family_of) from what
// the file holds of the member: p, gravity and mass, the law column's bond, the model summary's
// precompression and damping, its grain masses, and the scene's run.grain_masses_always.
std::string family_name(const RunResults& r, std::size_t i) {
  const MemberTable& t = r.members;
  if (i >= t.p.size() || i >= t.law.size() || i >= t.gravity.size() || i >= t.mass.size()) return "?";
  MemberSpec m;
  m.p = t.p[i], m.gravity = t.gravity[i], m.mass = t.mass[i];
  const std::pair<const char*, Potential> bonds[] = {{"fput", Potential::Fput},
                                                     {"toda", Potential::Toda},
                                                     {"morse", Potential::Morse},
                                                     {"lennard_jones", Potential::LennardJones}};
  for (const auto& [name, potential] : bonds)
    if (t.law[i] == name) m.lattice.potential = potential;
  const std::string summary = i < r.model_summary.size() ? r.model_summary[i] : "";
  if (summary.find("precompression F0 = ") != std::string::npos) m.precompression = 1;
  if (summary.find("damping ") != std::string::npos) m.damping.contact = 1;
  if (r.has_grains && i < r.grain_mass.rows && i < t.grains.size()) {
    auto profile = std::make_shared<GrainProfile>();
    for (int g = 0; g < t.grains[i] && std::size_t(g) < r.grain_mass.cols; ++g)
      profile->mass.push_back(r.grain_mass(i, g));
    if (!profile->mass.empty()) m.profile = profile;
  }
  const bool always = r.scene_text.find("grain_masses_always = true") != std::string::npos ||
                      r.scene_text.find("grain_masses_always=true") != std::string::npos;
  const int f = family_of(m, always);
  return f >= 0 ? kFamilies[f].name : "?";
}

void print_members(const RunResults& r, std::ostream& os) {
  const std::size_t m = r.member_count();
  auto column = [m](std::string header, bool right, auto cell) {
    Column c{std::move(header), right, {}};
    c.cells.reserve(m);
    for (std::size_t i = 0; i < m; ++i) c.cells.push_back(cell(i));
    return c;
  };
  auto at = [](const auto& v, std::size_t i) { return i < v.size() ? v[i] : std::decay_t<decltype(v[0])>{}; };
  const MemberTable& mt = r.members;
  std::vector<Column> cols;
  cols.push_back(column("#", true, [](std::size_t i) { return std::to_string(i); }));
  cols.push_back(column("v_i", true, [&](std::size_t i) { return number(at(mt.v_i, i)); }));
  // A lattice member's bond is in its model column: the power law's p and eta are not its own.
  auto power_law = [&](std::size_t i) { return !parse_model(at(mt.law, i), "").lattice(); };
  cols.push_back(column("p", true, [&](std::size_t i) { return power_law(i) ? number(at(mt.p, i)) : "-"; }));
  cols.push_back(column("eta", true, [&](std::size_t i) { return power_law(i) ? number(at(mt.eta, i)) : "-"; }));
  cols.push_back(column("N", true, [&](std::size_t i) { return std::to_string(at(mt.grains, i)); }));
  cols.push_back(column("dt", true, [&](std::size_t i) { return number(at(mt.dt, i)); }));
  cols.push_back(column("method", false, [&](std::size_t i) { return at(mt.method, i); }));
  cols.push_back(column("precision", false, [&](std::size_t i) { return at(mt.precision, i); }));
  cols.push_back(column("law", false, [&](std::size_t i) { return at(mt.law, i); }));
  cols.push_back(column("kernel family", false, [&](std::size_t i) { return family_name(r, i); }));
  for (const Summary& s : kSummaries)
    for (const schema::Dataset& d : schema::datasets()) {
      if (d.path != std::string(s.dataset) || !d.present(r)) continue;
      const Table& t = *std::get<Table*>(d.of(r));
      if (t.rows == m) cols.push_back(column(s.header, true, [&](std::size_t i) { return s.cell(r, t, i); }));
    }
  if (r.has_model) cols.push_back(column("model", false, [&](std::size_t i) { return at(r.model_summary, i); }));
  cols.push_back(column("status", false, [&](std::size_t i) {
    std::string s = i < r.status_code.size() ? status_text(r.status_code[i]) : "?";
    const std::string msg = newlines_as_spaces(at(r.status_message, i));
    return msg.empty() || msg == s ? s : s + ": " + msg;  // a finished member's message is "ok" itself
  }));
  print_table(cols, os);
}

}  // namespace

void print_info(const RunResults& r, std::ostream& os) {
  print_provenance(r, os);
  print_status_counts(r, os);
  print_observers(r, os);
  print_checkpoint(r, os);
  if (r.member_count() > 0) print_members(r, os);
}

}  // namespace chainsim
