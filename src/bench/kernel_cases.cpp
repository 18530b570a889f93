// The kernel cases (bench/kernel_cases.hpp): the members from the bench's scenes, the batch, its
// timing; and the chain models --models names.
#include "bench/kernel_cases.hpp"

#include <fmt/format.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <type_traits>

#include "ensemble/batch.hpp"
#include "ensemble/footprint.hpp"
#include "ensemble/run.hpp"

namespace chainsim {
namespace bench {
namespace {

Watch watch_of(const std::string& w) {
  return w == "nothing" ? Watch::Nothing : w == "pulse" ? Watch::Pulse : Watch::Peaks;
}

const std::string& scene_text(const std::string& name) {
  std::string known;
  for (const auto& [n, text] : scenes()) {
    if (n == name) return text;
    known += (known.empty() ? "" : ", ") + n;
  }
  throw std::invalid_argument(fmt::format("bench: no scene \"{}\" (src/bench/scenes: {})", name, known));
}

// A chain model beside the paper's (BenchSettings::models) as a scene and the --set values that
// make it from that scene: [EXPONENT_]SCENE[_losses][_free], the chain, kick sweep and dt of the
// paper's, changed only where the model is.
void model_scene(const std::string& model, std::string& scene, std::vector<std::string>& sets) {
  // The model without `suffix`, or "" where it does not end so.
  auto before = [&](const std::string& suffix) {
    const bool ends =
        model.size() > suffix.size() && model.compare(model.size() - suffix.size(), std::string::npos, suffix) == 0;
    return ends ? model.substr(0, model.size() - suffix.size()) : std::string();
  };
  if (const std::string lossless = before("_losses"); !lossless.empty()) {  // on-site drag, bond dashpots (LossyBond)
    model_scene(lossless, scene, sets);
    sets.insert(sets.end(), {"damping.onsite=0.01", "damping.contact=0.01"});
    return;
  }
  // The power-law families beside the paper's: another exponent, or the chain horizontal and
  // uncompressed (_free), combined with the scenes (general_masses_free, ...).
  if (const std::string vertical = before("_free"); !vertical.empty()) {
    model_scene(vertical, scene, sets);
    sets.push_back("chain.gravity=0");
    return;
  }
  static const std::vector<std::pair<std::string, double>> exponents = {
      {"hertz", 1.5}, {"linear", 1.0}, {"quadratic", 2.0}, {"five_halves", 2.5}, {"general", 1.37}};
  for (const auto& [law, p] : exponents) {
    if (model.compare(0, law.size(), law) != 0 || (model.size() > law.size() && model[law.size()] != '_')) continue;
    sets.push_back(fmt::format("chain.p={}", p));
    if (model.size() > law.size())
      model_scene(model.substr(law.size() + 1), scene, sets);  // general_masses
    else
      scene = "paper";
    return;
  }
  scene = model;
}

// The kernel path a model's rows take, for the law column.
std::string model_law(const std::string& model, const MemberSpec& spec) {
  if (model == "paper") return law_name(spec);
  if (spec.lattice.potential == Potential::PowerLaw) return model;  // masses, general_free, ...
  if (spec.damping.any()) return std::string(law_name(spec)) + "+losses";
  return model == "ring" ? std::string(law_name(spec)) + "+ring" : law_name(spec);
}

template <class Exec, class Real, class Method>
Row measure_kernel(int members, int grains, double p, const std::string& watch, int threads, const BenchSettings& s,
                   const std::string& model = "paper") {
  const std::vector<MemberSpec> specs =
      bench_members(model, members, grains, p, Method::name, std::is_same<Real, float>::value ? "float" : "double");
  std::vector<int> chosen(members);
  std::iota(chosen.begin(), chosen.end(), 0);
  BatchOptions o;
  o.advance.watch = watch_of(watch);
  o.advance.active_window = false;  // whole chains: grain-steps = M N steps, exactly
  const std::unique_ptr<Batch> batch = make_batch<Exec, Real>(specs.front().method, specs, chosen, o);
  std::vector<std::int64_t> target(members, 0);
  auto run = [&](std::int64_t steps) {
    for (auto& t : target) t += steps;
    const auto t0 = Clock::now();
    batch->advance(target);  // one launch, fenced
    return seconds_since(t0);
  };
  Row r;
  r.kind = "kernel";
  r.backend = !Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename Exec::memory_space>::accessible ? "device"
              : std::is_same<Exec, Kokkos::Serial>::value                                             ? "serial"
                                                                                                      : "openmp";
  r.threads = threads, r.variant = Method::name, r.real = std::is_same<Real, float>::value ? "float" : "double";
  r.law = model_law(model, specs[0]);
  r.family = kFamilies[family_of(specs[0])].name;
  r.p = p, r.members = members, r.grains = grains, r.watch = watch;
  r.bytes_per_grain = double(batch->bytes_per_grain());
  time_repetitions(run, double(members) * grains, s, r);
  std::vector<MemberProbe> probes;
  batch->probe(false, false, probes);
  for (const auto& pr : probes) r.ok = r.ok && pr.non_finite == 0;
  return r;
}

template <class Exec>
Row measure_kernel_case(const std::string& method, const std::string& real, int members, int grains, double p,
                        const std::string& watch, int threads, const BenchSettings& s,
                        const std::string& model = "paper") {
  auto with = [&](auto r, auto m) {
    return measure_kernel<Exec, decltype(r), decltype(m)>(members, grains, p, watch, threads, s, model);
  };
  // (a precision this build leaves out has no kernels: axes_for keeps it off the axes)
  auto with_real = [&](auto m) {
    std::optional<Row> row;
    with_precision(real == "double" ? Precision::Double : Precision::Float, [&](auto r) { row = with(r, m); });
    if (!row) throw std::invalid_argument("bench: no " + real + " kernels in this build (CHAINSIM_PRECISIONS)");
    return *row;
  };
  if (method == "gear4") return with_real(method::Gear4{});
  if (method == "gear6") return with_real(method::Gear6{});
  return with_real(method::Verlet{});
}

}  // namespace

std::vector<std::string> kernel_precisions() {
  std::vector<std::string> built;
  if (precision_built(Precision::Double)) built.push_back("double");
  if (precision_built(Precision::Float)) built.push_back("float");
  return built;
}

std::vector<MemberSpec> bench_members(const std::string& model, int members, int grains, double p,
                                      const std::string& method, const std::string& real) {
  std::string scene;
  std::vector<std::string> sets = {fmt::format("chain.grains={}", grains), fmt::format("chain.p={}", p),
                                   "integrator.method=\"" + method + "\"", "integrator.precision=\"" + real + "\""};
  model_scene(model, scene, sets);
  const std::string& text = scene_text(scene);
  const std::string origin = "src/bench/scenes/" + scene + ".toml";
  // The scene sweeps its signal (kick.v_i, striker.velocity) over a range: `members` points of it.
  const std::vector<std::string> swept = parse_scene(text, origin, sets).swept;
  if (swept.size() != 1) throw std::logic_error(origin + ": a bench scene sweeps one key, its signal");
  sets.push_back(members > 1 ? fmt::format("{}.count={}", swept[0], members) : swept[0] + "=1.0");
  return parse_scene(text, origin, sets).members;
}

Row measure_kernel_on(const std::string& backend, const std::string& method, const std::string& real, int members,
                      int grains, double p, const std::string& watch, int threads, const BenchSettings& s,
                      const std::string& model) {
  if (backend == "device")
    return measure_kernel_case<Kokkos::DefaultExecutionSpace>(method, real, members, grains, p, watch, threads, s,
                                                              model);
  if (backend == "serial") {
#ifdef KOKKOS_ENABLE_SERIAL
    return measure_kernel_case<Kokkos::Serial>(method, real, members, grains, p, watch, threads, s, model);
#else
    throw std::runtime_error("bench: this Kokkos has no Serial backend");
#endif
  }
#ifdef KOKKOS_ENABLE_OPENMP
  return measure_kernel_case<Kokkos::OpenMP>(method, real, members, grains, p, watch, threads, s, model);
#else
  throw std::runtime_error("bench: this Kokkos has no OpenMP backend");
#endif
}

}  // namespace bench

// --models all: every kernel family once (the paper's is the paper row), then the features that
// run outside the vector loops (a striker, walls, drives, the ring's closing bond).
std::vector<std::string> bench_models(const std::vector<std::string>& asked) {
  static const std::vector<std::string> all = {"hertz_free",
                                               "linear",
                                               "linear_free",
                                               "quadratic",
                                               "quadratic_free",
                                               "five_halves",
                                               "five_halves_free",
                                               "general",
                                               "general_free",
                                               "masses",
                                               "masses_free",
                                               "general_masses",
                                               "general_masses_free",
                                               "losses",
                                               "losses_free",
                                               "general_losses",
                                               "general_losses_free",
                                               "fput",
                                               "toda",
                                               "morse",
                                               "lennard_jones",
                                               "fput_losses",
                                               "toda_losses",
                                               "morse_losses",
                                               "lennard_jones_losses",
                                               "striker",
                                               "wall",
                                               "drive",
                                               "drive_all",
                                               "shaken",
                                               "ring"};
  std::vector<std::string> models;
  for (const std::string& m : asked)
    if (m == "all")
      models.insert(models.end(), all.begin(), all.end());
    else
      models.push_back(m);
  return models;
}

}  // namespace chainsim
