// The host set-up of a batch (ensemble/batch.hpp): its members' contact tables, masses, losses,
// drives, constants and initial state, built in host memory. Included only by host_batch.cpp,
// which compiles it once per precision; BatchOf<Space, Real, Method> copies the result to its
// space.
#pragma once

#include <algorithm>
#include <utility>

#include "ensemble/batch.hpp"
#include "kernels/contacts.hpp"
#include "kernels/force_law.hpp"
#include "kernels/lattice_law.hpp"
#include "model/chain.hpp"

namespace chainsim {

template <class Real>
class HostBatch {
 public:
  using State = ChainState<Real, Kokkos::HostSpace>;

  // `values`: the method's scaled derivatives per grain; `fused`: the host's fused step (no
  // per-grain force array).
  HostBatch(const std::vector<MemberSpec>& all, const std::vector<int>& chosen, const BatchOptions& options, int family,
            int values, bool fused)
      : members(chosen), options_(options), family_(family), values_(values), fused_(fused) {
    for (int m : chosen) max_grains = std::max(max_grains, all[m].grains);
    allocate(all);
    contacts_ = contact_tables(all);
    const std::vector<int> mass_rows = mass_tables(all);
    damping_rows_ = damping_tables(all);
    drive_tables(all);
    initial_state(all, contacts_, mass_rows);
  }

  std::vector<int> members;
  int max_grains = 0;
  State state_;

  // The jump of batch member b's psi and its first five time derivatives where its drives switch
  // at t, its grains at psi with `velocity`: the derivatives with every drive as it acts after t
  // less those with each as it acted before (each side's formula continued across t), both from
  // the same numeric derivatives as a start from a state: the driven grains' own jump and what
  // their neighbours feel of it. Exactly 0 on the grains the switch does not reach (a lone drive's).
  std::array<std::vector<double>, 6> switch_jump(const MemberSpec& s, int b, const std::vector<double>& psi,
                                                 const std::vector<double>& velocity, double t) const {
    const MemberConstants<Real>& c = state_.constants(b);
    std::vector<DriveSide> before, after;
    for (std::size_t e = 0; e < s.drives.size(); ++e) {
      before.emplace_back(s.drives[e], state_.drives(c.drive_first + int(e)), t, -1);
      after.emplace_back(s.drives[e], state_.drives(c.drive_first + int(e)), t, 1);
    }
    const int profile = contacts_.profile_of[b];
    auto jump = derivatives_from(s, c, contacts_, profile, psi, velocity, &after);
    const auto was = derivatives_from(s, c, contacts_, profile, psi, velocity, &before);
    for (int k = 0; k < 6; ++k)
      for (int i = 0; i < s.grains; ++i) jump[k][i] -= was[k][i];
    return jump;
  }

 private:
  // The host copies of the contact tables and which table each member uses.
  struct Contacts {
    std::vector<int> profile_of;  // per batch member
    decltype(Kokkos::create_mirror_view(std::declval<typename State::ContactTable>())) force_scale, inv;
  };

  // One side of a drive's switch at t (side < 0: the drive as it acted before t, > 0: after it),
  // its formula continued across t: what the drive does at t + tau on that side.
  struct DriveSide {
    const DriveSpec* spec;  // its grains
    SineDrive drive;
    double t;
    bool on;  // the sinusoid acts on this side; else the force is off, a wall holds its place
    DriveSide(const DriveSpec& given, const SineDrive& d, double at, int side)
        : spec(&given), drive(d), t(at), on(side < 0 ? at > d.start && at <= d.end : at >= d.start && at < d.end) {}
    double sine(double tau) const { return drive.amplitude * std::sin(drive.phase(t + tau)); }
    double force(double tau) const { return on ? sine(tau) : 0.0; }
    bool forces() const { return drive.kind == SineDrive::Force || drive.kind == SineDrive::EveryGrain; }
    // d^k force / dt^k at t (k = 1, 2, 3), exactly: phase' = w, phase'' = chirp.
    double force_rate(int k) const {
      const double x = drive.phase(t), w = drive.omega + drive.chirp * (t - drive.start), c = drive.chirp;
      const double sin_x = std::sin(x), cos_x = std::cos(x);
      const double d[3] = {cos_x * w, cos_x * c - sin_x * w * w, -3 * w * c * sin_x - w * w * w * cos_x};
      return on ? drive.amplitude * d[k - 1] : 0.0;
    }
    double place(double tau) const { return on ? sine(tau) : t >= drive.end ? drive.value(drive.end) : 0.0; }
    double speed(double tau) const {
      const double x = t + tau;
      return on ? drive.amplitude * std::cos(drive.phase(x)) * (drive.omega + drive.chirp * (x - drive.start)) : 0.0;
    }
  };

  // The device state, rows padded; observer arrays only for what the batch watches.
  void allocate(const std::vector<MemberSpec>& all) {
    const int count = int(members.size());
    // + the floor column, and rows padded to 64 bytes so every member's row starts aligned
    // (measured +25% for the vector loops against N + 1 columns).
    constexpr int per_line = int(64 / sizeof(Real));
    const int cols = (max_grains + 1 + per_line - 1) / per_line * per_line;
    for (int k = 0; k < values_; ++k)
      state_.r[k] = typename State::Grid("chainsim::state::r" + std::to_string(k), count, cols);
    // Only the two-pass (device) step keeps a per-grain force array; the fused host step has none.
    state_.contact_force = typename State::Grid("chainsim::state::contact_force", count, fused_ ? 0 : cols);
    bool strikers = false;
    for (int m : members) strikers |= all[m].striker.present;
    state_.striker = typename State::Grid("chainsim::state::striker", strikers ? count : 0, values_);
    bool losses = false;
    for (int m : members) losses |= all[m].damping.any();
    state_.dissipated = decltype(state_.dissipated)("chainsim::losses::dissipated", losses ? count : 0, cols);
    state_.dissipation_rate = typename State::Grid("chainsim::losses::rate", losses ? count : 0, cols);
    // Driving: per member a work slot per driven grain of each drive (a wall's, every grain's:
    // one), two power values per slot and two more per wall, sized for the most driven.
    int slots = 0, powers = 0, listed = 0;
    bool drives = false;
    for (int m : members) {
      drives |= all[m].driven();
      int work = 0, power = 0;
      for (const DriveSpec& d : all[m].drives) work += driven_count(all[m], d), power += power_count(all[m], d);
      slots = std::max(slots, work), powers = std::max(powers, power);
      listed = std::max(listed, int(listed_grains(all[m]).size()));
    }
    state_.drive_work = decltype(state_.drive_work)("chainsim::drive::work", drives ? count : 0, slots);
    // (at least 2 slots + 2, as a batch of lone drives always had: their checkpoints keep their shape)
    powers = std::max(powers, 2 * slots + 2);
    state_.drive_power = decltype(state_.drive_power)("chainsim::drive::power", drives ? count : 0, powers);
    state_.drive_old = typename State::Grid("chainsim::drive::old", drives ? count : 0, 3 * listed);
    state_.constants = decltype(state_.constants)("chainsim::state::constants", count);
    state_.step = decltype(state_.step)("chainsim::state::step", count);
    state_.step_target = decltype(state_.step_target)("chainsim::state::step_target", count);
    state_.window = decltype(state_.window)("chainsim::state::window", count);
    state_.grain_steps = decltype(state_.grain_steps)("chainsim::state::grain_steps", count);
    // Leading peaks even where nothing is watched: the kernel watches them there too (advance_family).
    const bool pulse = options_.advance.watch == Watch::Pulse;
    state_.peak_value = decltype(state_.peak_value)("chainsim::peaks::value", count, max_grains);
    state_.peak_time = decltype(state_.peak_time)("chainsim::peaks::time", count, max_grains);
    state_.max_compression =
        decltype(state_.max_compression)("chainsim::pulse::max_compression", count, pulse ? max_grains : 0);
    state_.pulse_displacement = decltype(state_.pulse_displacement)(
        Kokkos::view_alloc(std::string("chainsim::pulse::displacement"), Kokkos::WithoutInitializing), count,
        pulse ? max_grains : 0);
    Kokkos::deep_copy(state_.pulse_displacement, std::numeric_limits<float>::quiet_NaN());
  }

  // One contact table per distinct chain: sweeps over v_i share one. A uniform power-law chain's
  // table serves members of any length (made for the widest); one with a profile, a lattice bond
  // or a free bottom depends on its own grains as well.
  struct ChainKey {
    double mass, eta, p, gravity, precompression;
    const GrainProfile* profile;
    Potential potential;
    End bottom;
    int grains;  // 0: any length
    bool operator==(const ChainKey& o) const {
      return mass == o.mass && eta == o.eta && p == o.p && gravity == o.gravity && precompression == o.precompression &&
             profile == o.profile && potential == o.potential && bottom == o.bottom && grains == o.grains;
    }
  };
  static bool table_of_its_own(const MemberSpec& s) {
    return s.profile || s.lattice.potential != Potential::PowerLaw || s.bottom == End::Free;
  }

  Contacts contact_tables(const std::vector<MemberSpec>& all) {
    std::vector<ChainKey> chains;
    std::vector<int> made_from;  // the member each table is made from
    Contacts t;
    for (int m : members) {
      const MemberSpec& s = all[m];
      const ChainKey key{s.mass,
                         s.eta,
                         s.p,
                         s.gravity,
                         s.precompression,
                         s.profile.get(),
                         s.lattice.potential,
                         s.bottom,
                         table_of_its_own(s) ? s.grains : 0};
      auto it = std::find(chains.begin(), chains.end(), key);
      t.profile_of.push_back(int(it - chains.begin()));
      if (it == chains.end()) chains.push_back(key), made_from.push_back(m);
    }
    state_.force_scale = typename State::ContactTable("chainsim::contacts::force_scale", chains.size(), max_grains);
    state_.inverse_scale = typename State::ContactTable("chainsim::contacts::inverse_scale", chains.size(), max_grains);
    const bool lossy_precompressed = kFamilies[family_].lossy && kFamilies[family_].precompressed == 1;
    state_.static_overlap = typename State::ContactTable("chainsim::contacts::static_overlap",
                                                         lossy_precompressed ? chains.size() : 0, max_grains);
    t.force_scale = Kokkos::create_mirror_view(state_.force_scale);
    t.inv = Kokkos::create_mirror_view(state_.inverse_scale);
    auto delta0 = Kokkos::create_mirror_view(state_.static_overlap);
    for (std::size_t c = 0; c < chains.size(); ++c) {
      MemberSpec s = all[made_from[c]];
      if (!table_of_its_own(s)) s.grains = max_grains;
      const std::vector<double> force = static_forces(s), overlap = static_overlaps(s);
      for (int i = 0; i < max_grains; ++i) {
        const bool inside = i < s.grains;
        double delta = 1;  // the static overlap, 1 / inverse_scale
        if (s.lattice.potential != Potential::PowerLaw) {
          t.force_scale(c, i) = Real(1);
          t.inv(c, i) = Real(1);
        } else if (inside && force[i] > 0) {
          t.force_scale(c, i) = Real(force[i]);  // Eq. 4: the static force, exactly
          t.inv(c, i) = Real(1.0 / overlap[i]);
          delta = overlap[i];
        } else {
          t.force_scale(c, i) = Real(inside ? contact_eta(s, i) : s.eta);
          t.inv(c, i) = Real(1);
        }
        if (lossy_precompressed) delta0(c, i) = Real(delta);
      }
      if (s.bottom == End::Free) t.force_scale(c, s.grains - 1) = Real(0);  // nothing below the last grain
    }
    Kokkos::deep_copy(state_.force_scale, t.force_scale);
    Kokkos::deep_copy(state_.inverse_scale, t.inv);
    Kokkos::deep_copy(state_.static_overlap, delta0);
    return t;
  }

  // Per-grain masses, one row per distinct (profile, dt) among the members that need them.
  // Returns each batch member's row (-1: uniform mass).
  std::vector<int> mass_tables(const std::vector<MemberSpec>& all) {
    std::vector<std::pair<int, double>> rows;  // (member the row is made from, dt)
    std::vector<int> row_of;
    for (int m : members) {
      const MemberSpec& s = all[m];
      if (!kFamilies[family_].grain_masses) {
        row_of.push_back(-1);
        continue;
      }
      auto same = [&](const std::pair<int, double>& r) {
        const MemberSpec& o = all[r.first];
        return r.second == s.dt && o.profile == s.profile && o.mass == s.mass && o.grains == s.grains;
      };
      auto it = std::find_if(rows.begin(), rows.end(), same);
      row_of.push_back(int(it - rows.begin()));
      if (it == rows.end()) rows.emplace_back(m, s.dt);
    }
    state_.accel_scale =
        typename State::ContactTable("chainsim::grains::accel_scale", rows.size(), rows.empty() ? 0 : max_grains);
    state_.grain_mass =
        decltype(state_.grain_mass)("chainsim::grains::mass", rows.size(), rows.empty() ? 0 : max_grains);
    auto accel = Kokkos::create_mirror_view(state_.accel_scale);
    auto mass = Kokkos::create_mirror_view(state_.grain_mass);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const MemberSpec& s = all[rows[r].first];
      for (int i = 0; i < max_grains; ++i) {
        const double m_i = i < s.grains ? s.mass_of(i) : s.mass;
        mass(r, i) = m_i;
        accel(r, i) = Real(s.dt * s.dt / (2 * m_i));  // as constants_of's accel_scale
      }
    }
    Kokkos::deep_copy(state_.accel_scale, accel);
    Kokkos::deep_copy(state_.grain_mass, mass);
    return row_of;
  }

  // The on-site gammas of the members with losses, one row per distinct (damping, chain length).
  // Returns each batch member's row (0 where it has no losses: the kernel reads none).
  std::vector<int> damping_tables(const std::vector<MemberSpec>& all) {
    std::vector<int> rows, row_of;  // rows: the member each row is made from
    for (int m : members) {
      const MemberSpec& s = all[m];
      if (!s.damping.any()) {
        row_of.push_back(0);
        continue;
      }
      auto same = [&](int r) {
        const DampingSpec &a = all[r].damping, &b = s.damping;
        return a.onsite == b.onsite && a.onsite_grains == b.onsite_grains && a.onsite_values == b.onsite_values &&
               all[r].grains == s.grains;
      };
      auto it = std::find_if(rows.begin(), rows.end(), same);
      row_of.push_back(int(it - rows.begin()));
      if (it == rows.end()) rows.push_back(m);
    }
    state_.onsite_damping =
        typename State::ContactTable("chainsim::losses::onsite", rows.size(), rows.empty() ? 0 : max_grains);
    auto gamma = Kokkos::create_mirror_view(state_.onsite_damping);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const MemberSpec& s = all[rows[r]];
      for (int i = 0; i < max_grains; ++i) gamma(r, i) = Real(i < s.grains ? s.damping.onsite_gamma(i) : 0);
    }
    Kokkos::deep_copy(state_.onsite_damping, gamma);
    return row_of;
  }

  // A force on every grain (no grain list): the kernel folds it into the corrector
  // (SineDrive::EveryGrain) and books its work in one slot.
  static bool drives_every_grain(const DriveSpec& d) { return d.kind == DriveKind::Force && !d.grains; }
  static bool drives_listed(const DriveSpec& d) { return d.kind == DriveKind::Force && d.grains; }
  // How many work slots a drive keeps: one per listed driven grain, one for a wall or every grain;
  // and its power values: two per slot, a wall two more (its contact's last two forces).
  static int driven_count(const MemberSpec&, const DriveSpec& d) {
    return drives_listed(d) ? int(d.grains->size()) : d.any() ? 1 : 0;
  }
  static int power_count(const MemberSpec& s, const DriveSpec& d) {
    return 2 * driven_count(s, d) + (d.wall() ? 2 : 0);
  }
  // The grains a force drives (all of them without a list), and the k-th of them.
  static int forced_grains(const MemberSpec& s, const DriveSpec& d) {
    return d.grains ? int(d.grains->size()) : s.grains;
  }
  static int forced_grain(const DriveSpec& d, int k) { return d.grains ? (*d.grains)[k] : k; }
  // The listed grains of all the member's forces, sorted, each once (their observers run after the terms).
  static std::vector<int> listed_grains(const MemberSpec& s) {
    std::vector<int> out;
    for (const DriveSpec& d : s.drives)
      if (drives_listed(d)) out.insert(out.end(), d.grains->begin(), d.grains->end());
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  // The driven grains of the forces with a list, one row per distinct list, and a flag per grain:
  // each member's rows (drive_rows_: all its listed grains; drive_entry_rows_: each drive's own, 0
  // where it has none).
  void drive_tables(const std::vector<MemberSpec>& all) {
    std::vector<std::vector<int>> rows;
    auto row_of = [&](std::vector<int> list) {
      auto it = std::find(rows.begin(), rows.end(), list);
      if (it != rows.end()) return int(it - rows.begin());
      rows.push_back(std::move(list));
      return int(rows.size() - 1);
    };
    drive_rows_.clear(), drive_entry_rows_.clear();
    for (int m : members) {
      const MemberSpec& s = all[m];
      const std::vector<int> listed = listed_grains(s);
      drive_entry_rows_.emplace_back();
      for (const DriveSpec& d : s.drives) drive_entry_rows_.back().push_back(drives_listed(d) ? row_of(*d.grains) : 0);
      drive_rows_.push_back(listed.empty() ? 0 : row_of(listed));
    }
    std::size_t widest = 0;
    for (const auto& r : rows) widest = std::max(widest, r.size());
    state_.drive_grains = decltype(state_.drive_grains)("chainsim::drive::grains", rows.size(), widest);
    state_.drive_flags =
        decltype(state_.drive_flags)("chainsim::drive::flags", rows.size(), rows.empty() ? 0 : max_grains);
    auto list = Kokkos::create_mirror_view(state_.drive_grains);
    auto flags = Kokkos::create_mirror_view(state_.drive_flags);
    Kokkos::deep_copy(flags, 0);
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (std::size_t k = 0; k < rows[r].size(); ++k) {
        list(r, k) = rows[r][k];
        flags(r, rows[r][k]) = 1;
      }
    Kokkos::deep_copy(state_.drive_grains, list);
    Kokkos::deep_copy(state_.drive_flags, flags);
  }

  // Member b's drives as the kernel takes them (both phase conventions in one formula: phase0 and
  // omega at start, model/chain.hpp), each with its grains' row and its work and power columns.
  std::vector<SineDrive> sine_drives(const MemberSpec& s, int b) const {
    std::vector<SineDrive> out;
    int work = 0, power = 0;
    for (std::size_t e = 0; e < s.drives.size(); ++e) {
      const DriveSpec& d = s.drives[e];
      SineDrive k;
      k.kind = drives_every_grain(d) ? SineDrive::EveryGrain : int(d.kind);
      k.amplitude = d.amplitude;
      k.omega = d.absolute_phase && d.ramp != 0 ? 2 * M_PI * drive_start_frequency(d) : 2 * M_PI / d.period;
      k.chirp = 2 * M_PI * d.ramp;
      k.phase0 = drive_start_phase(d);
      k.start = d.start;
      k.end = d.end;
      k.row = drive_entry_rows_[b][e];
      k.count = drives_listed(d) ? int(d.grains->size()) : 0;
      k.work = work, k.power = power;
      work += driven_count(s, d), power += power_count(s, d);
      out.push_back(k);
    }
    return out;
  }

  // The speed that scales a member's thresholds: the kick's or the striker's, else the fastest
  // grain of its initial state.
  static double signal_scale(const MemberSpec& s) {
    double v = s.signal_speed();
    if (v == 0 && s.initial)
      for (double x : s.initial->velocity) v = std::max(v, std::abs(x));
    return v;
  }

  MemberConstants<Real> constants_of(const MemberSpec& s, int profile, int mass_row, int damping_row) const {
    using C = MemberConstants<Real>;
    C c;
    c.grains = s.grains;
    c.profile = profile;
    c.law = kFamilies[family_].law;
    c.precompressed = s.lattice.potential == Potential::PowerLaw && (s.gravity > 0 || s.precompression > 0);
    c.p = Real(s.p);
    c.accel_scale = Real(s.dt * s.dt / (2 * s.mass));
    const double scale = signal_scale(s);
    c.window_threshold = Real(options_.window_tolerance * scale * s.dt);
    c.peak_threshold = Real(options_.peak_threshold * scale * s.dt);
    c.dt = s.dt;
    c.mass = s.mass;
    c.bond = bond_for(s);
    const std::array<double, 3> k = bond_parameters(s);
    for (int j = 0; j < 3; ++j) c.bond_k[j] = Real(k[j]);
    c.grain_masses = mass_row >= 0;
    c.mass_row = std::max(mass_row, 0);
    c.inverse_dt = Real(1 / s.dt);
    c.damping_row = damping_row;
    if (s.damping.any()) {  // needs_grain_masses: the lossy kernel has a mass row
      c.lossy = 1;
      c.contact_damping = Real(s.damping.contact);
      c.kuwabara_kono = Real(s.damping.kuwabara_kono);
    }
    c.periodic = s.top == End::Periodic && s.bottom == End::Periodic;
    c.drives = int(s.drives.size());
    for (std::size_t e = 0; e < s.drives.size(); ++e) {
      const DriveSpec& d = s.drives[e];
      if (d.kind == DriveKind::TopWall) c.top_drive = int(e);
      if (d.kind == DriveKind::BottomWall) c.bottom_drive = int(e);
      c.drive_slots += driven_count(s, d);
    }
    c.drive_count = int(listed_grains(s).size());
    if (s.striker.present) {
      c.top = C::Striker;
      c.striker_force_scale = Real(striker_eta(s));
      c.striker_accel_scale = Real(s.dt * s.dt / (2 * s.striker.mass));
      c.striker_gravity = Real(s.gravity * s.dt * s.dt / 2);
      c.striker_mass = s.striker.mass;
      c.striker_weight = s.striker.mass * s.gravity;
    } else if (s.top == End::Wall) {
      // A wall above grain 0 acts as a grain of its radius would: the lattice bond, or the
      // contact, holding F0 in a precompressed horizontal chain.
      c.top = C::Wall;
      const double eta = s.profile ? s.eta * std::sqrt(s.radius_of(0) / (s.diameter / 2)) : s.eta;
      if (c.bond != BondKind::None) {
        c.top_force_scale = Real(1);
      } else if (s.precompression > 0) {
        c.top_force_scale = Real(s.precompression);
        c.top_inverse_scale = Real(1.0 / std::pow(s.precompression / eta, 1.0 / s.p));
      } else {
        c.top_force_scale = Real(eta);
      }
    }
    return c;
  }

  using HostRows = std::vector<decltype(Kokkos::create_mirror_view(std::declval<typename State::Grid>()))>;

  // Every member at rest in its static equilibrium and its top grain kicked (the exact initial
  // derivatives of the kick), or struck, or started from its [initial] state.
  void initial_state(const std::vector<MemberSpec>& all, const Contacts& t, const std::vector<int>& mass_rows) {
    auto constants = Kokkos::create_mirror_view(state_.constants);
    auto window = Kokkos::create_mirror_view(state_.window);
    auto peak_value = Kokkos::create_mirror_view(state_.peak_value);
    auto peak_time = Kokkos::create_mirror_view(state_.peak_time);
    auto striker = Kokkos::create_mirror_view(state_.striker);
    Kokkos::deep_copy(peak_time, -1.0);
    Kokkos::deep_copy(peak_value, 0.0);
    Kokkos::deep_copy(striker, Real(0));
    HostRows r(values_);
    for (int k = 0; k < values_; ++k) {
      r[k] = Kokkos::create_mirror_view(state_.r[k]);
      Kokkos::deep_copy(r[k], Real(0));
    }
    std::vector<SineDrive> drives;
    for (int b = 0; b < int(members.size()); ++b) {
      const MemberSpec& s = all[members[b]];
      const int profile = t.profile_of[b];
      constants(b) = constants_of(s, profile, mass_rows[b], damping_rows_[b]);
      constants(b).drive_row = drive_rows_[b];
      constants(b).drive_first = int(drives.size());
      const std::vector<SineDrive> mine = sine_drives(s, b);
      drives.insert(drives.end(), mine.begin(), mine.end());
      window(b) = start_rows(r, b, s, constants(b), mine, t, profile);
      if (s.striker.present) {
        // Just touching grain 0 where it starts (at rest, or as [initial] puts it): no contact
        // force yet, only the striker's weight.
        striker(b, 0) = r[0](b, 0);
        striker(b, 1) = Real(s.striker.velocity * s.dt);
        striker(b, 2) = constants(b).striker_gravity;
      }
      if (s.v_i > 0) {
        peak_value(b, 0) = s.v_i;  // the kicked grain's leading peak is the kick itself
        peak_time(b, 0) = 0.0;
      }
    }
    for (int k = 0; k < values_; ++k) Kokkos::deep_copy(state_.r[k], r[k]);
    state_.drives = decltype(state_.drives)("chainsim::drive::drives", drives.size());
    for (std::size_t e = 0; e < drives.size(); ++e) state_.drives(e) = drives[e];
    Kokkos::deep_copy(state_.constants, constants);
    Kokkos::deep_copy(state_.window, window);
    Kokkos::deep_copy(state_.peak_value, peak_value);
    Kokkos::deep_copy(state_.peak_time, peak_time);
    Kokkos::deep_copy(state_.striker, striker);
  }

  // Member b's rows at t = 0 (psi and its scaled derivatives, h^k psi^(k) / k!), and the active
  // window they start with: what the state, the kick and the drive stir, plus the margin.
  int start_rows(HostRows& r, int b, const MemberSpec& s, const MemberConstants<Real>& c,
                 const std::vector<SineDrive>& drives, const Contacts& t, int profile) const {
    static constexpr double factorial[6] = {1, 1, 2, 6, 24, 120};
    const int margin = options_.advance.window_margin;
    const bool active = options_.advance.active_window;
    int window = active ? std::min(s.grains, 1 + margin) : s.grains;
    if (c.periodic) window = s.grains;  // a ring has no undisturbed end
    if (s.initial || s.lattice.potential != Potential::PowerLaw || (s.damping.any() && !s.striker.present)) {
      // Smooth two-sided forces, a given state, or a kick into losses (the drag acts at
      // t = 0): derivatives from the forces themselves. A striker starts where all is at rest.
      const auto d = numeric_derivatives(s, c, t, profile);
      const int known = values_ < 5 ? values_ : 5;  // d: psi up to the snap
      int stirred = 0;
      for (int g = 0; g < s.grains; ++g) {
        double scale = 1;
        for (int k = 0; k < known; ++k) {
          r[k](b, g) = Real(d[k][g] * scale);
          scale *= s.dt / (k + 1);
          if (d[k][g] != 0) stirred = g + 1;
        }
      }
      if (active) window = std::max(window, std::min(s.grains, stirred + margin));
    } else if (!s.striker.present) {
      // The kick, with the exact initial derivatives (a zero-jerk start leaves an energy
      // offset ~ dt^2): only the kicked grain and its two neighbours below have any.
      const auto d = initial_derivatives(s, t.force_scale(profile, 0), t.inv(profile, 0),
                                         s.grains > 1 ? double(t.force_scale(profile, 1)) : 0.0,
                                         s.grains > 1 ? double(t.inv(profile, 1)) : 1.0);
      r[1](b, 0) = Real(s.v_i * s.dt);
      for (int k = 3; k < values_; ++k) {
        const double scale = std::pow(s.dt, k) / factorial[k];
        for (int g = 0; g < 3 && g < s.grains; ++g) r[k](b, g) = Real(d[k - 3][g] * scale);
      }
    }
    for (std::size_t e = 0; e < s.drives.size(); ++e) {
      const DriveSpec& given = s.drives[e];
      if (given.kind != DriveKind::Force) continue;
      // The driven grains inside the window from the start, and the drive's own derivatives at
      // t = 0 in their state (the force, its rate and curvature: F = A sin(phase)).
      const SineDrive& d = drives[e];
      const int deepest = given.grains ? given.grains->back() : s.grains - 1;
      if (active) window = std::max(window, std::min(s.grains, deepest + 1 + margin));
      if (d.start == 0) {
        const double w = d.omega, sin0 = std::sin(d.phase0), cos0 = std::cos(d.phase0);
        const double force[3] = {d.amplitude * sin0, d.amplitude * cos0 * w,
                                 d.amplitude * (cos0 * d.chirp - sin0 * w * w)};
        for (int k = 0; k < forced_grains(s, given); ++k) {
          const int g = forced_grain(given, k);
          for (int j = 0; j < 3 && j + 2 < values_; ++j)
            r[j + 2](b, g) += Real(force[j] / s.mass_of(g) * std::pow(s.dt, j + 2) / factorial[j + 2]);
        }
      }
    }
    if (c.bottom_drive >= 0) window = s.grains;  // the whole chain feels the floor
    if (c.periodic)  // the ghost column mirrors grain 0 from the start (the probe reads it)
      for (int k = 0; k < values_; ++k) r[k](b, s.grains) = r[k](b, 0);
    return window;
  }

  // Accelerations of every grain at displacements psi, in double on the host, from the kernel's
  // own laws and this batch's tables (the ring's bond, a wall and a free bottom included).
  // With the sides of the drives' switches, each drive at tau after it acts too: a force on its
  // grains, a wall at its place (the top one's contact elastic, as the kernel's).
  std::vector<double> host_accelerations(const MemberSpec& s, const MemberConstants<Real>& c, const Contacts& t,
                                         int profile, const std::vector<double>& psi,
                                         const std::vector<double>& velocity,
                                         const std::vector<DriveSide>* sides = nullptr, double tau = 0) const {
    const int n = s.grains;
    const DriveSide* floor_side = sides && c.bottom_drive >= 0 ? &(*sides)[c.bottom_drive] : nullptr;
    const DriveSide* top_side = sides && c.top_drive >= 0 ? &(*sides)[c.top_drive] : nullptr;
    const double floor = floor_side ? floor_side->place(tau) : 0.0;
    const double floor_speed = floor_side ? floor_side->speed(tau) : 0.0;
    std::vector<double> f(n + 1, 0.0);  // f[i + 1]: contact i; f[0]: from above grain 0
    const double k[3] = {double(c.bond_k[0]), double(c.bond_k[1]), double(c.bond_k[2])};
    // The kernel's contact variant itself (kernels/contacts.hpp), evaluated in double.
    auto contact = [&](double delta, double force_scale, double inv, double rate) {
      double out = 0;
      with_family(family_, [&](auto family) {
        using Contact = typename Family<decltype(family)::value>::Contact;
        if constexpr (Contact::lossy) {
          double power;
          out = Contact::lossy_force(Contact::lossy_compression(delta, inv), rate, force_scale, 1.0 / inv, s.p,
                                     s.damping.contact, s.damping.kuwabara_kono, 1.0, power, k);
        } else {
          out = Contact::force(Contact::compression(delta, inv), force_scale, s.p, k);
        }
      });
      return out;
    };
    for (int i = 0; i < n; ++i) {
      const double below = i + 1 < n ? psi[i + 1] : c.periodic ? psi[0] : floor;
      const double v_below = i + 1 < n ? velocity[i + 1] : c.periodic ? velocity[0] : floor_speed;
      f[i + 1] =
          contact(psi[i] - below, double(t.force_scale(profile, i)), double(t.inv(profile, i)), velocity[i] - v_below);
    }
    if (c.periodic)
      f[0] = f[n];
    else if (top_side)
      f[0] = elastic_contact(top_side->place(tau) - psi[0], double(c.top_force_scale), double(c.top_inverse_scale), s.p,
                             k);
    else if (c.top == MemberConstants<Real>::Wall)
      f[0] = contact(-psi[0], double(c.top_force_scale), double(c.top_inverse_scale), -velocity[0]);
    std::vector<double> a(n);
    for (int i = 0; i < n; ++i) {
      const double drag = c.lossy && s.damping.onsite_at(i) ? s.damping.onsite_gamma(i) * velocity[i] : 0.0;
      a[i] = (f[i] - f[i + 1] - drag) / s.mass_of(i);
    }
    if (sides)
      for (const DriveSide& side : *sides)
        if (side.forces())
          for (int k = 0; k < forced_grains(s, *side.spec); ++k) {
            const int g = forced_grain(*side.spec, k);
            a[g] += side.force(tau) / s.mass_of(g);
          }
    return a;
  }

  // The kernel's contact law without losses, in double (a driven top wall's contact).
  double elastic_contact(double delta, double force_scale, double inv, double p, const double* k) const {
    double out = 0;
    with_family(family_, [&](auto family) {
      using Contact = typename Family<decltype(family)::value>::Contact;
      out = Contact::force(Contact::compression(delta, inv), force_scale, p, k);
    });
    return out;
  }

  // psi and its first four time derivatives at t = 0 for a member started from a state: the
  // acceleration from the forces, jerk and snap by central differences of it along the Taylor
  // path psi + v h + a h^2 / 2 (+ j h^3 / 6), h = dt: errors O(dt^2) in terms of order dt^3
  // and dt^4, below the integrators' own. Needs smooth forces (lattice bonds, contacts that
  // stay closed); a one-sided contact opening at t = 0 is not (strikers take the exact zeros).
  // Members with losses on contacts take forward differences (errors O(dt)): a dashpot's force jumps at t = 0
  // where a kicked contact starts closing from zero overlap, and only t >= 0 is the motion's.
  std::array<std::vector<double>, 5> numeric_derivatives(const MemberSpec& s, const MemberConstants<Real>& c,
                                                         const Contacts& t, int profile) const {
    std::vector<double> psi(s.grains, 0.0), velocity(s.grains, 0.0);
    if (s.initial) {
      psi = s.initial->displacement;
      velocity = s.initial->velocity;
    }
    velocity[0] += s.v_i;
    const auto d = derivatives_from(s, c, t, profile, psi, velocity, nullptr);
    return {d[0], d[1], d[2], d[3], d[4]};
  }

  // The same from the grains at psi with `velocity`, at a time where the drives act as `side` says
  // (null: as host_accelerations without a drive); with sides, the crackle too (d[5]: gear6's r5).
  std::array<std::vector<double>, 6> derivatives_from(const MemberSpec& s, const MemberConstants<Real>& c,
                                                      const Contacts& t, int profile, const std::vector<double>& psi,
                                                      const std::vector<double>& velocity,
                                                      const std::vector<DriveSide>* side) const {
    const int n = s.grains;
    std::array<std::vector<double>, 6> d;
    for (auto& x : d) x.assign(n, 0.0);
    d[0] = psi;
    d[1] = velocity;
    const double h = s.dt;
    const bool forward = s.damping.any() && c.bond == BondKind::None;  // a bond's dashpot is smooth in t
    auto along = [&](double sign, bool with_jerk, double steps = 1) {
      const double hk = steps * h;
      std::vector<double> x(n), u(n);  // and the velocity, for the losses' drag
      for (int i = 0; i < n; ++i) {
        x[i] = d[0][i] + sign * d[1][i] * hk + d[2][i] * hk * hk / 2 +
               (with_jerk ? sign * d[3][i] * hk * hk * hk / 6 : 0.0);
        u[i] = d[1][i] + sign * d[2][i] * hk + (with_jerk ? d[3][i] * hk * hk / 2 : 0.0);
      }
      return host_accelerations(s, c, t, profile, x, u, side, sign * hk);
    };
    d[2] = host_accelerations(s, c, t, profile, d[0], d[1], side);
    if (forward) {
      const std::vector<double> one = along(1, false);
      for (int i = 0; i < n; ++i) d[3][i] = (one[i] - d[2][i]) / h;
      const std::vector<double> one3 = along(1, true), two3 = along(1, true, 2);
      for (int i = 0; i < n; ++i) d[4][i] = (two3[i] - 2 * one3[i] + d[2][i]) / (h * h);
      return d;
    }
    const std::vector<double> ahead = along(1, false), behind = along(-1, false);
    for (int i = 0; i < n; ++i) d[3][i] = (ahead[i] - behind[i]) / (2 * h);
    const std::vector<double> ahead3 = along(1, true), behind3 = along(-1, true);
    for (int i = 0; i < n; ++i) d[4][i] = (ahead3[i] - 2 * d[2][i] + behind3[i]) / (h * h);
    if (side) {  // the third central difference along the path with the snap: O(dt^2), as the snap's
      auto at = [&](double tau) {
        std::vector<double> x(n), u(n);
        for (int i = 0; i < n; ++i) {
          x[i] = d[0][i] + tau * (d[1][i] + tau * (d[2][i] / 2 + tau * (d[3][i] / 6 + tau * d[4][i] / 24)));
          u[i] = d[1][i] + tau * (d[2][i] + tau * (d[3][i] / 2 + tau * d[4][i] / 6));
        }
        return host_accelerations(s, c, t, profile, x, u, side, tau);
      };
      const std::vector<double> a1 = at(h), b1 = at(-h), a2 = at(2 * h), b2 = at(-2 * h);
      for (int i = 0; i < n; ++i) d[5][i] = (a2[i] - 2 * a1[i] + 2 * b1[i] - b2[i]) / (2 * h * h * h);
      for (const DriveSide& one : *side)
        if (one.forces()) exact_drive_terms(s, one, d);
    }
    return d;
  }

  // A force's own part of the differences above (O(dt^2): an error of order dt^4 in the velocity,
  // below gear6's order) replaced by its exact derivatives: the force enters the accelerations
  // linearly, so its difference is the same formula taken of F(t + tau) / m.
  void exact_drive_terms(const MemberSpec& s, const DriveSide& side, std::array<std::vector<double>, 6>& d) const {
    const double h = s.dt, F0 = side.force(0), F1 = side.force(h), F_1 = side.force(-h);
    const double F2 = side.force(2 * h), F_2 = side.force(-2 * h);
    const double differences[3] = {(F1 - F_1) / (2 * h), (F1 - 2 * F0 + F_1) / (h * h),
                                   (F2 - 2 * F1 + 2 * F_1 - F_2) / (2 * h * h * h)};
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < forced_grains(s, *side.spec); ++j) {
        const int g = forced_grain(*side.spec, j);
        d[k + 3][g] += (side.force_rate(k + 1) - differences[k]) / s.mass_of(g);
      }
  }

 public:
  // Jerk, snap and crackle (d^3..d^5 psi / dt^3..5) of grains 1..3 at t = 0, from the kick.
  // f1, f2, f3 are d^k f / d Delta^k of contact 1 (and f1b of contact 2) at Delta = 0.
  static std::array<std::array<double, 3>, 3> initial_derivatives(const MemberSpec& s, double coef0, double inv0,
                                                                  double coef1, double inv1) {
    auto contact_derivative = [&](int k, double force_scale, double inv) {
      if (s.gravity > 0 || s.precompression > 0) {  // f_eq ((1 + x)^p - 1), x = Delta / delta
        double falling = 1;
        for (int j = 0; j < k; ++j) falling *= s.p - j;
        return force_scale * falling * std::pow(inv, k);
      }
      // eta max(Delta, 0)^p at Delta = 0+: finite only for p >= k (and zero above it).
      if (s.p > k) return 0.0;
      if (s.p == k) {
        double fact = 1;
        for (int j = 2; j <= k; ++j) fact *= j;
        return force_scale * fact;
      }
      return 0.0;  // singular (p < k): the start cannot be exact; the corrector absorbs it
    };
    // Per-grain masses where the member has a profile (mass_of is s.mass otherwise).
    const double v = s.v_i, m0 = s.mass_of(0), m1 = s.grains > 1 ? s.mass_of(1) : s.mass,
                 m2 = s.grains > 2 ? s.mass_of(2) : s.mass;
    const double f1 = contact_derivative(1, coef0, inv0), f2 = contact_derivative(2, coef0, inv0),
                 f3 = contact_derivative(3, coef0, inv0), g1 = contact_derivative(1, coef1, inv1);
    const double j0 = -f1 * v / m0, j1 = f1 * v / m1;
    const double third0 = f3 * v * v * v + f1 * (j0 - j1), third1 = g1 * j1;
    return {
        {{j0, j1, 0.0}, {-f2 * v * v / m0, f2 * v * v / m1, 0.0}, {-third0 / m0, (third0 - third1) / m1, third1 / m2}}};
  }

 private:
  BatchOptions options_;
  int family_;  // the members' kernel family (an index of kFamilies)
  int values_;
  bool fused_;
  Contacts contacts_;
  std::vector<int> damping_rows_;  // per batch member (damping_tables)
  std::vector<int> drive_rows_;    // per batch member: its listed grains' row (drive_tables)
  std::vector<std::vector<int>> drive_entry_rows_;  // per batch member and drive: its grains' row
};

}  // namespace chainsim
