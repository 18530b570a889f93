// A human-readable summary of a run's results (`chainsim info FILE`), and status names.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "io/hdf5_file.hpp"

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

// One line: a table cell or a summary must not be broken by a newline in a message.
std::string one_line(std::string s) {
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

}  // namespace

void print_info(const RunResults& r, std::ostream& os) {
  const std::size_t m = r.member_count();

  os << fmt::format("chainsim {} (git {}), Kokkos {}, backend {}: {}\n",
                    or_unknown(r.chainsim_version), or_unknown(r.git_revision),
                    or_unknown(r.kokkos_version), or_unknown(r.backend),
                    r.complete ? "complete" : "INCOMPLETE (checkpoint of an unfinished run)");
  const auto scene_lines = std::count(r.scene_text.begin(), r.scene_text.end(), '\n') +
                           (!r.scene_text.empty() && r.scene_text.back() != '\n' ? 1 : 0);
  std::string timing =
      fmt::format("wall time {:.3g} s, {:.3g} grain steps", r.wall_seconds, r.grain_steps);
  if (r.wall_seconds > 0)
    timing += fmt::format(" ({:.3g} grain steps/s)", r.grain_steps / r.wall_seconds);
  os << fmt::format("{}; scene text {} line{}\n", timing, scene_lines, scene_lines == 1 ? "" : "s");

  // Members by status, in code order.
  std::map<int, std::size_t> by_status;
  for (std::size_t i = 0; i < std::min(m, r.status_code.size()); ++i) ++by_status[r.status_code[i]];
  std::string counts;
  for (const auto& [code, n] : by_status)
    counts += fmt::format("{}{} {}", counts.empty() ? "" : ", ", n, status_text(code));
  os << fmt::format("{} member{}{}{}\n", m, m == 1 ? "" : "s", counts.empty() ? "" : ": ", counts);

  std::vector<std::string> observers;
  if (r.has_peaks) observers.push_back(fmt::format("peaks ({} grains)", r.peak_value.cols));
  if (r.has_pulse) observers.push_back(fmt::format("pulse ({} grains)", r.max_compression.cols));
  if (r.has_energy) observers.push_back(fmt::format("energy ({} samples)", r.energy_time.cols));
  if (r.has_front) observers.push_back(fmt::format("front ({} samples)", r.front_time.cols));
  if (!r.snapshot_request.empty())
    observers.push_back(fmt::format("snapshots at t = {}", list_times(r.snapshot_request)));
  std::string obs;
  for (const auto& o : observers) obs += (obs.empty() ? "" : "; ") + o;
  os << "observers: " << (obs.empty() ? "none" : obs) << '\n';
  if (r.checkpoint.present) {
    // read_results has verified the checksums of a checkpoint that has them (or refused the file).
    const Checkpoint& c = r.checkpoint;
    os << fmt::format("checkpoint: after sample {}, {} state blob{}; {}\n", c.samples_done, c.blobs.size(),
                      c.blobs.size() == 1 ? "" : "s",
                      c.unchecked ? "no checksums (written by an older chainsim): --resume refuses it"
                                  : "checksums hold");
  }
  if (m == 0) return;

  // The member table; the observer columns only for the observers present.
  auto column = [m](std::string header, bool right, auto cell) {
    Column c{std::move(header), right, {}};
    c.cells.reserve(m);
    for (std::size_t i = 0; i < m; ++i) c.cells.push_back(cell(i));
    return c;
  };
  auto at = [](const auto& v, std::size_t i) {
    return i < v.size() ? v[i] : std::decay_t<decltype(v[0])>{};
  };
  const MemberTable& mt = r.members;
  std::vector<Column> cols;
  cols.push_back(column("#", true, [](std::size_t i) { return std::to_string(i); }));
  cols.push_back(column("v_i", true, [&](std::size_t i) { return number(at(mt.v_i, i)); }));
  cols.push_back(column("p", true, [&](std::size_t i) { return number(at(mt.p, i)); }));
  cols.push_back(column("eta", true, [&](std::size_t i) { return number(at(mt.eta, i)); }));
  cols.push_back(
      column("N", true, [&](std::size_t i) { return std::to_string(at(mt.grains, i)); }));
  cols.push_back(column("dt", true, [&](std::size_t i) { return number(at(mt.dt, i)); }));
  cols.push_back(column("method", false, [&](std::size_t i) { return at(mt.method, i); }));
  cols.push_back(column("precision", false, [&](std::size_t i) { return at(mt.precision, i); }));
  cols.push_back(column("law", false, [&](std::size_t i) { return at(mt.law, i); }));
  if (r.has_peaks && r.peak_value.rows == m) {
    cols.push_back(column("peaks", true, [&](std::size_t i) {
      const double* row = r.peak_value.row(i);
      const auto found =
          std::count_if(row, row + r.peak_value.cols, [](double x) { return !std::isnan(x); });
      return fmt::format("{}/{}", found, at(mt.grains, i));
    }));
  }
  if (r.has_pulse && r.max_compression.rows == m) {
    cols.push_back(column("max compr.", true, [&](std::size_t i) {
      const double* row = r.max_compression.row(i);
      double largest = NAN;  // fmax skips NaN grains
      for (std::size_t g = 0; g < r.max_compression.cols; ++g) largest = std::fmax(largest, row[g]);
      return number(largest);
    }));
  }
  if (r.has_energy && r.energy_drift.rows == m) {
    cols.push_back(column("max|drift|", true, [&](std::size_t i) {
      const double* row = r.energy_drift.row(i);
      double worst = NAN;  // fmax skips NaN samples
      for (std::size_t s = 0; s < r.energy_drift.cols; ++s)
        worst = std::fmax(worst, std::fabs(row[s]));
      return std::isnan(worst) ? std::string("-") : fmt::format("{:.2e}", worst);
    }));
  }
  if (r.has_front && r.front_grain.rows == m) {
    cols.push_back(column("front", true, [&](std::size_t i) {
      const double* row = r.front_grain.row(i);
      for (std::size_t s = r.front_grain.cols; s-- > 0;)  // the last sample with a value
        if (!std::isnan(row[s])) return fmt::format("{:.0f}", row[s]);
      return std::string("-");
    }));
  }
  cols.push_back(column("status", false, [&](std::size_t i) {
    std::string s = i < r.status_code.size() ? status_text(r.status_code[i]) : "?";
    const std::string msg = one_line(at(r.status_message, i));
    return msg.empty() ? s : s + ": " + msg;
  }));
  print_table(cols, os);
}

}  // namespace chainsim
