// Host-side set-up of an ensemble: members grouped into batches (one precision and integrator
// each), their device Views, contact tables and initial state.
#pragma once

#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/advance.hpp"
#include "kernels/observers.hpp"
#include "ensemble/laws.hpp"
#include "model/scene.hpp"

namespace chainsim {

// Equilibrium overlap of contact n (it carries the n grains above it), paper Eq. 4.
inline double equilibrium_overlap(double mass, double gravity, double eta, double p, int n) {
  return std::pow(mass * gravity * n / eta, 1.0 / p);
}

// A batch as the run loop sees it. Indices are the batch's own (0..size-1); `members` maps them
// to ensemble indices.
class Batch {
 public:
  virtual ~Batch() = default;
  virtual void advance(const std::vector<std::int64_t>& targets) = 0;
  virtual void probe(bool energy, bool front, std::vector<MemberProbe>& out) = 0;
  virtual void snapshot(std::vector<double>& velocity, std::vector<double>& displacement) = 0;
  virtual void peaks(std::vector<double>& value, std::vector<double>& time) = 0;
  virtual void pulse(std::vector<double>& compression, std::vector<double>& displacement) = 0;
  virtual void progress(std::vector<std::int64_t>& steps, std::vector<int>& windows) = 0;
  virtual std::size_t bytes_per_grain() const = 0;
  // Device state byte for byte, for checkpoints: save appends (name, bytes), load finds by name.
  virtual void save(const std::string& prefix, std::vector<std::string>& names,
                    std::vector<std::vector<unsigned char>>& blobs) = 0;
  virtual void load(const std::string& prefix, const std::vector<std::string>& names,
                    const std::vector<std::vector<unsigned char>>& blobs) = 0;

  std::vector<int> members;
  int max_grains = 0;
  std::string method, precision;
};

struct BatchOptions {
  AdvanceOptions advance;
  double window_tolerance = 1e-20;
  double peak_threshold = 1e-3;
};

template <class ExecSpace, class Real, class Method>
class BatchOf final : public Batch {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using State = ChainState<Real, memory_space>;
  static constexpr bool on_host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, memory_space>::accessible;

  BatchOf(const std::vector<MemberSpec>& all, const std::vector<int>& chosen,
          const BatchOptions& options, const ExecSpace& space = ExecSpace())
      : space_(space), options_(options) {
    members = chosen;
    method = Method::name;
    precision = std::is_same<Real, float>::value ? "float" : "double";
    for (int m : chosen) max_grains = std::max(max_grains, all[m].grains);
    allocate(int(chosen.size()));
    const Contacts contacts = contact_tables(all);
    initial_state(all, contacts);
    probe_ = decltype(probe_)("chainsim::probe", chosen.size());
    snap_v_ = decltype(snap_v_)("chainsim::snapshot::velocity", chosen.size(), max_grains);
    snap_d_ = decltype(snap_d_)("chainsim::snapshot::displacement", chosen.size(), max_grains);
  }

 private:
  // The host copies of the contact tables and which table each member uses.
  struct Contacts {
    std::vector<int> profile_of;  // per batch member
    decltype(Kokkos::create_mirror_view(std::declval<typename State::ContactTable>())) coef, inv;
  };

  // The device state, rows padded; observer arrays only for what the batch watches.
  void allocate(int count) {
    // + the floor column, and rows padded to 64 bytes so every member's row starts aligned
    // (measured +25% for the vector loops against N + 1 columns).
    constexpr int per_line = int(64 / sizeof(Real));
    const int cols = (max_grains + 1 + per_line - 1) / per_line * per_line;
    for (int k = 0; k < Method::values; ++k)
      state_.r[k] = typename State::Grid("chainsim::state::r" + std::to_string(k), count, cols);
    // Only the two-pass (device) step keeps a per-grain force array; the fused host step has none.
    state_.contact_force =
        typename State::Grid("chainsim::state::contact_force", count, options_.advance.fused_on(on_host) ? 0 : cols);
    state_.constants = decltype(state_.constants)("chainsim::state::constants", count);
    state_.step = decltype(state_.step)("chainsim::state::step", count);
    state_.step_target = decltype(state_.step_target)("chainsim::state::step_target", count);
    state_.window = decltype(state_.window)("chainsim::state::window", count);
    const bool peaks = options_.advance.watch != Watch::Nothing, pulse = options_.advance.watch == Watch::Pulse;
    state_.peak_value = decltype(state_.peak_value)("chainsim::peaks::value", count, peaks ? max_grains : 0);
    state_.peak_time = decltype(state_.peak_time)("chainsim::peaks::time", count, peaks ? max_grains : 0);
    state_.max_compression = decltype(state_.max_compression)("chainsim::pulse::max_compression", count, pulse ? max_grains : 0);
    state_.pulse_displacement = decltype(state_.pulse_displacement)(
        Kokkos::view_alloc(std::string("chainsim::pulse::displacement"), Kokkos::WithoutInitializing), count, pulse ? max_grains : 0);
    Kokkos::deep_copy(state_.pulse_displacement, std::numeric_limits<float>::quiet_NaN());
  }

  // One contact table per distinct chain (mass, eta, p, gravity): sweeps over v_i share one.
  Contacts contact_tables(const std::vector<MemberSpec>& all) {
    std::vector<std::array<double, 4>> chains;
    Contacts t;
    for (int m : members) {
      const MemberSpec& s = all[m];
      const std::array<double, 4> key{s.mass, s.eta, s.p, s.gravity};
      auto it = std::find(chains.begin(), chains.end(), key);
      t.profile_of.push_back(int(it - chains.begin()));
      if (it == chains.end()) chains.push_back(key);
    }
    state_.coefficient = typename State::ContactTable("chainsim::contacts::coefficient", chains.size(), max_grains);
    state_.inverse_scale = typename State::ContactTable("chainsim::contacts::inverse_scale", chains.size(), max_grains);
    t.coef = Kokkos::create_mirror_view(state_.coefficient);
    t.inv = Kokkos::create_mirror_view(state_.inverse_scale);
    for (std::size_t c = 0; c < chains.size(); ++c) {
      const auto [mass, eta, p, gravity] = chains[c];
      for (int i = 0; i < max_grains; ++i) {
        if (gravity > 0) {
          t.coef(c, i) = Real(mass * gravity * (i + 1));  // Eq. 4: the static force, exactly
          t.inv(c, i) = Real(1.0 / equilibrium_overlap(mass, gravity, eta, p, i + 1));
        } else {
          t.coef(c, i) = Real(eta);
          t.inv(c, i) = Real(1);
        }
      }
    }
    Kokkos::deep_copy(state_.coefficient, t.coef);
    Kokkos::deep_copy(state_.inverse_scale, t.inv);
    return t;
  }

  MemberConstants<Real> constants_of(const MemberSpec& s, int profile) const {
    MemberConstants<Real> c;
    c.grains = s.grains;
    c.profile = profile;
    c.law = law_for_exponent(s.p);
    c.precompressed = s.gravity > 0;
    c.p = Real(s.p);
    c.accel_scale = Real(s.dt * s.dt / (2 * s.mass));
    c.window_threshold = Real(options_.window_tolerance * s.v_i * s.dt);
    c.peak_threshold = Real(options_.peak_threshold * s.v_i * s.dt);
    c.dt = s.dt;
    c.mass = s.mass;
    return c;
  }

  // Every member at rest in its static equilibrium, the top grain kicked.
  void initial_state(const std::vector<MemberSpec>& all, const Contacts& t) {
    auto constants = Kokkos::create_mirror_view(state_.constants);
    auto window = Kokkos::create_mirror_view(state_.window);
    auto peak_value = Kokkos::create_mirror_view(state_.peak_value);
    auto peak_time = Kokkos::create_mirror_view(state_.peak_time);
    Kokkos::deep_copy(peak_time, -1.0);
    Kokkos::deep_copy(peak_value, 0.0);
    std::vector<decltype(Kokkos::create_mirror_view(state_.r[0]))> r(Method::values);
    for (int k = 0; k < Method::values; ++k) {
      r[k] = Kokkos::create_mirror_view(state_.r[k]);
      Kokkos::deep_copy(r[k], Real(0));
    }
    const bool peaks = options_.advance.watch != Watch::Nothing;
    for (int b = 0; b < int(members.size()); ++b) {
      const MemberSpec& s = all[members[b]];
      const int profile = t.profile_of[b];
      constants(b) = constants_of(s, profile);
      window(b) = options_.advance.active_window ? std::min(s.grains, 1 + options_.advance.window_margin) : s.grains;
      // The kick, with the exact initial derivatives (a zero-jerk start leaves an energy
      // offset ~ dt^2): only the kicked grain and its two neighbours below have any.
      const auto d = initial_derivatives(s, t.coef(profile, 0), t.inv(profile, 0),
                                         s.grains > 1 ? double(t.coef(profile, 1)) : 0.0,
                                         s.grains > 1 ? double(t.inv(profile, 1)) : 1.0);
      r[1](b, 0) = Real(s.v_i * s.dt);
      double scale = s.dt;
      const double factorial[6] = {1, 1, 2, 6, 24, 120};
      for (int k = 3; k < Method::values; ++k) {
        scale = std::pow(s.dt, k) / factorial[k];
        for (int g = 0; g < 3 && g < s.grains; ++g) r[k](b, g) = Real(d[k - 3][g] * scale);
      }
      if (peaks && s.v_i > 0) {
        peak_value(b, 0) = s.v_i;  // the kicked grain's leading peak is the kick itself
        peak_time(b, 0) = 0.0;
      }
    }
    for (int k = 0; k < Method::values; ++k) Kokkos::deep_copy(state_.r[k], r[k]);
    Kokkos::deep_copy(state_.constants, constants);
    Kokkos::deep_copy(state_.window, window);
    Kokkos::deep_copy(state_.peak_value, peak_value);
    Kokkos::deep_copy(state_.peak_time, peak_time);
  }

 public:
  // Jerk, snap and crackle (d^3..d^5 psi / dt^3..5) of grains 1..3 at t = 0, from the kick.
  // f1, f2, f3 are d^k f / d Delta^k of contact 1 (and f1b of contact 2) at Delta = 0.
  static std::array<std::array<double, 3>, 3> initial_derivatives(const MemberSpec& s, double coef0,
                                                                  double inv0, double coef1, double inv1) {
    auto contact_derivative = [&](int k, double coef, double inv) {
      if (s.gravity > 0) {  // f_eq ((1 + x)^p - 1), x = Delta / delta
        double falling = 1;
        for (int j = 0; j < k; ++j) falling *= s.p - j;
        return coef * falling * std::pow(inv, k);
      }
      // eta max(Delta, 0)^p at Delta = 0+: finite only for p >= k (and zero above it).
      if (s.p > k) return 0.0;
      if (s.p == k) {
        double fact = 1;
        for (int j = 2; j <= k; ++j) fact *= j;
        return coef * fact;
      }
      return 0.0;  // singular (p < k): the start cannot be exact; the corrector absorbs it
    };
    const double v = s.v_i, m = s.mass;
    const double f1 = contact_derivative(1, coef0, inv0), f2 = contact_derivative(2, coef0, inv0),
                 f3 = contact_derivative(3, coef0, inv0), g1 = contact_derivative(1, coef1, inv1);
    const double j0 = -f1 * v / m, j1 = f1 * v / m;
    const double third0 = f3 * v * v * v + f1 * (j0 - j1), third1 = g1 * j1;
    return {{{j0, j1, 0.0},
             {-f2 * v * v / m, f2 * v * v / m, 0.0},
             {-third0 / m, (third0 - third1) / m, third1 / m}}};
  }

  void advance(const std::vector<std::int64_t>& targets) override {
    auto t = Kokkos::create_mirror_view(state_.step_target);
    for (std::size_t b = 0; b < targets.size(); ++b) t(b) = targets[b];
    Kokkos::deep_copy(state_.step_target, t);
    chainsim::advance<ExecSpace, Real, Method>(space_, state_, int(members.size()), options_.advance);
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

  void progress(std::vector<std::int64_t>& steps, std::vector<int>& windows) override {
    auto s = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.step);
    auto w = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), state_.window);
    steps.assign(s.data(), s.data() + s.size());
    windows.assign(w.data(), w.data() + w.size());
  }

  std::size_t bytes_per_grain() const override {
    const Watch w = options_.advance.watch;
    return sizeof(Real) * (Method::values + (options_.advance.fused_on(on_host) ? 0 : 1)) + (w != Watch::Nothing ? 2 * sizeof(double) : 0) +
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
      std::memcpy(h.data(), blobs[it - names.begin()].data(), size);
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
    f("peak_value", state_.peak_value);
    f("peak_time", state_.peak_time);
    f("max_compression", state_.max_compression);
    f("pulse_displacement", state_.pulse_displacement);
  }

  ExecSpace space_;
  BatchOptions options_;
  State state_;
  Kokkos::View<MemberProbe*, memory_space> probe_;
  Kokkos::View<double**, Kokkos::LayoutRight, memory_space> snap_v_, snap_d_;
};

// One batch of the `chosen` members, all of precision Real and of method `method`.
template <class ExecSpace, class Real>
std::unique_ptr<Batch> make_batch(const std::string& method, const std::vector<MemberSpec>& all,
                                  const std::vector<int>& chosen, const BatchOptions& options,
                                  const ExecSpace& space = ExecSpace()) {
  if (method == method::Gear4::name) return std::make_unique<BatchOf<ExecSpace, Real, method::Gear4>>(all, chosen, options, space);
  if (method == method::Gear6::name) return std::make_unique<BatchOf<ExecSpace, Real, method::Gear6>>(all, chosen, options, space);
  if (method == method::Verlet::name) return std::make_unique<BatchOf<ExecSpace, Real, method::Verlet>>(all, chosen, options, space);
  throw std::invalid_argument("make_batch: unknown method '" + method + "'");
}

// make_batch, hence every kernel, is compiled in two files only: src/ensemble/batches_double.cpp and
// src/ensemble/batches_float.cpp, for each execution space of this Kokkos (the kernels are most of the
// build's compile time, and two files share it over two cores). Elsewhere it is extern.
#define CHAINSIM_MAKE_BATCH(Space, Real)                                                     \
  template std::unique_ptr<Batch> make_batch<Space, Real>(                                   \
      const std::string&, const std::vector<MemberSpec>&, const std::vector<int>&, const BatchOptions&, \
      const Space&);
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

// Groups the scene's members by (precision, method) and builds one batch per group.
template <class ExecSpace>
std::vector<std::unique_ptr<Batch>> make_batches(const Scene& scene, const ExecSpace& space = ExecSpace()) {
  BatchOptions o;
  o.advance.watch = scene.observe.pulse ? Watch::Pulse
                    : scene.observe.leading_peak || scene.observe.front ? Watch::Peaks : Watch::Nothing;
  o.advance.window_margin = scene.run.window_margin;
  o.advance.active_window = scene.run.active_window;
  o.advance.fused_host = scene.run.fused_host_kernel;
  o.advance.scratch = scene.run.team_scratch == "on"    ? AdvanceOptions::Scratch::On
                      : scene.run.team_scratch == "off" ? AdvanceOptions::Scratch::Off
                                                        : AdvanceOptions::Scratch::Auto;
  o.window_tolerance = scene.run.window_tolerance;
  o.peak_threshold = scene.observe.peak_threshold;
  std::vector<std::unique_ptr<Batch>> batches;
  for (Precision precision : {Precision::Double, Precision::Float}) {
    for (const char* name : {"gear4", "gear6", "verlet"}) {
      std::vector<int> chosen;
      for (std::size_t m = 0; m < scene.members.size(); ++m)
        if (scene.members[m].precision == precision && scene.members[m].method == name) chosen.push_back(int(m));
      if (chosen.empty()) continue;
      batches.push_back(precision == Precision::Double ? make_batch<ExecSpace, double>(name, scene.members, chosen, o, space)
                                                        : make_batch<ExecSpace, float>(name, scene.members, chosen, o, space));
    }
  }
  return batches;
}

}  // namespace chainsim
