#include "mpi_run.hpp"

#include <fmt/format.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <numeric>
#include <stdexcept>

namespace chainsim::mpi {
namespace {

// Packs a RunResults into bytes and back: one function, `serialize`, walks the fields for both.
struct Writer {
  std::vector<unsigned char> buf;
  template <class T> void pod(T& x) {
    const auto* p = reinterpret_cast<const unsigned char*>(&x);
    buf.insert(buf.end(), p, p + sizeof(T));
  }
  template <class T> void vec(std::vector<T>& v) {
    std::uint64_t n = v.size();
    pod(n);
    const auto* p = reinterpret_cast<const unsigned char*>(v.data());
    buf.insert(buf.end(), p, p + n * sizeof(T));
  }
  void vec(std::vector<std::string>& v) {
    std::uint64_t n = v.size();
    pod(n);
    for (auto& s : v) str(s);
  }
  void vec(std::vector<std::vector<unsigned char>>& v) {
    std::uint64_t n = v.size();
    pod(n);
    for (auto& b : v) vec(b);
  }
  void str(std::string& s) {
    std::uint64_t n = s.size();
    pod(n);
    buf.insert(buf.end(), s.begin(), s.end());
  }
};

struct Reader {
  const unsigned char* p;
  const unsigned char* end;
  void need(std::size_t n) {
    if (std::size_t(end - p) < n) throw std::runtime_error("mpi: truncated results from a rank");
  }
  template <class T> void pod(T& x) {
    need(sizeof(T));
    std::memcpy(&x, p, sizeof(T));
    p += sizeof(T);
  }
  template <class T> void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    need(n * sizeof(T));
    v.resize(n);
    if (n) std::memcpy(v.data(), p, n * sizeof(T));
    p += n * sizeof(T);
  }
  void vec(std::vector<std::string>& v) {
    std::uint64_t n = 0;
    pod(n);
    v.resize(n);
    for (auto& s : v) str(s);
  }
  void vec(std::vector<std::vector<unsigned char>>& v) {
    std::uint64_t n = 0;
    pod(n);
    v.resize(n);
    for (auto& b : v) vec(b);
  }
  void str(std::string& s) {
    std::uint64_t n = 0;
    pod(n);
    need(n);
    s.assign(reinterpret_cast<const char*>(p), n);
    p += n;
  }
};

template <class A> void table(A& a, Table& t) {
  a.pod(t.rows);
  a.pod(t.cols);
  a.vec(t.data);
}

// Everything per member, the flags and the checkpoint; provenance and the scene text are the
// same on every rank and come from rank 0's own results.
template <class A> void serialize(A& a, RunResults& r) {
  MemberTable& m = r.members;
  for (auto* v : {&m.v_i, &m.p, &m.eta, &m.dt, &m.gravity, &m.mass, &m.diameter}) a.vec(*v);
  a.vec(m.grains);
  for (auto* v : {&m.method, &m.precision, &m.law}) a.vec(*v);
  a.pod(r.has_peaks), a.pod(r.has_pulse), a.pod(r.has_energy), a.pod(r.has_front);
  for (Table* t : {&r.peak_value, &r.peak_time, &r.max_compression, &r.pulse_displacement, &r.energy_time,
                   &r.energy_total, &r.energy_drift, &r.front_time, &r.front_grain, &r.window_grains, &r.snapshot_time})
    table(a, *t);
  a.vec(r.snapshot_velocity), a.vec(r.snapshot_displacement);
  a.vec(r.status_code), a.vec(r.status_step), a.vec(r.status_time), a.vec(r.status_message);
  Checkpoint& c = r.checkpoint;
  a.pod(c.present), a.pod(c.samples_done);
  a.vec(c.energy0), a.vec(c.stopped), a.vec(c.blob_names), a.vec(c.blobs);
  a.pod(r.complete), a.pod(r.wall_seconds), a.pod(r.grain_steps);
}

int max_grains(const MemberTable& m) {
  std::int64_t n = 0;
  for (auto g : m.grains) n = std::max(n, g);
  return int(n);
}

std::vector<unsigned char> bytes_of(double x) {
  std::vector<unsigned char> b(sizeof x);
  std::memcpy(b.data(), &x, sizeof x);
  return b;
}

// Rank 0: the whole ensemble from the ranks' shares, laid out as a single-process run lays it.
RunResults merge(const Scene& scene, const std::vector<std::vector<int>>& parts, std::vector<RunResults>& shares) {
  RunResults out;
  const RunResults& first = shares[0];
  out.chainsim_version = first.chainsim_version, out.git_revision = first.git_revision;
  out.kokkos_version = first.kokkos_version, out.backend = first.backend, out.scene_text = first.scene_text;
  out.has_peaks = first.has_peaks, out.has_pulse = first.has_pulse;
  out.has_energy = first.has_energy, out.has_front = first.has_front;
  out.snapshot_request = first.snapshot_request;
  const std::size_t M = scene.members.size(), K = out.snapshot_request.size(), S = sample_times(scene).size() + 1;
  int n_max = 0;
  for (const auto& m : scene.members) n_max = std::max(n_max, m.grains);
  if (out.has_peaks) out.peak_value = out.peak_time = Table(M, n_max, NAN);
  if (out.has_pulse) out.max_compression = out.pulse_displacement = Table(M, n_max, NAN);
  if (out.has_energy) out.energy_time = out.energy_total = out.energy_drift = Table(M, S, NAN);
  if (out.has_front) out.front_time = out.front_grain = out.window_grains = Table(M, S, NAN);
  out.snapshot_time = Table(M, K, NAN);
  out.snapshot_velocity.assign(M * K * n_max, NAN);
  out.snapshot_displacement.assign(M * K * n_max, NAN);
  MemberTable& mt = out.members;
  for (auto* v : {&mt.v_i, &mt.p, &mt.eta, &mt.dt, &mt.gravity, &mt.mass, &mt.diameter}) v->resize(M);
  mt.grains.resize(M);
  for (auto* v : {&mt.method, &mt.precision, &mt.law}) v->resize(M);
  out.status_code.resize(M), out.status_step.resize(M), out.status_time.resize(M), out.status_message.resize(M);

  bool checkpoint = false;
  for (const auto& s : shares) checkpoint = checkpoint || s.checkpoint.present;
  Checkpoint& c = out.checkpoint;
  if (checkpoint) {
    c.present = true;
    c.samples_done = first.checkpoint.samples_done;
    c.energy0.assign(M, 0.0);
    c.stopped.assign(M, 0);
    c.blob_names.push_back("mpi/ranks");
    c.blobs.push_back(bytes_of(double(shares.size())));
  }
  out.complete = true;
  for (std::size_t r = 0; r < shares.size(); ++r) {
    RunResults& s = shares[r];
    const std::vector<int>& mine = parts[r];
    if (s.member_count() != mine.size()) throw std::runtime_error(fmt::format("mpi: rank {} returned {} members, not {}", r, s.member_count(), mine.size()));
    const std::size_t local_n = std::size_t(max_grains(s.members));
    for (std::size_t j = 0; j < mine.size(); ++j) {
      const std::size_t m = std::size_t(mine[j]);
      const MemberTable& sm = s.members;
      mt.v_i[m] = sm.v_i[j], mt.p[m] = sm.p[j], mt.eta[m] = sm.eta[j], mt.dt[m] = sm.dt[j];
      mt.gravity[m] = sm.gravity[j], mt.mass[m] = sm.mass[j], mt.diameter[m] = sm.diameter[j];
      mt.grains[m] = sm.grains[j], mt.method[m] = sm.method[j], mt.precision[m] = sm.precision[j], mt.law[m] = sm.law[j];
      auto rows = [&](Table& to, const Table& from) {
        for (std::size_t i = 0; i < from.cols; ++i) to(m, i) = from(j, i);
      };
      if (out.has_peaks) rows(out.peak_value, s.peak_value), rows(out.peak_time, s.peak_time);
      if (out.has_pulse) rows(out.max_compression, s.max_compression), rows(out.pulse_displacement, s.pulse_displacement);
      if (out.has_energy)
        rows(out.energy_time, s.energy_time), rows(out.energy_total, s.energy_total), rows(out.energy_drift, s.energy_drift);
      if (out.has_front)
        rows(out.front_time, s.front_time), rows(out.front_grain, s.front_grain), rows(out.window_grains, s.window_grains);
      rows(out.snapshot_time, s.snapshot_time);
      for (std::size_t k = 0; k < K; ++k)
        for (std::size_t i = 0; i < local_n; ++i) {
          out.snapshot_velocity[(m * K + k) * n_max + i] = s.snapshot_velocity[(j * K + k) * local_n + i];
          out.snapshot_displacement[(m * K + k) * n_max + i] = s.snapshot_displacement[(j * K + k) * local_n + i];
        }
      out.status_code[m] = s.status_code[j], out.status_step[m] = s.status_step[j];
      out.status_time[m] = s.status_time[j], out.status_message[m] = s.status_message[j];
      if (checkpoint && s.checkpoint.present) c.energy0[m] = s.checkpoint.energy0[j], c.stopped[m] = s.checkpoint.stopped[j];
    }
    if (checkpoint) {
      const std::string prefix = fmt::format("rank{}/", r);
      for (std::size_t b = 0; b < s.checkpoint.blob_names.size(); ++b) {
        c.blob_names.push_back(prefix + s.checkpoint.blob_names[b]);
        c.blobs.push_back(std::move(s.checkpoint.blobs[b]));
      }
      c.blob_names.push_back(prefix + "grain_steps");
      c.blobs.push_back(bytes_of(s.grain_steps));
    }
    out.complete = out.complete && s.complete;
    out.wall_seconds = std::max(out.wall_seconds, s.wall_seconds);
    out.grain_steps += s.grain_steps;
  }
  return out;
}

// Every rank's share to rank 0 (one MPI_Gatherv of packed bytes); merged there, empty elsewhere.
RunResults gather(const Scene& scene, const std::vector<std::vector<int>>& parts, RunResults& local) {
  Writer w;
  serialize(w, local);
  if (w.buf.size() > std::size_t(INT_MAX))
    throw std::runtime_error(fmt::format("mpi: rank {} has {:.3g} GB of results, more than one MPI_Gatherv takes (2 GB)", rank(), w.buf.size() / 1e9));
  int n = int(w.buf.size());
  const int ranks = size(), me = rank();
  std::vector<int> counts(me == 0 ? ranks : 0), displs(me == 0 ? ranks : 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<unsigned char> all;
  if (me == 0) {
    long total = 0;
    for (int r = 0; r < ranks; ++r) displs[r] = int(total), total += counts[r];
    if (total > long(INT_MAX)) throw std::runtime_error("mpi: more than 2 GB of results to gather on rank 0");
    all.resize(std::size_t(total));
  }
  MPI_Gatherv(w.buf.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0, MPI_COMM_WORLD);
  if (me != 0) return RunResults{};
  std::vector<RunResults> shares(ranks);
  for (int r = 0; r < ranks; ++r) {
    if (r == 0) {
      shares[0] = local;  // provenance and scene text too
      continue;
    }
    Reader rd{all.data() + displs[r], all.data() + displs[r] + counts[r]};
    serialize(rd, shares[r]);
  }
  return merge(scene, parts, shares);
}

// This rank's part of a checkpoint file written by a run with the same number of ranks.
RunResults share_of(const RunResults& from, const std::vector<int>& mine, int me) {
  const Checkpoint& fc = from.checkpoint;
  auto it = std::find(fc.blob_names.begin(), fc.blob_names.end(), "mpi/ranks");
  if (it == fc.blob_names.end())
    throw std::invalid_argument(fmt::format("resume: the checkpoint was written by a single-process run; resume it without mpirun "
                                            "(this run has {} ranks)", size()));
  double ranks = 0;
  std::memcpy(&ranks, fc.blobs[it - fc.blob_names.begin()].data(), sizeof ranks);
  if (int(ranks) != size())
    throw std::invalid_argument(fmt::format("resume: the checkpoint was written by {} MPI ranks, this run has {}; "
                                            "resume with mpirun -np {}", int(ranks), size(), int(ranks)));
  if (from.member_count() < std::size_t(mine.empty() ? 0 : mine.back() + 1))
    throw std::runtime_error("resume: the checkpoint does not match the scene's members");
  RunResults s;
  s.chainsim_version = from.chainsim_version, s.git_revision = from.git_revision, s.kokkos_version = from.kokkos_version;
  s.backend = from.backend, s.scene_text = from.scene_text, s.complete = false, s.wall_seconds = from.wall_seconds;
  s.has_peaks = from.has_peaks, s.has_pulse = from.has_pulse, s.has_energy = from.has_energy, s.has_front = from.has_front;
  s.snapshot_request = from.snapshot_request;
  const std::size_t M = mine.size(), K = from.snapshot_request.size(), N = from.max_grains();
  const MemberTable& fm = from.members;
  MemberTable& sm = s.members;
  for (int m : mine) {
    sm.v_i.push_back(fm.v_i[m]), sm.p.push_back(fm.p[m]), sm.eta.push_back(fm.eta[m]), sm.dt.push_back(fm.dt[m]);
    sm.gravity.push_back(fm.gravity[m]), sm.mass.push_back(fm.mass[m]), sm.diameter.push_back(fm.diameter[m]);
    sm.grains.push_back(fm.grains[m]), sm.method.push_back(fm.method[m]), sm.precision.push_back(fm.precision[m]);
    sm.law.push_back(fm.law[m]);
    s.status_code.push_back(from.status_code[m]), s.status_step.push_back(from.status_step[m]);
    s.status_time.push_back(from.status_time[m]), s.status_message.push_back(from.status_message[m]);
  }
  const std::size_t local_n = std::size_t(max_grains(sm));
  auto rows = [&](Table& to, const Table& t, std::size_t cols) {
    to = Table(M, cols, NAN);
    for (std::size_t j = 0; j < M; ++j)
      for (std::size_t i = 0; i < cols && i < t.cols; ++i) to(j, i) = t(std::size_t(mine[j]), i);
  };
  if (s.has_peaks) rows(s.peak_value, from.peak_value, local_n), rows(s.peak_time, from.peak_time, local_n);
  if (s.has_pulse) rows(s.max_compression, from.max_compression, local_n), rows(s.pulse_displacement, from.pulse_displacement, local_n);
  if (s.has_energy)
    for (auto [to, t] : {std::pair{&s.energy_time, &from.energy_time}, {&s.energy_total, &from.energy_total}, {&s.energy_drift, &from.energy_drift}})
      rows(*to, *t, t->cols);
  if (s.has_front)
    for (auto [to, t] : {std::pair{&s.front_time, &from.front_time}, {&s.front_grain, &from.front_grain}, {&s.window_grains, &from.window_grains}})
      rows(*to, *t, t->cols);
  rows(s.snapshot_time, from.snapshot_time, K);
  s.snapshot_velocity.assign(M * K * local_n, NAN);
  s.snapshot_displacement.assign(M * K * local_n, NAN);
  for (std::size_t j = 0; j < M; ++j)
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t i = 0; i < local_n; ++i) {
        s.snapshot_velocity[(j * K + k) * local_n + i] = from.snapshot_velocity[(mine[j] * K + k) * N + i];
        s.snapshot_displacement[(j * K + k) * local_n + i] = from.snapshot_displacement[(mine[j] * K + k) * N + i];
      }
  Checkpoint& c = s.checkpoint;
  c.present = true;
  c.samples_done = fc.samples_done;
  for (int m : mine) c.energy0.push_back(fc.energy0[m]), c.stopped.push_back(fc.stopped[m]);
  const std::string prefix = fmt::format("rank{}/", me);
  for (std::size_t b = 0; b < fc.blob_names.size(); ++b) {
    if (fc.blob_names[b].rfind(prefix, 0) != 0) continue;
    const std::string name = fc.blob_names[b].substr(prefix.size());
    if (name == "grain_steps") std::memcpy(&s.grain_steps, fc.blobs[b].data(), sizeof s.grain_steps);
    else c.blob_names.push_back(name), c.blobs.push_back(fc.blobs[b]);
  }
  return s;
}

}  // namespace

Session::Session(int& argc, char**& argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
}
Session::~Session() { MPI_Finalize(); }

int rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

void abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();
}

bool all_ok(bool local_ok) {
  int ok = local_ok ? 1 : 0, all = 0;
  MPI_Allreduce(&ok, &all, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
  return all != 0;
}

double estimated_cost(const Scene& scene, const MemberSpec& m) {
  const double steps = std::ceil(scene.run.t_end / m.dt);
  double mean_window = m.grains;
  if (scene.run.active_window) {
    const TimeScales ts = time_scales(m);
    const double rate = 0.5 * std::max(ts.linear, ts.kick);  // grains per unit time, at most
    const double start = std::min(double(m.grains), double(scene.run.window_margin) + 1);
    if (rate > 0 && scene.run.t_end > 0) {
      const double t_full = (m.grains - start) / rate;  // when the window would reach the floor
      if (t_full >= scene.run.t_end) mean_window = start + 0.5 * rate * scene.run.t_end;
      else mean_window = m.grains - (m.grains - start) * t_full / (2 * scene.run.t_end);
    }
  }
  return steps * mean_window;
}

std::vector<std::vector<int>> partition(const Scene& scene, int ranks) {
  const int M = int(scene.members.size());
  std::vector<double> cost(M);
  for (int m = 0; m < M; ++m) cost[m] = estimated_cost(scene, scene.members[m]);
  std::vector<int> order(M);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cost[a] > cost[b]; });
  std::vector<double> load(ranks, 0.0);
  std::vector<std::vector<int>> parts(ranks);
  for (int m : order) {
    const int r = int(std::min_element(load.begin(), load.end()) - load.begin());
    load[r] += cost[m];
    parts[r].push_back(m);
  }
  for (auto& p : parts) std::sort(p.begin(), p.end());
  return parts;
}

Scene subset(const Scene& scene, const std::vector<int>& members) {
  Scene s = scene;
  s.members.clear();
  for (int m : members) s.members.push_back(scene.members[m]);
  return s;
}

RunResults run_scene_ranks(const Scene& scene, const RunOptions& options, bool report) {
  using clock = std::chrono::steady_clock;
  const int ranks = size(), me = rank();
  const auto parts = partition(scene, ranks);
  const std::vector<int>& mine = parts[me];
  const Scene local_scene = subset(scene, mine);

  RunOptions o;
  // Progress (summed over the ranks) and the stop decision travel in a non-blocking
  // MPI_Iallreduce posted at every sample and read `lag` samples later: the ranks are coupled
  // with that much slack instead of meeting at every sample (on shared or noisy cores that runs
  // them in lockstep with each other's stalls). A stop asked on any rank at sample s stops every
  // rank at sample s + lag; the progress shown is `lag` samples old (rank 0's own for the first
  // ones), exact at the last sample, where every rank meets anyway.
  struct Pending {
    MPI_Request req = MPI_REQUEST_NULL;
    double in[4] = {0, 0, 0, 0}, out[4] = {0, 0, 0, 0};
    RunProgress p;
  };
  constexpr std::size_t lag = 8;
  std::deque<Pending> pending;  // a deque: elements keep their addresses while MPI writes `out`
  const int M = int(scene.members.size());
  auto post = [&](const RunProgress& p, bool stop) {
    Pending& q = pending.emplace_back();
    q.p = p;
    q.in[0] = p.grain_steps, q.in[1] = p.failed, q.in[2] = p.finished, q.in[3] = stop;
    MPI_Iallreduce(q.in, q.out, 4, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD, &q.req);
  };
  auto global = [&](Pending& q) {
    MPI_Wait(&q.req, MPI_STATUS_IGNORE);
    RunProgress g = q.p;
    g.grain_steps = q.out[0], g.failed = int(q.out[1]), g.finished = int(q.out[2]), g.members = M;
    return g;
  };
  o.on_sample = [&](const RunProgress& p) {
    const bool last = p.time >= p.t_end;
    RunProgress shown = p;
    shown.members = M;
    bool stop = false;
    if (last) {
      post(p, false);
      for (auto& q : pending) shown = global(q);
      pending.clear();
    } else if (pending.size() >= lag) {
      shown = global(pending.front());
      stop = pending.front().out[3] > 0;
      pending.pop_front();
    }
    const bool ok = options.on_sample ? options.on_sample(shown) : true;
    if (!last) post(p, !ok);
    return !stop;
  };
  o.checkpoint_every = options.checkpoint_every;
  o.checkpoint_wall_seconds = 0;  // simulated-time checkpoints only: every rank agrees on when
  if (options.on_checkpoint)
    o.on_checkpoint = [&](const RunResults& r) {
      RunResults copy = r;
      RunResults merged = gather(scene, parts, copy);
      if (me == 0) options.on_checkpoint(merged);
    };
  RunResults from;
  if (options.resume) {
    from = share_of(*options.resume, mine, me);
    o.resume = &from;
  }

  const auto t0 = clock::now();
  RunResults local = run_scene(local_scene, o);
  for (auto& q : pending) MPI_Wait(&q.req, MPI_STATUS_IGNORE);  // posted after the stop
  pending.clear();
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  MPI_Barrier(MPI_COMM_WORLD);  // the wait here is this rank's idle time
  const double idle = std::chrono::duration<double>(clock::now() - t0).count() - wall;

  double cost = 0;
  for (const auto& m : local_scene.members) cost += estimated_cost(scene, m);
  double row[6] = {double(mine.size()), cost, local.grain_steps, wall, idle, local.wall_seconds};
  std::vector<double> rows(me == 0 ? 6 * ranks : 0);
  MPI_Gather(row, 6, MPI_DOUBLE, rows.data(), 6, MPI_DOUBLE, 0, MPI_COMM_WORLD);

  RunResults merged = gather(scene, parts, local);
  if (me == 0 && report) {
    double total_cost = 0, max_wall = 0, sum_wall = 0;
    for (int r = 0; r < ranks; ++r) total_cost += rows[6 * r + 1], max_wall = std::max(max_wall, rows[6 * r + 3]), sum_wall += rows[6 * r + 3];
    fmt::print(stderr, "load balance, {} ranks (cost: estimated grain-steps; idle: waiting at the final gather):\n", ranks);
    fmt::print(stderr, "  rank  members   est. cost  share   grain-steps    wall s    idle s\n");
    for (int r = 0; r < ranks; ++r) {
      const double* x = &rows[6 * r];
      fmt::print(stderr, "  {:4d}  {:7.0f}  {:10.3g}  {:4.1f}%  {:12.4g}  {:8.3f}  {:8.3f}\n", r, x[0], x[1],
                 total_cost > 0 ? 100 * x[1] / total_cost : 0.0, x[2], x[3], x[4]);
    }
    fmt::print(stderr, "  imbalance (max / mean wall): {:.3f}\n", sum_wall > 0 ? max_wall * ranks / sum_wall : 1.0);
  }
  return merged;
}

}  // namespace chainsim::mpi
