// `chainsim tradeoff SCENE`: speed against accuracy, measured. Every integrator x time step x
// precision runs the scene's chain and kicks; each is timed and compared with a reference
// (gear6 at a sixteenth of the smallest dt, itself checked against gear6 at an eighth).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cstdlib>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "analysis/analysis.hpp"
#include "chainsim_config.hpp"
#include "cli/commands.hpp"
#include "cli/plots.hpp"
#include "common/process.hpp"
#include "ensemble/run.hpp"
#include "io/json.hpp"
#include "io/posix_files.hpp"
#include "io/scene_files.hpp"
#include "model/scene.hpp"

namespace chainsim {
namespace {

struct TradeoffArgs {
  std::string scene, json, plot;
  std::vector<std::string> sets;
  std::vector<double> factors = {4, 2, 1, 0.5, 0.25};
  double exponent_target = 1e-3, peak_target = 1e-4;
  int repeat = 3;  // timings are medians of this many runs (the machine is shared and noisy)
};

struct Row {
  std::string method, precision;
  double dt = 0, wall = 0, grain_steps = 0, rate = 0, drift = NAN;
  std::vector<double> peak_error;  // per depth, worst over kicks
  double exponent_error = NAN;     // worst over kicks
  int unstable = 0;
};

const std::vector<int> kDepths = {100, 500, 1000};

double max_drift(const RunResults& r) {
  double d = 0;
  for (double x : r.energy_drift.data)
    if (std::isfinite(x)) d = std::max(d, std::abs(x));
  return d;
}

// The scene's kicks on its first member's chain, integrated by whatever each row asks.
struct Trials {
  Scene base;
  std::vector<double> kicks;
  MemberSpec chain;

  explicit Trials(const TradeoffArgs& a) : base(load_scene(a.scene, a.sets, scene_file_readers())) {
    base.observe.energy = true;
    base.observe.leading_peak = true;
    base.observe.snapshots.clear();
    for (const MemberSpec& m : base.members)
      if (std::find(kicks.begin(), kicks.end(), m.v_i) == kicks.end()) kicks.push_back(m.v_i);
    chain = base.members.front();
  }

  Scene with(Method method, Precision precision, double dt) const {
    Scene s = base;
    s.members.clear();
    for (double v : kicks) {
      MemberSpec m = chain;
      m.v_i = v, m.method = method, m.precision = precision, m.dt = dt, m.auto_dt = false;
      s.members.push_back(m);
    }
    s.text += fmt::format("\n# tradeoff {} {} dt={}", method_name(method),
                          precision == Precision::Float ? "float" : "double", dt);
    return s;
  }
};

// The reference every row is scored against, and its fits.
struct Reference {
  RunResults run;
  Analysis fit;
};

// The larger of two errors, NaN (not measured) if either is: a missed peak is no error of 0.
double worse(double a, double b) { return std::isnan(a) || std::isnan(b) ? NAN : std::max(a, b); }
double worst_of(const std::vector<double>& errors) {
  double w = 0;
  for (double e : errors) w = worse(w, e);
  return w;
}

// A row's errors against the reference: the worst over kicks of the peak at each depth and of the
// exponent; NaN where a kick went unstable or the row has no value where the reference has one.
void score(const RunResults& r, const Analysis& fit, const Reference& ref, std::size_t kicks, Row& row) {
  row.peak_error.assign(kDepths.size(), 0.0);
  row.exponent_error = 0;
  for (std::size_t k = 0; k < kicks; ++k) {
    if (r.status_code[k] != int(Status::Ok)) {
      row.unstable++;
      continue;
    }
    for (std::size_t d = 0; d < kDepths.size(); ++d) {
      const int i = kDepths[d] - 1;  // within the chain and reached by the reference (check_reference)
      const double x = r.peak_value(k, i), y = ref.run.peak_value(k, i);
      row.peak_error[d] = worse(row.peak_error[d], std::abs(x / y - 1));
    }
    row.exponent_error =
        worse(row.exponent_error, std::abs(fit.members[k].peak.exponent - ref.fit.members[k].peak.exponent));
  }
  if (row.unstable) row.exponent_error = NAN, row.peak_error.assign(kDepths.size(), NAN);
}

// The depths scored must lie in the chain (before any work) ...
void check_depths(const Trials& trials) {
  const int grains = trials.chain.grains;
  if (grains < kDepths.back())
    throw SceneError(
        fmt::format("chain.grains = {}: tradeoff scores the leading peak at grains {}: the chain needs at "
                    "least {} grains (--set chain.grains={})",
                    grains, fmt::join(kDepths, ", "), kDepths.back(), kDepths.back()));
}

// ... and the reference must have measured each of them, and the exponent, for every kick: else
// every row would be scored against nothing.
void check_reference(const Trials& trials, const Reference& ref, double dt) {
  for (std::size_t k = 0; k < trials.kicks.size(); ++k) {
    const double v = trials.kicks[k];
    if (ref.run.status_code[k] != int(Status::Ok))
      throw SceneError(
          fmt::format("kick.v_i = {}: the reference (gear6, dt = {:.3g}) did not finish it (status {}): "
                      "tradeoff needs a scene that runs",
                      v, dt, status_name(static_cast<Status>(ref.run.status_code[k]))));
    for (const int depth : kDepths)
      if (!std::isfinite(ref.run.peak_value(k, depth - 1)))
        throw SceneError(
            fmt::format("run.t_end = {}: the leading peak of kick.v_i = {} does not reach grain {} by "
                        "then (the reference, gear6 dt = {:.3g}): tradeoff scores it there; run longer",
                        trials.base.run.t_end, v, depth, dt));
    if (!std::isfinite(ref.fit.members[k].peak.exponent))
      throw SceneError(
          fmt::format("kick.v_i = {}: the reference (gear6, dt = {:.3g}) gives no speed exponent to "
                      "score against (its leading peak's fit failed)",
                      v, dt));
  }
}

// Every method x precision x dt factor: timed (median of a.repeat runs) and scored.
std::vector<Row> measure_rows(const TradeoffArgs& a, const Trials& trials, const Reference& ref) {
  std::vector<Row> rows;
  for (Precision precision : {Precision::Double, Precision::Float})
    for (Method method : kMethods)
      for (double f : a.factors) {
        Row row;
        row.method = method_name(method);
        row.precision = precision == Precision::Float ? "float" : "double";
        row.dt = trials.chain.dt * f;
        const Scene scene = trials.with(method, precision, row.dt);
        const RunResults r = run_scene(scene);
        std::vector<double> walls{r.wall_seconds};
        for (int k = 1; k < a.repeat; ++k) walls.push_back(run_scene(scene).wall_seconds);
        std::sort(walls.begin(), walls.end());
        row.wall = walls[walls.size() / 2];
        row.grain_steps = r.grain_steps;
        row.rate = r.grain_steps / r.wall_seconds;
        row.drift = max_drift(r);
        score(r, analyze(r, AnalysisOptions{}), ref, trials.kicks.size(), row);
        rows.push_back(row);
        print_or_drop(stderr, "  {} {} dt={:.3g}: {:.2f} s\n", row.method, row.precision, row.dt, row.wall);
      }
  return rows;
}

// Convergence order per method and precision: slope of the worst peak error against dt.
std::map<std::string, double> convergence_orders(const std::vector<Row>& rows) {
  std::map<std::string, double> order;
  for (const Row& head : rows) {
    const std::string key = head.method + " " + head.precision;
    if (order.count(key)) continue;
    std::vector<double> dts, worst;
    for (const Row& r : rows) {
      const double e = worst_of(r.peak_error);
      if (r.method + " " + r.precision != key || !(e > 1e-13) || !std::isfinite(e)) continue;
      dts.push_back(r.dt), worst.push_back(e);
    }
    const PowerLawFit fit = fit_power_law(dts, worst);
    order[key] = fit.ok() ? fit.exponent : NAN;
  }
  return order;
}

void print_table(const std::vector<Row>& rows, const std::map<std::string, double>& order) {
  print_or_drop(stdout, "{:<7} {:<6} {:>9} {:>8} {:>10} {:>9} {:>9} {:>9} {:>9} {:>10}\n", "method", "prec", "dt",
                "wall s", "gs/s", "|drift|", "err@100", "err@500", "err@1000", "exp. err");
  for (const Row& r : rows)
    print_or_drop(stdout, "{:<7} {:<6} {:>9.3g} {:>8.2f} {:>10.3g} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>10.2e}{}\n",
                  r.method, r.precision, r.dt, r.wall, r.rate, r.drift, r.peak_error[0], r.peak_error[1],
                  r.peak_error[2], r.exponent_error, r.unstable ? fmt::format("  ({} unstable)", r.unstable) : "");
  print_or_drop(stdout, "convergence order (peak error vs dt):");
  for (const auto& [k, v] : order) print_or_drop(stdout, "  {} {:.2f}", k, v);
  print_or_drop(stdout, "\n");
}

// The answer: the cheapest row meeting both targets (null if none).
const Row* recommend(const std::vector<Row>& rows, const TradeoffArgs& a) {
  const Row* best = nullptr;
  for (const Row& r : rows) {
    const double peak = worst_of(r.peak_error);
    if (r.unstable || !(peak <= a.peak_target) || !(r.exponent_error <= a.exponent_target)) continue;
    if (!best || r.wall < best->wall) best = &r;
  }
  if (best)
    print_or_drop(stdout,
                  "recommendation for exponent error <= {:g} and peak error <= {:g}: {} {} dt = {:.3g} ({:.2f} s, "
                  "{:.3g} grain-steps/s)\n",
                  a.exponent_target, a.peak_target, best->method, best->precision, best->dt, best->wall, best->rate);
  else
    print_or_drop(stdout,
                  "no setting in the table meets exponent error <= {:g} and peak error <= {:g}: try smaller dt\n",
                  a.exponent_target, a.peak_target);
  return best;
}

// Written whole or not at all (write_whole: a full disk is a FileError, and no file is left).
void write_json(const std::string& path, const std::vector<double>& kicks, const std::vector<Row>& rows,
                const std::map<std::string, double>& order, const Row* best) {
  std::ostringstream out;
  auto num = [](double x) { return json::number(x, 6); };
  out << "{\"depths\": [100, 500, 1000], \"kicks\": [" << fmt::format("{}", fmt::join(kicks, ", ")) << "], \"rows\": [";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    out << (i ? ", " : "")
        << fmt::format(
               "{{\"method\": {}, \"precision\": {}, \"dt\": {}, \"wall_seconds\": {}, "
               "\"grain_steps_per_second\": {}, \"energy_drift\": {}, \"peak_error\": [{}, {}, {}], "
               "\"exponent_error\": {}, \"unstable\": {}}}",
               json::string(r.method), json::string(r.precision), num(r.dt), num(r.wall), num(r.rate), num(r.drift),
               num(r.peak_error[0]), num(r.peak_error[1]), num(r.peak_error[2]), num(r.exponent_error), r.unstable);
  }
  out << "], \"order\": {";
  bool first = true;
  for (const auto& [k, v] : order) out << (first ? "" : ", ") << json::string(k) << ": " << num(v), first = false;
  out << "}, \"recommendation\": "
      << (best ? fmt::format("{{\"method\": {}, \"precision\": {}, \"dt\": {}}}", json::string(best->method),
                             json::string(best->precision), num(best->dt))
               : std::string("null"))
      << "}\n";
  const std::string text = out.str();
  write_whole(path, std::vector<unsigned char>(text.begin(), text.end()));
}

void plot(const TradeoffArgs& a) {
  try {
    run_plot_script("plot_tradeoff.py", {a.json, a.plot});
  } catch (const std::runtime_error& e) {
    print_or_drop(stderr, "tradeoff: {}\n", e.what());
  }
}

int run_tradeoff(const TradeoffArgs& a) {
  if (!a.plot.empty() && a.json.empty()) throw std::invalid_argument("--plot needs --json (the plot reads it)");
  const Trials trials(a);
  check_depths(trials);
  const double dt0 = trials.chain.dt;
  const double dt_min = dt0 * *std::min_element(a.factors.begin(), a.factors.end());
  print_or_drop(stderr, "tradeoff: {} kicks on N = {}, p = {}; base dt = {:.3g}; reference gear6 dt = {:.3g}\n",
                trials.kicks.size(), trials.chain.grains, trials.chain.p, dt0, dt_min / 16);

  // gear6 at a sixteenth of the smallest dt, itself checked against gear6 at an eighth.
  Reference ref;
  ref.run = run_scene(trials.with(Method::Gear6, Precision::Double, dt_min / 16));
  ref.fit = analyze(ref.run, AnalysisOptions{});
  check_reference(trials, ref, dt_min / 16);
  const RunResults check = run_scene(trials.with(Method::Gear6, Precision::Double, dt_min / 8));
  Row ref_row;
  score(check, analyze(check, AnalysisOptions{}), ref, trials.kicks.size(), ref_row);
  print_or_drop(stderr, "reference converged: gear6 at dt/8 differs from dt/16 by {:.2e} (peaks), {:.2e} (exponent)\n",
                worst_of(ref_row.peak_error), ref_row.exponent_error);

  const std::vector<Row> rows = measure_rows(a, trials, ref);
  const std::map<std::string, double> order = convergence_orders(rows);
  print_table(rows, order);
  const Row* best = recommend(rows, a);
  if (!a.json.empty()) write_json(a.json, trials.kicks, rows, order, best);
  if (!a.plot.empty()) plot(a);
  return 0;
}

}  // namespace

void register_tradeoff_command(CLI::App& app, std::function<int()>& action) {
  auto args = std::make_shared<TradeoffArgs>();
  CLI::App* cmd = app.add_subcommand("tradeoff", "measure speed against accuracy for a scene's chain and kicks");
  cmd->add_option("scene", args->scene, "scene file (its first member's chain, all its kicks, its dt as the base)")
      ->required();
  cmd->add_option("--set", args->sets, "override a scene key")->take_all();
  // Each factor a finite number in (0, 1e3]: dt = factor x the scene's dt must be a time step.
  cmd->add_option("--factors", args->factors, "dt multiples of the scene's dt to try (default 4 2 1 0.5 0.25)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            char* end = nullptr;
            const double x = std::strtod(text.c_str(), &end);
            if (end == text.c_str() || *end != '\0' || !(x > 0 && x <= 1e3))
              return "each factor must be a number in (0, 1000], not " + text;
            return {};
          },
          "(0, 1000]"));
  cmd->add_option("--exponent-error", args->exponent_target, "target for the recommendation (default 1e-3)");
  cmd->add_option("--peak-error", args->peak_target, "target for the recommendation (default 1e-4)");
  cmd->add_option("--repeat", args->repeat, "time each row as the median of this many runs (default 3)")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--json", args->json, "write the table as JSON");
  cmd->add_option("--plot", args->plot, "write a Pareto plot (error against cost) as PNG (needs --json)");
  cmd->callback([args, &action]() { action = [args]() { return run_tradeoff(*args); }; });
}

}  // namespace chainsim
