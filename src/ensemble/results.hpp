// What a run produces, on the host: the in-memory mirror of the HDF5 file (see docs/output.md).
// Matrices are row-major std::vectors; row = member, grain n is column n - 1 (grain 1 on top).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace chainsim {

// A dense row-major matrix of doubles, rows x cols; NaN marks "no value" (e.g. no peak found).
struct Table {
  std::size_t rows = 0, cols = 0;
  std::vector<double> data;

  Table() = default;
  Table(std::size_t r, std::size_t c, double fill) : rows(r), cols(c), data(r * c, fill) {}
  double& operator()(std::size_t r, std::size_t c) { return data[r * cols + c]; }
  double operator()(std::size_t r, std::size_t c) const { return data[r * cols + c]; }
  const double* row(std::size_t r) const { return data.data() + r * cols; }
  double* row(std::size_t r) { return data.data() + r * cols; }
};

// Per-member status codes, /status/code.
enum class Status : int { Ok = 0, Running = 1, NonFinite = 2, Overlap = 3, EnergyDrift = 4, Interrupted = 5 };
const char* status_name(Status s);

// The parameters of each member, /members/*. Strings are stored as HDF5 strings.
struct MemberTable {
  std::vector<double> v_i, p, eta, dt, gravity, mass, diameter;
  std::vector<std::int64_t> grains;
  std::vector<std::string> method, precision, law;
  std::size_t size() const { return v_i.size(); }
};

// Everything a resumed run needs beyond the results so far: the device state of each batch,
// byte for byte (so a resumed run is bitwise the uninterrupted one), and the run loop's own.
struct Checkpoint {
  bool present = false;
  std::int64_t samples_done = 0;           // sample index the run continues from
  std::vector<double> energy0;             // E(0) per member
  std::vector<int> stopped;                // members taken out (unstable)
  std::vector<std::string> blob_names;     // "batch0/r0", ...
  std::vector<std::vector<unsigned char>> blobs;
  // Set by read_results for a file whose /checkpoint carries no checksums (written before they
  // existed): nothing vouches for it, so a resume refuses it. A file whose checksums fail does
  // not read at all.
  bool unchecked = false;
};

struct RunResults {
  MemberTable members;

  // /peaks: leading velocity peak of every grain (M x N_max), NaN where none was found.
  bool has_peaks = false;
  Table peak_value, peak_time;

  // /pulse: largest compression ratio Delta_n / delta_n of contact n (free chain: the largest
  // overlap), and the displacement psi_n the leading pulse leaves behind (M x N_max).
  bool has_pulse = false;
  Table max_compression, pulse_displacement;

  // /energy: sampled E(t) - E_eq and drift (E(t) - E(0)) / E(0) (M x samples); for a member
  // with losses the drift is the balance (E(t) + D(t) - E(0)) / E(0), D below.
  bool has_energy = false;
  Table energy_time, energy_total, energy_drift;

  // /losses: the energy D(t) the losses took from each member so far (M x samples), where a
  // member has [damping] (NaN for those without).
  bool has_losses = false;
  Table losses_time, dissipated;

  // /drive: the work W(t) the drive did on each member so far (M x samples), where a member has
  // a [drive] (NaN for those without); the energy balance is then E + D - W = E(0).
  bool has_drive = false;
  Table drive_time, drive_work;

  // /front: deepest grain whose leading peak has passed, and the active window (M x samples).
  bool has_front = false;
  Table front_time, front_grain, window_grains;

  // /snapshots: velocity and displacement profiles at requested times (M x K x N_max).
  std::vector<double> snapshot_request;  // the K times asked for
  Table snapshot_time;                   // M x K, the actual times (a whole number of steps)
  std::vector<double> snapshot_velocity, snapshot_displacement;  // M*K*N_max, row-major
  // /snapshots/acceleration: 2 r2 / dt^2 at each snapshot (observe.snapshot_acceleration).
  bool has_snapshot_acceleration = false;
  std::vector<double> snapshot_acceleration;  // M*K*N_max

  // /series: the chosen grains' time series (observe.series) at each member's T stops (the
  // samples, t = 0 first, and every_steps): G grain numbers (1-based), the stops' times (M x T,
  // NaN past a member's last) and five quantities (M*T*G, row-major); NaN where not reached.
  bool has_series = false;
  std::vector<std::int64_t> series_grains;
  Table series_time;
  std::vector<double> series_displacement, series_velocity, series_acceleration, series_kinetic, series_potential;

  // /grains: each member's per-grain mass and radius (M x N_max), when a member has a profile
  // (members without one get their uniform values).
  bool has_grains = false;
  Table grain_mass, grain_radius;

  // /striker: mass and initial speed (M), sampled velocity and displacement (M x S), when a
  // member has a striker (NaN for those without). Restitution = -velocity / speed once apart.
  bool has_striker = false;
  std::vector<double> striker_mass, striker_speed;
  Table striker_time, striker_velocity, striker_displacement;

  // /model/summary: what each member is beyond the paper's chain, one line (when any member is).
  bool has_model = false;
  std::vector<std::string> model_summary;

  // /status, per member.
  std::vector<int> status_code;
  std::vector<std::int64_t> status_step;
  std::vector<double> status_time;
  std::vector<std::string> status_message;

  // /checkpoint: only in files of unfinished runs (periodic, interrupted).
  Checkpoint checkpoint;

  // Root attributes.
  std::string chainsim_version, git_revision, kokkos_version, backend, scene_text;
  bool complete = false;  // false in a file left by an interrupted run
  double wall_seconds = 0, grain_steps = 0;

  std::size_t member_count() const { return members.size(); }
  std::size_t max_grains() const { return peak_value.cols; }
};

}  // namespace chainsim
