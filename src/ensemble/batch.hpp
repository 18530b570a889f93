// Host-side set-up of an ensemble: members grouped into batches (one precision, integrator and
// kernel family each), their device Views, contact tables and initial state.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "chainsim_config.hpp"
#include "chainsim_families.hpp"
#include "kernels/contacts.hpp"
#include "kernels/launch.hpp"
#include "kernels/grain_series.hpp"
#include "kernels/observers.hpp"
#include "ensemble/laws.hpp"
#include "ensemble/run.hpp"
#include "model/scene.hpp"

namespace chainsim {

// Equilibrium overlap of contact n (it carries the n grains above it), paper Eq. 4.
inline double equilibrium_overlap(double mass, double gravity, double eta, double p, int n) {
  return std::pow(mass * gravity * n / eta, 1.0 / p);
}

// Which list of built families a space's kernels come from (ensemble/laws.hpp).
template <class ExecSpace>
inline constexpr SpaceRole space_role =
    std::is_same<ExecSpace, CHAINSIM_EXECUTION_SPACE>::value ? SpaceRole::Own : SpaceRole::OtherHost;

// A batch as the run loop sees it. Indices are the batch's own (0..size-1); `members` maps them
// to ensemble indices.
class Batch {
 public:
  virtual ~Batch() = default;
  virtual void advance(const std::vector<std::int64_t>& targets) = 0;
  virtual void probe(bool energy, bool front, std::vector<MemberProbe>& out) = 0;
  virtual void snapshot(std::vector<double>& velocity, std::vector<double>& displacement) = 0;
  virtual void snapshot_acceleration(std::vector<double>& acceleration) = 0;  // (member, grain)
  // observe.series: (member, chosen grain, SeriesQuantity), row-major; nothing without series grains.
  virtual void series(std::vector<double>& values) = 0;
  virtual void peaks(std::vector<double>& value, std::vector<double>& time) = 0;
  virtual void pulse(std::vector<double>& compression, std::vector<double>& displacement) = 0;
  // Each member's steps done, its window, and the grain-steps it integrated in this process.
  virtual void progress(std::vector<std::int64_t>& steps, std::vector<int>& windows,
                        std::vector<double>& grain_steps) = 0;
  // Member `member` has just stepped to t, where its drive's value jumps (model/chain.hpp,
  // drive_switches): its integrator's history takes the jump, as a start would have it there.
  virtual void switch_drive(int member, double t) = 0;
  virtual std::size_t bytes_per_grain() const = 0;
  // Device state byte for byte, for checkpoints: save appends (name, bytes), load finds by name.
  virtual void save(const std::string& prefix, std::vector<std::string>& names,
                    std::vector<std::vector<unsigned char>>& blobs) = 0;
  virtual void load(const std::string& prefix, const std::vector<std::string>& names,
                    const std::vector<std::vector<unsigned char>>& blobs) = 0;

  std::vector<int> members;
  int max_grains = 0;
  std::string method, precision, family;  // family: kernels/families.hpp's name
};

struct BatchOptions {
  AdvanceOptions advance;
  bool grain_masses_always = false;  // every member on the per-grain-mass kernels (for checks)
  double window_tolerance = 1e-20;
  double peak_threshold = 1e-3;
  std::vector<int> series_grains;  // observe.series, 0-based: its Views exist only when given
};

// A batch's whole initial state, built in host memory (host_batch.cpp: once per precision).
// `values`: the method's scaled derivatives per grain; `fused`: the host's fused step (no
// per-grain force array).
template <class Real>
ChainState<Real, Kokkos::HostSpace> host_batch_state(const std::vector<MemberSpec>& all,
                                                     const std::vector<int>& members, const BatchOptions& options,
                                                     int family, int values, bool fused);

// The jump of member s's psi and its first five time derivatives where its drive switches at t,
// its grains at psi with `velocity` (host_batch.hpp, HostBatch::switch_jump).
template <class Real>
std::array<std::vector<double>, 6> drive_switch_jump(const MemberSpec& s, const BatchOptions& options, int family,
                                                     int values, const std::vector<double>& psi,
                                                     const std::vector<double>& velocity, double t);

template <class ExecSpace, class Real, class Method>
class BatchOf final : public Batch {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using State = ChainState<Real, memory_space>;
  static constexpr bool on_host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, memory_space>::accessible;

  BatchOf(const std::vector<MemberSpec>& all, const std::vector<int>& chosen, const BatchOptions& options,
          const ExecSpace& space = ExecSpace())
      : space_(space), options_(options), family_(family_of(all.at(chosen.at(0)), options.grain_masses_always)) {
    members = chosen;
    for (int m : chosen) specs_.push_back(all[m]);
    method = Method::name;
    for (int m : chosen)
      if (family_of(all[m], options.grain_masses_always) != family_)
        throw std::invalid_argument("BatchOf: the members of a batch share one kernel family");
    bool takes = false;
    with_family(family_, [&](auto f) { takes = family_takes<decltype(f)::value, Method>; });
    if (!takes) throw std::invalid_argument(std::string("BatchOf: ") + Method::name + " cannot step these members");
    if (!family_built(family_, space_role<ExecSpace>))
      throw std::invalid_argument(family_missing(family_, space_role<ExecSpace>));
    family = kFamilies[family_].name;
    precision = std::is_same<Real, float>::value ? "float" : "double";
    for (int m : chosen) max_grains = std::max(max_grains, all[m].grains);
    state_ = in_space(
        host_batch_state<Real>(all, chosen, options, family_, Method::values, options.advance.fused_on(on_host)));
    probe_ = decltype(probe_)("chainsim::probe", chosen.size());
    snap_v_ = decltype(snap_v_)("chainsim::snapshot::velocity", chosen.size(), max_grains);
    snap_d_ = decltype(snap_d_)("chainsim::snapshot::displacement", chosen.size(), max_grains);
    if (!options.series_grains.empty()) {
      Kokkos::View<int*, Kokkos::HostSpace> g("chainsim::series::grains", options.series_grains.size());
      for (std::size_t k = 0; k < options.series_grains.size(); ++k) g(k) = options.series_grains[k];
      series_grains_ = Kokkos::create_mirror_view_and_copy(memory_space(), g, g.label());
      series_ = decltype(series_)("chainsim::series", chosen.size(), g.extent(0), kSeriesQuantities);
    }
  }

 private:
  // The host-built state in this space's memory: the same Views where that is host memory.
  static State in_space(const ChainState<Real, Kokkos::HostSpace>& h) {
    State d;
    // (create_mirror_view_and_copy: no copy where the space's memory is the host's)
    auto copy = [](auto& to, const auto& from) {
      to = Kokkos::create_mirror_view_and_copy(memory_space(), from, from.label());
    };
    for_each_view_pair(d, h, copy);
    return d;
  }

 public:
  void advance(const std::vector<std::int64_t>& targets) override {
    auto t = Kokkos::create_mirror_view(state_.step_target);
    for (std::size_t b = 0; b < targets.size(); ++b) t(b) = targets[b];
    Kokkos::deep_copy(state_.step_target, t);
    with_family(family_, [&](auto f) {  // only the built families' kernels exist (the constructor checks)
      constexpr int F = decltype(f)::value;
      if constexpr (family_built(F, space_role<ExecSpace>) && family_takes<F, Method>)
        advance_family<ExecSpace, Real, Method, F>(space_, state_, int(members.size()), options_.advance);
    });
    space_.fence();
  }

  void probe(bool energy, bool front, std::vector<MemberProbe>& out) override {
    probe_members<ExecSpace, Real>(space_, state_, int(members.size()), energy, front, probe_);
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), probe_);
    out.assign(h.data(), h.data() + h.extent(0));
  }

  void snapshot(std::vector<double>& velocity, std::vector<double>& displacement) override {
    snapshot_members<ExecSpace, Real>(space_, state_, int(members.size()), max_grains, snap_v_, snap_d_);
    auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap_v_);
    auto d = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap_d_);
    velocity.assign(v.data(), v.data() + v.size());
    displacement.assign(d.data(), d.data() + d.size());
  }

  void snapshot_acceleration(std::vector<double>& acceleration) override {
    if (snap_a_.extent(0) == 0)
      snap_a_ = decltype(snap_a_)("chainsim::snapshot::acceleration", members.size(), max_grains);
    snapshot_acceleration_members<ExecSpace, Real>(space_, state_, int(members.size()), max_grains, snap_a_);
    auto a = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap_a_);
    acceleration.assign(a.data(), a.data() + a.size());
  }

  void series(std::vector<double>& values) override {
    values.clear();
    if (series_.extent(0) == 0) return;
    grain_series_members<ExecSpace, Real>(space_, state_, int(members.size()), series_grains_, series_);
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), series_);
    values.assign(h.data(), h.data() + h.size());
  }

  void peaks(std::vector<double>& value, std::vector<double>& time) override {
    auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.peak_value);
    auto t = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.peak_time);
    value.assign(v.data(), v.data() + v.size());
    time.assign(t.data(), t.data() + t.size());
  }

  void pulse(std::vector<double>& compression, std::vector<double>& displacement) override {
    auto c = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.max_compression);
    auto d = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.pulse_displacement);
    compression.assign(c.data(), c.data() + c.size());
    displacement.assign(d.data(), d.data() + d.size());
  }

  void progress(std::vector<std::int64_t>& steps, std::vector<int>& windows,
                std::vector<double>& grain_steps) override {
    auto s = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.step);
    auto w = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.window);
    auto g = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.grain_steps);
    steps.assign(s.data(), s.data() + s.size());
    windows.assign(w.data(), w.data() + w.size());
    grain_steps.assign(g.data(), g.data() + g.size());
  }

  // The jump of the derivatives (drive_switch_jump) in the rows it reaches, scaled as the rows are
  // (h^k psi^(k) / k!, up to gear6's crackle), and a force's power at t
  // from its new acceleration (the work's quadrature starts the next step from it).
  void switch_drive(int j, double t) override {
    const MemberSpec& s = specs_.at(j);
    auto row = [&](int k) { return Kokkos::subview(state_.r[k], j, Kokkos::ALL()); };
    auto r0 = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), row(0));
    auto r1 = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), row(1));
    std::vector<double> psi(s.grains), velocity(s.grains);
    for (int i = 0; i < s.grains; ++i) psi[i] = double(r0(i)), velocity[i] = double(r1(i)) / s.dt;
    const auto jump = drive_switch_jump<Real>(s, options_, family_, Method::values, psi, velocity, t);
    int reached = 0;
    double scale = s.dt * s.dt / 2;
    for (int k = 2; k < Method::values; scale *= s.dt / (k + 1), ++k) {
      auto r = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), row(k));
      for (int i = 0; i < s.grains; ++i)
        if (jump[k][i] != 0) r(i) += Real(jump[k][i] * scale), reached = std::max(reached, i + 1);
      Kokkos::deep_copy(row(k), r);
    }
    auto constants = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.constants);
    auto drives = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.drives);
    auto power = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.drive_power);
    for (int e = 0; e < constants(j).drives; ++e) {  // every force's P' = F' v + F a: a's jump
      const SineDrive& drive = drives(constants(j).drive_first + e);
      const DriveSpec& d = s.drives.at(std::size_t(e));
      if (drive.kind != SineDrive::Force && drive.kind != SineDrive::EveryGrain) continue;
      const double F = drive.sine(t, 1, 0);
      for (int k = 0; k < (d.grains ? int(d.grains->size()) : s.grains); ++k)
        power(j, drive.power + (drive.kind == SineDrive::Force ? 2 * k + 1 : 1)) +=
            F * jump[2][d.grains ? (*d.grains)[k] : k];
    }
    Kokkos::deep_copy(state_.drive_power, power);
    auto window = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.window);
    if (options_.advance.active_window)
      window(j) = std::max(window(j), std::min(s.grains, reached + options_.advance.window_margin));
    Kokkos::deep_copy(state_.window, window);
  }

  std::size_t bytes_per_grain() const override {
    const Watch w = options_.advance.watch;
    return sizeof(Real) * (Method::values + (options_.advance.fused_on(on_host) ? 0 : 1)) + 2 * sizeof(double) +
           (w == Watch::Pulse ? 2 * sizeof(float) : 0);
  }

  void save(const std::string& prefix, std::vector<std::string>& names,
            std::vector<std::vector<unsigned char>>& blobs) override {
    for_each_saved_view([&](const std::string& name, auto view) {
      auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
      const auto* bytes = reinterpret_cast<const unsigned char*>(h.data());
      names.push_back(prefix + name);
      blobs.emplace_back(bytes, bytes + h.span() * sizeof(typename decltype(h)::value_type));
    });
  }

  void load(const std::string& prefix, const std::vector<std::string>& names,
            const std::vector<std::vector<unsigned char>>& blobs) override {
    for_each_saved_view([&](const std::string& name, auto view) {
      auto it = std::find(names.begin(), names.end(), prefix + name);
      auto h = Kokkos::create_mirror_view(view);
      const std::size_t size = h.span() * sizeof(typename decltype(h)::value_type);
      if (it == names.end() || blobs[it - names.begin()].size() != size)
        throw std::runtime_error("checkpoint: " + prefix + name + " is missing or has the wrong size");
      if (size > 0) std::memcpy(h.data(), blobs[it - names.begin()].data(), size);  // an empty View's data() is null
      Kokkos::deep_copy(view, h);
    });
  }

  const State& state() const { return state_; }

 private:
  // The Views that carry state from step to step (contact_force is rebuilt every step).
  template <class F>
  void for_each_saved_view(F&& f) {
    for (int k = 0; k < Method::values; ++k) f("r" + std::to_string(k), state_.r[k]);
    f("step", state_.step);
    f("window", state_.window);
    // Peaks not watched are not state: checkpoints keep them empty, so that a checkpoint holds what
    // the run observes and nothing it does not.
    const bool peaks = options_.advance.watch != Watch::Nothing;
    f("peak_value", peaks ? state_.peak_value : decltype(state_.peak_value)());
    f("peak_time", peaks ? state_.peak_time : decltype(state_.peak_time)());
    f("max_compression", state_.max_compression);
    f("pulse_displacement", state_.pulse_displacement);
    if (state_.striker.extent(0) > 0) f("striker", state_.striker);  // older checkpoints have none
    if (state_.dissipated.extent(0) > 0) {
      f("dissipated", state_.dissipated);
      f("dissipation_rate", state_.dissipation_rate);
    }
    if (state_.drive_work.extent(0) > 0) {
      f("drive_work", state_.drive_work);
      f("drive_power", state_.drive_power);
    }
  }

  ExecSpace space_;
  BatchOptions options_;
  int family_;  // the members' kernel family (an index of kFamilies)
  std::vector<MemberSpec> specs_;  // per batch member
  State state_;
  Kokkos::View<MemberProbe*, memory_space> probe_;
  Kokkos::View<double**, Kokkos::LayoutRight, memory_space> snap_v_, snap_d_, snap_a_;
  Kokkos::View<int*, memory_space> series_grains_;
  Kokkos::View<double***, Kokkos::LayoutRight, memory_space> series_;
};

// One batch of the `chosen` members, all of precision Real, of method `method` and of one family.
template <class ExecSpace, class Real>
std::unique_ptr<Batch> make_batch(Method kind, const std::vector<MemberSpec>& all, const std::vector<int>& chosen,
                                  const BatchOptions& options, const ExecSpace& space = ExecSpace()) {
  switch (kind) {
    case Method::Gear4:
      return std::make_unique<BatchOf<ExecSpace, Real, method::Gear4>>(all, chosen, options, space);
    case Method::Gear6:
      return std::make_unique<BatchOf<ExecSpace, Real, method::Gear6>>(all, chosen, options, space);
    case Method::Verlet:
      return std::make_unique<BatchOf<ExecSpace, Real, method::Verlet>>(all, chosen, options, space);
  }
  throw std::invalid_argument("make_batch: unknown method " + std::to_string(int(kind)));
}

// make_batch is compiled once per execution space and precision, in the units CMake generates
// from cmake/batches.cpp.in (they launch the family units' kernels, compiled apart); elsewhere
// it is extern (in a precision CHAINSIM_PRECISIONS leaves out, a use fails to link).
#define CHAINSIM_MAKE_BATCH(Space, Real)                                                          \
  template std::unique_ptr<Batch> make_batch<Space, Real>(Method, const std::vector<MemberSpec>&, \
                                                          const std::vector<int>&, const BatchOptions&, const Space&);
#define CHAINSIM_EXTERN_MAKE_BATCH(Space, Real) extern CHAINSIM_MAKE_BATCH(Space, Real)
#ifdef KOKKOS_ENABLE_SERIAL
#define CHAINSIM_ON_SERIAL(M, Real) M(Kokkos::Serial, Real)
#else
#define CHAINSIM_ON_SERIAL(M, Real)
#endif
#ifdef KOKKOS_ENABLE_OPENMP
#define CHAINSIM_ON_OPENMP(M, Real) M(Kokkos::OpenMP, Real)
#else
#define CHAINSIM_ON_OPENMP(M, Real)
#endif
#ifdef KOKKOS_ENABLE_THREADS
#define CHAINSIM_ON_THREADS(M, Real) M(Kokkos::Threads, Real)
#else
#define CHAINSIM_ON_THREADS(M, Real)
#endif
#ifdef KOKKOS_ENABLE_CUDA
#define CHAINSIM_ON_CUDA(M, Real) M(Kokkos::Cuda, Real)
#else
#define CHAINSIM_ON_CUDA(M, Real)
#endif
// M(space, Real) for every execution space this Kokkos enables.
#define CHAINSIM_ON_EACH_SPACE(M, Real) \
  CHAINSIM_ON_SERIAL(M, Real) CHAINSIM_ON_OPENMP(M, Real) CHAINSIM_ON_THREADS(M, Real) CHAINSIM_ON_CUDA(M, Real)
CHAINSIM_ON_EACH_SPACE(CHAINSIM_EXTERN_MAKE_BATCH, double)
CHAINSIM_ON_EACH_SPACE(CHAINSIM_EXTERN_MAKE_BATCH, float)

// Groups the scene's members by (precision, method, kernel family) and builds one batch per group.
template <class ExecSpace>
std::vector<std::unique_ptr<Batch>> make_batches(const Scene& scene, const ExecSpace& space = ExecSpace()) {
  BatchOptions o;
  o.advance.watch = scene.observe.pulse                                 ? Watch::Pulse
                    : scene.observe.leading_peak || scene.observe.front ? Watch::Peaks
                                                                        : Watch::Nothing;
  o.advance.window_margin = scene.run.window_margin;
  o.advance.active_window = scene.run.active_window;
  o.advance.fused_host = scene.run.fused_host_kernel;
  o.advance.scratch = scene.run.team_scratch == "on"    ? AdvanceOptions::Scratch::On
                      : scene.run.team_scratch == "off" ? AdvanceOptions::Scratch::Off
                                                        : AdvanceOptions::Scratch::Auto;
  o.window_tolerance = scene.run.window_tolerance;
  o.grain_masses_always = scene.run.grain_masses_always;
  o.peak_threshold = scene.observe.peak_threshold;
  o.series_grains = scene.observe.series.grains;
  require_built_kernels(scene, space_role<ExecSpace>);
  std::vector<std::unique_ptr<Batch>> batches;
  for (Precision precision : {Precision::Double, Precision::Float}) {
    for (Method kind : kMethods) {
      for (int family = 0; family < kFamilyCount; ++family) {
        std::vector<int> chosen;
        for (std::size_t m = 0; m < scene.members.size(); ++m) {
          const MemberSpec& s = scene.members[m];
          if (s.precision == precision && s.method == kind && family_of(s, o.grain_masses_always) == family)
            chosen.push_back(int(m));
        }
        if (chosen.empty()) continue;
        with_precision(precision, [&](auto real) {
          batches.push_back(make_batch<ExecSpace, decltype(real)>(kind, scene.members, chosen, o, space));
        });
      }
    }
  }
  return batches;
}

// Runs the scene over these batches (run.cpp); `start`: when the run began (its set-up counts).
RunResults run_batches(const Scene& scene, const RunOptions& options, const std::string& backend,
                       std::chrono::steady_clock::time_point start, std::vector<std::unique_ptr<Batch>> batches);

// A run on ExecSpace: run_scene's (the build's own space), run_scene_on's (run_on.cpp).
template <class ExecSpace>
RunResults run_on(const Scene& scene, const RunOptions& options, const std::string& backend) {
  const auto start = std::chrono::steady_clock::now();
  return run_batches(scene, options, backend, start, make_batches<ExecSpace>(scene));
}

}  // namespace chainsim
