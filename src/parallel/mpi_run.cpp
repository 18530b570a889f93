#include "parallel/mpi_run.hpp"

#include <fmt/format.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <numeric>
#include <thread>
#include <utility>
#include <stdexcept>

namespace chainsim::mpi {
namespace {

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

// A table `cols` wide (NaN beyond the old columns): a rank's tables are as wide as its own
// longest chain, the file's as the ensemble's.
void widen(Table& t, std::size_t cols) {
  if (t.cols == cols) return;
  Table w(t.rows, cols, NAN);
  for (std::size_t j = 0; j < t.rows; ++j) std::copy(t.row(j), t.row(j) + std::min(t.cols, cols), w.row(j));
  t = std::move(w);
}

// This rank's results as its rows of the whole file: N_max wide, the root attributes agreed by
// every rank (collective), checkpoint blobs under rank<r>/ (rank 0 adds mpi/ranks first).
RankResults file_part(const std::vector<int>& mine, RunResults local, std::size_t members, int n_max) {
  const int me = rank();
  const std::size_t N = std::size_t(n_max), local_n = std::size_t(max_grains(local.members));
  const std::size_t M = local.member_count(), K = local.snapshot_request.size();
  if (local.has_peaks) widen(local.peak_value, N), widen(local.peak_time, N);
  if (local.has_pulse) widen(local.max_compression, N), widen(local.pulse_displacement, N);
  if (local_n != N)
    for (auto* v : {&local.snapshot_velocity, &local.snapshot_displacement}) {
      std::vector<double> w(M * K * N, NAN);
      for (std::size_t jk = 0; jk < M * K; ++jk) std::copy_n(v->data() + jk * local_n, local_n, w.data() + jk * N);
      *v = std::move(w);
    }
  const double own_grain_steps = local.grain_steps;
  int complete = local.complete ? 1 : 0, failed = 0;
  for (int c : local.status_code) failed += c != int(Status::Ok) && c != int(Status::Interrupted);
  MPI_Allreduce(MPI_IN_PLACE, &complete, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &local.wall_seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);  // the slowest rank's
  MPI_Allreduce(MPI_IN_PLACE, &local.grain_steps, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);   // whole numbers: exact
  local.complete = complete != 0;
  Checkpoint& c = local.checkpoint;
  if (c.present) {
    const std::string prefix = fmt::format("rank{}/", me);
    for (auto& name : c.blob_names) name = prefix + name;
    c.blob_names.push_back(prefix + "grain_steps");
    c.blobs.push_back(bytes_of(own_grain_steps));
    if (me == 0) {
      c.blob_names.insert(c.blob_names.begin(), "mpi/ranks");
      c.blobs.insert(c.blobs.begin(), bytes_of(double(size())));
    }
  }
  RankResults out;
  out.local = std::move(local);
  out.share.members = members;
  out.share.grains = N;
  out.share.rows.assign(mine.begin(), mine.end());
  out.failed = failed;
  return out;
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
  c.unchecked = fc.unchecked;  // a checkpoint without checksums is refused under MPI too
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

bool barrier_within(double seconds) {
  MPI_Request request = MPI_REQUEST_NULL;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  const auto start = std::chrono::steady_clock::now();
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return true;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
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

RankResults run_scene_ranks(const Scene& scene, const RunOptions& options, const CheckpointWriter& write_checkpoint,
                            bool report) {
  using clock = std::chrono::steady_clock;
  const int ranks = size(), me = rank();
  const auto parts = partition(scene, ranks);
  const std::vector<int>& mine = parts[me];
  const Scene local_scene = subset(scene, mine);
  int n_max = 0;
  for (const auto& m : scene.members) n_max = std::max(n_max, m.grains);

  RunOptions o;
  // Progress (summed over the ranks), the stop decision and the wall-clock checkpoint decision
  // travel in a non-blocking MPI_Iallreduce posted at every sample and read `lag` samples later:
  // the ranks are coupled with that much slack instead of meeting at every sample (on shared or
  // noisy cores that runs them in lockstep with each other's stalls). A stop asked on any rank at
  // sample s stops every rank at sample s + lag; the progress shown is `lag` samples old (rank
  // 0's own for the first ones), exact at the last sample, where every rank meets anyway.
  struct Pending {
    MPI_Request req = MPI_REQUEST_NULL;
    double in[5] = {0, 0, 0, 0, 0}, out[5] = {0, 0, 0, 0, 0};
    RunProgress p;
  };
  constexpr std::size_t lag = 8;
  std::deque<Pending> pending;  // a deque: elements keep their addresses while MPI writes `out`
  // An exception leaving run_scene (a checkpoint write failing alike on every rank) still
  // completes the requests every rank posted.
  struct Drain {
    std::deque<Pending>& pending;
    ~Drain() {
      for (auto& q : pending) MPI_Wait(&q.req, MPI_STATUS_IGNORE);
    }
  } drain{pending};
  const int M = int(scene.members.size());
  // Wall-clock checkpoints: rank 0's clock asks, the reduction carries the request, and every
  // rank checkpoints at the sample where it arrives (one request in flight at a time).
  const double wall_every = options.checkpoint_wall_seconds;
  auto last_checkpoint = clock::now();
  bool wall_asked = false, wall_due = false;
  auto post = [&](const RunProgress& p, bool stop, bool ask) {
    Pending& q = pending.emplace_back();
    q.p = p;
    q.in[0] = p.grain_steps, q.in[1] = p.failed, q.in[2] = p.finished, q.in[3] = stop, q.in[4] = ask;
    MPI_Iallreduce(q.in, q.out, 5, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD, &q.req);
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
      post(p, false, false);
      for (auto& q : pending) shown = global(q);
      pending.clear();
    } else if (pending.size() >= lag) {
      shown = global(pending.front());
      stop = pending.front().out[3] > 0;
      wall_due = pending.front().out[4] > 0;
      if (wall_due) wall_asked = false;
      pending.pop_front();
    }
    const bool ok = options.on_sample ? options.on_sample(shown) : true;
    if (!last) {
      const bool ask = me == 0 && wall_every > 0 && !wall_asked &&
                       std::chrono::duration<double>(clock::now() - last_checkpoint).count() >= wall_every;
      wall_asked = wall_asked || ask;
      post(p, !ok, ask);
    }
    return !stop;
  };
  o.checkpoint_every = options.checkpoint_every;
  o.checkpoint_wall_seconds = 0;  // rank clocks differ: the agreed request below instead
  o.checkpoint_due = [&] { return std::exchange(wall_due, false); };
  if (write_checkpoint)
    o.on_checkpoint = [&](const RunResults& r) {
      RankResults part = file_part(mine, r, scene.members.size(), n_max);
      write_checkpoint(part.local, part.share);
      last_checkpoint = clock::now();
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
  if (me == 0 && report) {
    double total_cost = 0, max_wall = 0, sum_wall = 0;
    for (int r = 0; r < ranks; ++r) total_cost += rows[6 * r + 1], max_wall = std::max(max_wall, rows[6 * r + 3]), sum_wall += rows[6 * r + 3];
    fmt::print(stderr, "load balance, {} ranks (cost: estimated grain-steps; idle: waiting for the slowest rank):\n", ranks);
    fmt::print(stderr, "  rank  members   est. cost  share   grain-steps    wall s    idle s\n");
    for (int r = 0; r < ranks; ++r) {
      const double* x = &rows[6 * r];
      fmt::print(stderr, "  {:4d}  {:7.0f}  {:10.3g}  {:4.1f}%  {:12.4g}  {:8.3f}  {:8.3f}\n", r, x[0], x[1],
                 total_cost > 0 ? 100 * x[1] / total_cost : 0.0, x[2], x[3], x[4]);
    }
    fmt::print(stderr, "  imbalance (max / mean wall): {:.3f}\n", sum_wall > 0 ? max_wall * ranks / sum_wall : 1.0);
  }
  return file_part(mine, std::move(local), scene.members.size(), n_max);
}

}  // namespace chainsim::mpi
