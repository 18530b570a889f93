// The results schema: the table of datasets and attributes, their extents and their validation.
#include "io/results_schema.hpp"

#include <algorithm>
#include <stdexcept>
#include <type_traits>
#include <variant>

#include "io/hdf5_handles.hpp"

namespace chainsim::schema {
namespace {

constexpr Presence kAlways{"every run", nullptr, nullptr, false};
constexpr Presence kPeaks{"observe.leading_peak", [](const RunResults& r) { return r.has_peaks; },
                          [](RunResults& r) { r.has_peaks = true; }, true};
constexpr Presence kPulse{"observe.pulse", [](const RunResults& r) { return r.has_pulse; },
                          [](RunResults& r) { r.has_pulse = true; }, true};
constexpr Presence kEnergy{"observe.energy", [](const RunResults& r) { return r.has_energy; },
                           [](RunResults& r) { r.has_energy = true; }, true};
constexpr Presence kFront{"observe.front", [](const RunResults& r) { return r.has_front; },
                          [](RunResults& r) { r.has_front = true; }, true};
// Present with a snapshot time; reading /snapshots/requested is what marks it.
constexpr Presence kSnapshots{"observe.snapshots", [](const RunResults& r) { return !r.snapshot_request.empty(); },
                              [](RunResults&) {}, true};
// /snapshots/acceleration, within the snapshots' group: a dataset whose presence is not its group's
// is read where it exists (results_reader.cpp).
constexpr Presence kAcceleration{"observe.snapshot_acceleration",
                                 [](const RunResults& r) { return r.has_snapshot_acceleration; },
                                 [](RunResults& r) { r.has_snapshot_acceleration = true; }, false, true};
constexpr Presence kSeries{"[observe.series]", [](const RunResults& r) { return r.has_series; },
                           [](RunResults& r) { r.has_series = true; }, true, true};
constexpr Presence kGrains{"chain.profile (a grain profile)", [](const RunResults& r) { return r.has_grains; },
                           [](RunResults& r) { r.has_grains = true; }, false, true};
constexpr Presence kStriker{"[striker]", [](const RunResults& r) { return r.has_striker; },
                            [](RunResults& r) { r.has_striker = true; }, true, true};
constexpr Presence kLosses{"[damping]", [](const RunResults& r) { return r.has_losses; },
                           [](RunResults& r) { r.has_losses = true; }, true, true};
constexpr Presence kDrive{"[drive]", [](const RunResults& r) { return r.has_drive; },
                          [](RunResults& r) { r.has_drive = true; }, true, true};
constexpr Presence kModel{"a chain model beyond the paper's", [](const RunResults& r) { return r.has_model; },
                          [](RunResults& r) { r.has_model = true; }, false, true};
constexpr Presence kCheckpoint{"an unfinished run (periodic checkpoint, interrupt)",
                               [](const RunResults& r) { return r.checkpoint.present; },
                               [](RunResults& r) { r.checkpoint.present = true; }, false};

// The field's name for messages and its accessor, from one expression: they cannot disagree.
#define CHAINSIM_FIELD(f) #f, [](RunResults& r) -> Field { return &r.f; }
#define CHAINSIM_ATTRIBUTE(f) #f, [](RunResults& r) -> AttributeField { return &r.f; }

using S = Shape;
using E = Element;
using P = Split;

// clang-format off
const std::vector<Dataset> kDatasets = {
  // path                      shape      element    made by       MPI split     RunResults field
  {"/members/v_i",             S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.v_i)},
  {"/members/p",               S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.p)},
  {"/members/eta",             S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.eta)},
  {"/members/dt",              S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.dt)},
  {"/members/gravity",         S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.gravity)},
  {"/members/mass",            S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.mass)},
  {"/members/diameter",        S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.diameter)},
  {"/members/grains",          S::M,      E::I64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(members.grains)},
  {"/members/method",          S::M,      E::String, &kAlways,     P::Rows,      CHAINSIM_FIELD(members.method)},
  {"/members/precision",       S::M,      E::String, &kAlways,     P::Rows,      CHAINSIM_FIELD(members.precision)},
  {"/members/law",             S::M,      E::String, &kAlways,     P::Rows,      CHAINSIM_FIELD(members.law)},
  {"/peaks/value",             S::MxN,    E::F64,    &kPeaks,      P::Rows,      CHAINSIM_FIELD(peak_value)},
  {"/peaks/time",              S::MxN,    E::F64,    &kPeaks,      P::Rows,      CHAINSIM_FIELD(peak_time)},
  {"/pulse/max_compression",   S::MxN,    E::F64,    &kPulse,      P::Rows,      CHAINSIM_FIELD(max_compression)},
  {"/pulse/displacement",      S::MxN,    E::F64,    &kPulse,      P::Rows,      CHAINSIM_FIELD(pulse_displacement)},
  {"/energy/time",             S::MxS,    E::F64,    &kEnergy,     P::Rows,      CHAINSIM_FIELD(energy_time)},
  {"/energy/total",            S::MxS,    E::F64,    &kEnergy,     P::Rows,      CHAINSIM_FIELD(energy_total)},
  {"/energy/drift",            S::MxS,    E::F64,    &kEnergy,     P::Rows,      CHAINSIM_FIELD(energy_drift)},
  {"/losses/time",             S::MxS,    E::F64,    &kLosses,     P::Rows,      CHAINSIM_FIELD(losses_time)},
  {"/losses/dissipated",       S::MxS,    E::F64,    &kLosses,     P::Rows,      CHAINSIM_FIELD(dissipated)},
  {"/drive/time",              S::MxS,    E::F64,    &kDrive,      P::Rows,      CHAINSIM_FIELD(drive_time)},
  {"/drive/work",              S::MxS,    E::F64,    &kDrive,      P::Rows,      CHAINSIM_FIELD(drive_work)},
  {"/front/time",              S::MxS,    E::F64,    &kFront,      P::Rows,      CHAINSIM_FIELD(front_time)},
  {"/front/grain",             S::MxS,    E::F64,    &kFront,      P::Rows,      CHAINSIM_FIELD(front_grain)},
  {"/front/window",            S::MxS,    E::F64,    &kFront,      P::Rows,      CHAINSIM_FIELD(window_grains)},
  {"/snapshots/requested",     S::K,      E::F64,    &kSnapshots,  P::Lead,      CHAINSIM_FIELD(snapshot_request)},
  {"/snapshots/time",          S::MxK,    E::F64,    &kSnapshots,  P::Rows,      CHAINSIM_FIELD(snapshot_time)},
  {"/snapshots/velocity",      S::MxKxN,  E::F64,    &kSnapshots,  P::Rows,      CHAINSIM_FIELD(snapshot_velocity)},
  {"/snapshots/displacement",  S::MxKxN,  E::F64,    &kSnapshots,  P::Rows,      CHAINSIM_FIELD(snapshot_displacement)},
  {"/snapshots/acceleration",  S::MxKxN,  E::F64,  &kAcceleration, P::Rows, CHAINSIM_FIELD(snapshot_acceleration)},
  {"/series/grains",           S::G,      E::I64,    &kSeries,     P::Lead,      CHAINSIM_FIELD(series_grains)},
  {"/series/time",             S::MxT,    E::F64,    &kSeries,     P::Rows,      CHAINSIM_FIELD(series_time)},
  {"/series/displacement",     S::MxTxG,  E::F64,    &kSeries,     P::Rows, CHAINSIM_FIELD(series_displacement)},
  {"/series/velocity",         S::MxTxG,  E::F64,    &kSeries,     P::Rows,      CHAINSIM_FIELD(series_velocity)},
  {"/series/acceleration",     S::MxTxG,  E::F64,    &kSeries,     P::Rows, CHAINSIM_FIELD(series_acceleration)},
  {"/series/kinetic_energy",   S::MxTxG,  E::F64,    &kSeries,     P::Rows,      CHAINSIM_FIELD(series_kinetic)},
  {"/series/potential_energy", S::MxTxG,  E::F64,    &kSeries,     P::Rows, CHAINSIM_FIELD(series_potential)},
  {"/grains/mass",             S::MxN,    E::F64,    &kGrains,     P::Rows,      CHAINSIM_FIELD(grain_mass)},
  {"/grains/radius",           S::MxN,    E::F64,    &kGrains,     P::Rows,      CHAINSIM_FIELD(grain_radius)},
  {"/striker/mass",            S::M,      E::F64,    &kStriker,    P::Rows,      CHAINSIM_FIELD(striker_mass)},
  {"/striker/speed",           S::M,      E::F64,    &kStriker,    P::Rows,      CHAINSIM_FIELD(striker_speed)},
  {"/striker/time",            S::MxS,    E::F64,    &kStriker,    P::Rows,      CHAINSIM_FIELD(striker_time)},
  {"/striker/velocity",        S::MxS,    E::F64,    &kStriker,    P::Rows,      CHAINSIM_FIELD(striker_velocity)},
  {"/striker/displacement",    S::MxS,    E::F64,    &kStriker,    P::Rows,      CHAINSIM_FIELD(striker_displacement)},
  {"/model/summary",           S::M,      E::String, &kModel,      P::Rows,      CHAINSIM_FIELD(model_summary)},
  {"/status/code",             S::M,      E::I32,    &kAlways,     P::Rows,      CHAINSIM_FIELD(status_code)},
  {"/status/step",             S::M,      E::I64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(status_step)},
  {"/status/time",             S::M,      E::F64,    &kAlways,     P::Rows,      CHAINSIM_FIELD(status_time)},
  {"/status/message",          S::M,      E::String, &kAlways,     P::Rows,      CHAINSIM_FIELD(status_message)},
  {"/checkpoint/energy0",      S::M,      E::F64,    &kCheckpoint, P::Rows,      CHAINSIM_FIELD(checkpoint.energy0)},
  {"/checkpoint/stopped",      S::M,      E::I32,    &kCheckpoint, P::Rows,      CHAINSIM_FIELD(checkpoint.stopped)},
  {"/checkpoint/blob_names",   S::B,      E::String, &kCheckpoint, P::RankBlobs, CHAINSIM_FIELD(checkpoint.blob_names)},
  {"/checkpoint/blobs",        S::Blobs,  E::Bytes,  &kCheckpoint, P::RankBlobs, CHAINSIM_FIELD(checkpoint.blobs)},
};

const std::vector<Attribute> kAttributes = {
  {"/",           "chainsim_version", E::String, CHAINSIM_ATTRIBUTE(chainsim_version)},
  {"/",           "git_revision",     E::String, CHAINSIM_ATTRIBUTE(git_revision)},
  {"/",           "kokkos_version",   E::String, CHAINSIM_ATTRIBUTE(kokkos_version)},
  {"/",           "backend",          E::String, CHAINSIM_ATTRIBUTE(backend)},
  {"/",           "scene",            E::String, CHAINSIM_ATTRIBUTE(scene_text)},
  {"/",           "complete",         E::I32,    CHAINSIM_ATTRIBUTE(complete)},
  {"/",           "wall_seconds",     E::F64,    CHAINSIM_ATTRIBUTE(wall_seconds)},
  {"/",           "grain_steps",      E::F64,    CHAINSIM_ATTRIBUTE(grain_steps)},
  {"/checkpoint", "samples_done",     E::I64,    CHAINSIM_ATTRIBUTE(checkpoint.samples_done)},
};

// Program units are the scene's; the paper's scenes use length 1e-5 m, mass 2.36e-5 kg, time 1.0102e-3 s.
const std::vector<Meaning> kMeanings = {
  // path, Python variable, role, units, description
  {"/members/v_i", "v_i", "parameter", "program velocity", "the kick: initial velocity of the top grain"},
  {"/members/p", "p", "parameter", "1", "exponent of the contact law F = eta overlap^p"},
  {"/members/eta", "eta", "parameter", "program force / length^p", "stiffness of the contact law"},
  {"/members/dt", "dt", "parameter", "program time", "time step, as resolved (also for dt = \"auto\")"},
  {"/members/gravity", "gravity", "parameter", "program acceleration", "gravity (0: a horizontal chain)"},
  {"/members/mass", "mass", "parameter", "program mass", "mass of a grain"},
  {"/members/diameter", "diameter", "parameter", "program length", "diameter of a grain"},
  {"/members/grains", "grains", "parameter", "1", "number of grains N of the member's chain"},
  {"/members/method", "method", "parameter", "", "integrator: gear4, gear6 or verlet"},
  {"/members/precision", "precision", "parameter", "", "floating-point precision: double or float"},
  {"/members/law", "law", "parameter", "", "the contact law (or lattice bond) by its kernel path's name"},
  {"/peaks/value", "peak_value", "data", "program velocity",
   "leading velocity peak of grain n (column n-1, grain 1 on top); NaN: none"},
  {"/peaks/time", "peak_time", "data", "program time", "time of the leading peak of grain n"},
  {"/pulse/max_compression", "max_compression", "data", "1",
   "max over time of Delta_n / delta_n, the dynamic over the static overlap of contact n", "contact"},
  {"/pulse/displacement", "pulse_displacement", "data", "program length",
   "displacement psi_n the leading pulse leaves behind at grain n"},
  {"/energy/time", "energy_time", "coordinate", "program time", "time of each energy sample"},
  {"/energy/total", "energy_total", "data", "program energy", "E(t) - E_eq"},
  {"/energy/drift", "energy_drift", "data", "1",
   "(E(t) - E(0)) / E(0); with losses (E + D - E(0)) / E(0); with a drive (E + D - W - E(0)) / max(E(0), E + D)"},
  {"/losses/time", "losses_time", "coordinate", "program time", "time of each losses sample"},
  {"/losses/dissipated", "dissipated", "data", "program energy", "D(t), the energy the losses took so far"},
  {"/drive/time", "drive_time", "coordinate", "program time", "time of each drive sample"},
  {"/drive/work", "drive_work", "data", "program energy", "W(t), the work the drive did so far"},
  {"/front/time", "front_time", "coordinate", "program time", "time of each front sample"},
  {"/front/grain", "front_grain", "data", "1", "deepest grain the leading peak has passed"},
  {"/front/window", "window_grains", "data", "1", "grains in the active window"},
  {"/snapshots/requested", "snapshot", "index", "program time", "requested snapshot times"},
  {"/snapshots/time", "snapshot_time", "coordinate", "program time", "actual snapshot times (whole steps)"},
  {"/snapshots/velocity", "snapshot_velocity", "data", "program velocity", "velocity profile v(n) at each snapshot"},
  {"/snapshots/displacement", "snapshot_displacement", "data", "program length",
   "displacement profile from equilibrium at each snapshot"},
  {"/snapshots/acceleration", "snapshot_acceleration", "data", "program acceleration",
   "acceleration profile at each snapshot: the integrator's 2 r2 / dt^2 (the force at the step's predicted positions)"},
  {"/series/grains", "series_grain", "index", "1", "the chosen grains (observe.series.grains), grain 1 on top"},
  {"/series/time", "series_time", "coordinate", "program time",
   "time of each stop: every sample (t = 0 first) and every observe.series.every_steps steps; NaN past the last"},
  {"/series/displacement", "series_displacement", "data", "program length", "displacement psi of each chosen grain"},
  {"/series/velocity", "series_velocity", "data", "program velocity", "velocity of each chosen grain"},
  {"/series/acceleration", "series_acceleration", "data", "program acceleration",
   "acceleration of each chosen grain: the integrator's, 2 r2 / dt^2 (the force at the step's predicted positions)"},
  {"/series/kinetic_energy", "series_kinetic_energy", "data", "program energy", "m v^2 / 2 of each chosen grain"},
  {"/series/potential_energy", "series_potential_energy", "data", "program energy",
   "energy of the contact (bond) below each chosen grain, grain 1's with the wall or striker above it: summed "
   "over every grain, with the kinetic energy, /energy/total (a striker's own energy aside)"},
  {"/grains/mass", "grain_mass", "data", "program mass", "mass of grain n (a grain profile)"},
  {"/grains/radius", "grain_radius", "data", "program length", "radius of grain n (a grain profile)"},
  {"/striker/mass", "striker_mass", "data", "program mass", "mass of the striker; NaN for members without"},
  {"/striker/speed", "striker_speed", "data", "program velocity", "initial speed of the striker"},
  {"/striker/time", "striker_time", "coordinate", "program time", "time of each striker sample"},
  {"/striker/velocity", "striker_velocity", "data", "program velocity", "velocity of the striker (< 0: moving back)"},
  {"/striker/displacement", "striker_displacement", "data", "program length", "displacement of the striker"},
  {"/model/summary", "model", "parameter", "", "what the member is beyond the paper's chain (empty: the paper's)"},
  {"/status/code", "status_code", "data", "",
   "0 ok, 2 non-finite, 3 overlap, 4 energy drift, 5 interrupted"},
  {"/status/step", "status_step", "data", "1", "steps taken"},
  {"/status/time", "status_time", "data", "program time", "simulated time reached"},
  {"/status/message", "status_message", "data", "", "why the member stopped, if it did"},
  {"/checkpoint/energy0", "checkpoint_energy0", "data", "program energy", "E(0) of each member, for the drift"},
  {"/checkpoint/stopped", "checkpoint_stopped", "data", "", "1 for a member stopped as unstable"},
  {"/checkpoint/blob_names", "checkpoint_blob_names", "data", "", "names of the state blobs"},
  {"/checkpoint/blobs", "checkpoint_blobs", "data", "", "the device state, byte for byte (one dataset per blob)"},
  {"/@chainsim_version", "chainsim_version", "data", "", "version of the chainsim that wrote the file"},
  {"/@git_revision", "git_revision", "data", "", "git revision chainsim was built from"},
  {"/@kokkos_version", "kokkos_version", "data", "", "Kokkos version chainsim was built with"},
  {"/@backend", "backend", "data", "", "Kokkos backend of the run"},
  {"/@scene", "scene", "data", "", "the scene file's text, with any --set"},
  {"/@complete", "complete", "data", "", "1 for a finished run, 0 for a checkpoint of an unfinished one"},
  {"/@wall_seconds", "wall_seconds", "data", "s", "wall-clock time of the run"},
  {"/@grain_steps", "grain_steps", "data", "1", "grain-steps integrated"},
  {"/checkpoint@samples_done", "samples_done", "data", "1", "sample index the run continues from"},
};
// clang-format on

#undef CHAINSIM_FIELD
#undef CHAINSIM_ATTRIBUTE

[[noreturn]] void inconsistent(const std::string& what) { throw h5::Failure("inconsistent results: " + what); }

std::size_t field_size(const Field& f) {
  return std::visit(
      [](auto* p) -> std::size_t {
        if constexpr (std::is_same_v<decltype(p), Table*>)
          return p->data.size();
        else
          return p->size();
      },
      f);
}

}  // namespace

std::string Dataset::group() const {
  const std::string p = path;
  return p.substr(0, p.find_last_of('/'));
}
std::string Dataset::name() const {
  const std::string p = path;
  return p.substr(p.find_last_of('/') + 1);
}

int Dataset::rank() const {
  switch (shape) {
    case Shape::M: case Shape::K: case Shape::B: case Shape::Blobs: return 1;
    case Shape::MxN: case Shape::MxS: case Shape::MxK: return 2;
    case Shape::G:
      return 1;
    case Shape::MxT:
      return 2;
    case Shape::MxKxN:
    case Shape::MxTxG:
      return 3;
  }
  return 0;
}

const std::vector<Dataset>& datasets() { return kDatasets; }
const std::vector<Attribute>& attributes() { return kAttributes; }

const Meaning& meaning(const std::string& key) {
  for (const Meaning& m : kMeanings)
    if (key == m.path) return m;
  throw std::logic_error("results schema: " + key + " has no meaning (add it to kMeanings, results_schema.cpp)");
}
const Meaning& meaning(const Dataset& d) { return meaning(std::string(d.path)); }
const Meaning& meaning(const Attribute& a) { return meaning(std::string(a.group) + "@" + a.name); }

const std::vector<Dimension>& dimensions() {
  static const std::vector<Dimension> kDimensions = {
      {"member", 'M', -1, "one chain of the ensemble (the sweeps' Cartesian product, the first key slowest)"},
      {"grain", 'N', 1, "grain n, counted from the top (grain 1); N is the longest chain's"},
      {"contact", 'N', 1, "contact n, counted from the top (contact 1 first)"},
      {"sample", 'S', -1, "output sample, t = 0 first"},
      {"snapshot", 'K', -1, "snapshot time"},
      {"blob", 'B', -1, "a checkpoint's state blob"},
      {"series_grain", 'G', -1, "a chosen grain of observe.series (its number: /series/grains)"},
      {"series_stop", 'T', -1, "a stop of observe.series: a sample (t = 0 first) or every_steps steps"},
  };
  return kDimensions;
}

std::vector<std::string> dimension_names(const Dataset& d) {
  const char* n = meaning(d).inner ? meaning(d).inner : "grain";
  switch (d.shape) {
    case Shape::M:
      return {"member"};
    case Shape::MxN:
      return {"member", n};
    case Shape::MxS:
      return {"member", "sample"};
    case Shape::MxK:
      return {"member", "snapshot"};
    case Shape::MxKxN:
      return {"member", "snapshot", n};
    case Shape::K:
      return {"snapshot"};
    case Shape::B:
    case Shape::Blobs:
      return {"blob"};
    case Shape::G:
      return {"series_grain"};
    case Shape::MxT:
      return {"member", "series_stop"};
    case Shape::MxTxG:
      return {"member", "series_stop", "series_grain"};
  }
  return {};
}

const char* shape_name(Shape s) {
  switch (s) {
    case Shape::M:
      return "M";
    case Shape::MxN:
      return "MxN";
    case Shape::MxS:
      return "MxS";
    case Shape::MxK:
      return "MxK";
    case Shape::MxKxN:
      return "MxKxN";
    case Shape::K:
      return "K";
    case Shape::B:
      return "B";
    case Shape::Blobs:
      return "Blobs";
    case Shape::G:
      return "G";
    case Shape::MxT:
      return "MxT";
    case Shape::MxTxG:
      return "MxTxG";
  }
  return "";
}

const char* element_name(Element e) {
  switch (e) {
    case Element::F64:
      return "float64";
    case Element::I64:
      return "int64";
    case Element::I32:
      return "int32";
    case Element::String:
      return "string";
    case Element::Bytes:
      return "bytes";
  }
  return "";
}

const char* split_name(Split s) {
  switch (s) {
    case Split::Rows:
      return "rows";
    case Split::Lead:
      return "lead";
    case Split::RankBlobs:
      return "rank_blobs";
  }
  return "";
}

std::vector<const Presence*> presences() {
  std::vector<const Presence*> out;
  for (const Dataset& d : kDatasets)
    if (std::find(out.begin(), out.end(), d.presence) == out.end()) out.push_back(d.presence);
  return out;
}

std::vector<std::string> groups() {
  std::vector<std::string> out;
  for (const Dataset& d : kDatasets)
    if (std::find(out.begin(), out.end(), d.group()) == out.end()) out.push_back(d.group());
  return out;
}

bool has_extent(Shape shape, char letter) {
  switch (letter) {
    case 'M':
      return shape == Shape::M || shape == Shape::MxN || shape == Shape::MxS || shape == Shape::MxK ||
             shape == Shape::MxKxN || shape == Shape::MxT || shape == Shape::MxTxG;
    case 'N': return shape == Shape::MxN || shape == Shape::MxKxN;
    case 'S': return shape == Shape::MxS;
    case 'K': return shape == Shape::K || shape == Shape::MxK || shape == Shape::MxKxN;
    case 'G':
      return shape == Shape::G || shape == Shape::MxTxG;
    case 'T':
      return shape == Shape::MxT || shape == Shape::MxTxG;
  }
  return false;
}

std::size_t Extents::inner(const std::string& group, char letter) const {
  for (const auto& [g, x] : letter == 'N' ? n : s)
    if (g == group) return x;
  return 0;
}

Extents extents_of(const RunResults& r) {
  Extents e;
  e.m = r.member_count(), e.k = r.snapshot_request.size(), e.b = r.checkpoint.blobs.size();
  e.g = r.series_grains.size(), e.t = r.series_time.cols;
  for (const Dataset& d : kDatasets) {
    if (!d.present(r)) continue;
    for (char letter : {'N', 'S'}) {
      auto& bound = letter == 'N' ? e.n : e.s;
      const std::string g = d.group();
      if (!has_extent(d.shape, letter) ||
          std::any_of(bound.begin(), bound.end(), [&](const auto& b) { return b.first == g; }))
        continue;
      const Field f = d.of(r);
      std::size_t x = 0;
      if (d.shape == Shape::MxKxN)
        x = e.m * e.k > 0 ? field_size(f) / (e.m * e.k) : r.max_grains();
      else
        x = std::get<Table*>(f)->cols;
      bound.emplace_back(g, x);
    }
  }
  return e;
}

std::vector<std::size_t> dims(const Dataset& d, const Extents& e) {
  const std::string g = d.group();
  switch (d.shape) {
    case Shape::M: return {e.m};
    case Shape::MxN: return {e.m, e.inner(g, 'N')};
    case Shape::MxS: return {e.m, e.inner(g, 'S')};
    case Shape::MxK: return {e.m, e.k};
    case Shape::MxKxN: return {e.m, e.k, e.inner(g, 'N')};
    case Shape::K: return {e.k};
    case Shape::B: case Shape::Blobs: return {e.b};
    case Shape::G:
      return {e.g};
    case Shape::MxT:
      return {e.m, e.t};
    case Shape::MxTxG:
      return {e.m, e.t, e.g};
  }
  return {};
}

std::size_t row_elements(const Dataset& d, const Extents& e) {
  const std::vector<std::size_t> x = dims(d, e);
  std::size_t n = 1;
  for (std::size_t i = 1; i < x.size(); ++i) n *= x[i];
  return n;
}

std::size_t element_size(Element e) {
  switch (e) {
    case Element::F64: return sizeof(double);
    case Element::I64: return sizeof(std::int64_t);
    case Element::I32: return sizeof(int);
    case Element::Bytes: return 1;
    case Element::String: break;  // not fixed-size: hashed and written value by value
  }
  return 0;
}

void validate(const RunResults& r) {
  const Extents e = extents_of(r);
  const std::string m = std::to_string(e.m);
  std::size_t n_max = 0;  // every N of the file is N_max
  bool n_bound = false;
  for (const Dataset& d : kDatasets) {
    if (!d.present(r)) continue;
    const Field f = d.of(r);
    const std::vector<std::size_t> want = dims(d, e);
    // An [M][K][N] dataset of no members takes its N from max_grains(): nothing to compare.
    if (has_extent(d.shape, 'N') && !(d.shape == Shape::MxKxN && e.m * e.k == 0)) {
      const std::size_t n = e.inner(d.group(), 'N');
      if (n_bound && n != n_max)
        inconsistent(std::string(d.field) + " has N = " + std::to_string(n) + " grains, an earlier table " +
                     std::to_string(n_max));
      n_max = n, n_bound = true;
    }
    if (const Table* const* t = std::get_if<Table*>(&f)) {
      const Table& tab = **t;
      if (tab.rows != want[0] || tab.cols != want[1] || tab.data.size() != tab.rows * tab.cols)
        inconsistent(std::string(d.field) + " is " + std::to_string(tab.rows) + "x" + std::to_string(tab.cols) +
                     " with " + std::to_string(tab.data.size()) + " values, expected " + std::to_string(want[0]) + "x" +
                     std::to_string(want[1]));
      continue;
    }
    std::size_t expect = 1;
    for (std::size_t x : want) expect *= x;
    const std::size_t got = field_size(f);
    if (got == expect) continue;
    if (d.shape == Shape::M)
      inconsistent(std::string(d.field) + " has " + std::to_string(got) + " entries for " + m + " members");
    if (d.shape == Shape::B)
      inconsistent(std::string(d.field) + " has " + std::to_string(got) + " entries for " + std::to_string(e.b) +
                   " blobs");
    inconsistent(std::string(d.field) + " has " + std::to_string(got) + " values, not " +
                 h5::shape_text({want.begin(), want.end()}) + " (M = " + m + ", K = " + std::to_string(e.k) +
                 (has_extent(d.shape, 'T') ? ", T = " + std::to_string(e.t) + ", G = " + std::to_string(e.g) : "") +
                 ")");
  }
}

}  // namespace chainsim::schema
