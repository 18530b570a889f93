// MPI ranks share an ensemble: the partition, each rank's part of the file, the coupled run loop.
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
#include <type_traits>
#include <variant>

#include "common/process.hpp"
#include "ensemble/series.hpp"
#include "io/results_schema.hpp"

namespace chainsim::mpi {
namespace {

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

// A per-grain dataset of r (one with an N extent) `n_max` wide.
void widen(const schema::Dataset& d, RunResults& r, std::size_t n_max) {
  const schema::Field f = d.of(r);
  if (Table* const* t = std::get_if<Table*>(&f)) return widen(**t, n_max);
  std::vector<double>& v = *std::get<std::vector<double>*>(f);  // [M][K][N]: M*K rows of N
  const std::size_t rows = r.member_count() * r.snapshot_request.size(), n = rows ? v.size() / rows : n_max;
  if (n == n_max) return;
  std::vector<double> w(rows * n_max, NAN);
  for (std::size_t jk = 0; jk < rows; ++jk) std::copy_n(v.data() + jk * n, n, w.data() + jk * n_max);
  v = std::move(w);
}

// The series `stops` long (a rank's members may have fewer than the ensemble's longest).
void widen_series(RunResults& r, std::size_t stops) {
  const std::size_t t = r.series_time.cols, G = r.series_grains.size(), M = r.member_count();
  if (!r.has_series || t == stops) return;
  widen(r.series_time, stops);
  for (auto* v :
       {&r.series_displacement, &r.series_velocity, &r.series_acceleration, &r.series_kinetic, &r.series_potential}) {
    std::vector<double> w(M * stops * G, NAN);
    for (std::size_t j = 0; j < M; ++j) std::copy_n(v->data() + j * t * G, t * G, w.data() + j * stops * G);
    *v = std::move(w);
  }
}

// This rank's results as its rows of the whole file: N_max wide (the series `stops` long), the root
// attributes agreed by every rank (collective), checkpoint blobs under rank<r>/ (rank 0 adds mpi/ranks first).
RankResults file_part(const std::vector<int>& mine, RunResults local, std::size_t members, int n_max,
                      std::size_t stops) {
  const int me = rank();
  for (const schema::Dataset& d : schema::datasets())
    if (d.present(local) && schema::has_extent(d.shape, 'N')) widen(d, local, std::size_t(n_max));
  widen_series(local, stops);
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
  out.share.grains = std::size_t(n_max);
  out.share.rows.assign(mine.begin(), mine.end());
  out.failed = failed;
  return out;
}

// The rows `mine` of a per-member dataset of `from` into `to`: per-grain ones `local_n` wide.
void pick_rows(const schema::Dataset& d, const RunResults& from, RunResults& to, const std::vector<int>& mine,
               std::size_t local_n, const schema::Extents& e) {
  const std::size_t M = mine.size();
  std::visit(
      [&](auto* src, auto* dst) {
        using T = std::remove_pointer_t<decltype(src)>;
        if constexpr (!std::is_same_v<T, std::remove_pointer_t<decltype(dst)>>) {
          return;
        } else if constexpr (std::is_same_v<T, Table>) {
          const std::size_t cols = schema::has_extent(d.shape, 'N') ? local_n : src->cols;
          *dst = Table(M, cols, NAN);
          for (std::size_t j = 0; j < M; ++j)
            for (std::size_t i = 0; i < cols && i < src->cols; ++i) (*dst)(j, i) = (*src)(std::size_t(mine[j]), i);
        } else if constexpr (std::is_same_v<T, std::vector<double>>) {
          if (d.shape == schema::Shape::M) {
            for (int m : mine) dst->push_back((*src)[std::size_t(m)]);
            return;
          }
          if (d.shape == schema::Shape::MxTxG) {  // [M][T][G]: whole rows
            const std::size_t row = e.t * e.g;
            for (int m : mine) dst->insert(dst->end(), src->begin() + m * row, src->begin() + (m + 1) * row);
            return;
          }
          const std::size_t K = e.k, N = e.inner(d.group(), 'N');  // [M][K][N]
          dst->assign(M * K * local_n, NAN);
          for (std::size_t j = 0; j < M; ++j)
            for (std::size_t k = 0; k < K; ++k)
              std::copy_n(src->data() + (mine[j] * K + k) * N, local_n, dst->data() + (j * K + k) * local_n);
        } else if constexpr (!std::is_same_v<T, std::vector<std::vector<unsigned char>>>) {
          for (int m : mine) dst->push_back((*src)[std::size_t(m)]);
        }
      },
      d.of(from), d.of(to));
}

// This rank's part of a checkpoint file written by a run with the same number of ranks.
RunResults share_of(const RunResults& from, const std::vector<int>& mine, int me) {
  const Checkpoint& fc = from.checkpoint;
  auto it = std::find(fc.blob_names.begin(), fc.blob_names.end(), "mpi/ranks");
  if (it == fc.blob_names.end())
    throw std::invalid_argument(
        fmt::format("resume: the checkpoint was written by a single-process run; resume it without mpirun "
                    "(this run has {} ranks)",
                    size()));
  double ranks = 0;
  std::memcpy(&ranks, fc.blobs[it - fc.blob_names.begin()].data(), sizeof ranks);
  if (int(ranks) != size())
    throw std::invalid_argument(fmt::format("resume: the checkpoint was written by {} MPI ranks, this run has {}; "
                                            "resume with mpirun -np {}", int(ranks), size(), int(ranks)));
  if (from.member_count() < std::size_t(mine.empty() ? 0 : mine.back() + 1))
    throw std::runtime_error("resume: the checkpoint does not match the scene's members");
  RunResults s;
  for (const schema::Attribute& a : schema::attributes())
    std::visit(
        [](auto* src, auto* dst) {
          if constexpr (std::is_same_v<decltype(src), decltype(dst)>) *dst = *src;
        },
        a.of(from), a.of(s));
  s.complete = false, s.grain_steps = 0;  // this rank's grain steps: its blob below
  for (const schema::Presence* p : schema::presences())
    if (p->present && p->present(from)) p->mark(s);
  std::size_t local_n = 0;
  for (int m : mine) local_n = std::max(local_n, std::size_t(from.members.grains[std::size_t(m)]));
  const schema::Extents e = schema::extents_of(from);
  for (const schema::Dataset& d : schema::datasets()) {
    if (!d.present(from)) continue;
    if (d.split == schema::Split::Lead)
      std::visit([](auto* src, auto* dst) { if constexpr (std::is_same_v<decltype(src), decltype(dst)>) *dst = *src; },
                 d.of(from), d.of(s));
    else if (d.split == schema::Split::Rows)
      pick_rows(d, from, s, mine, local_n, e);
  }
  Checkpoint& c = s.checkpoint;  // the blobs: this rank's, under rank<me>/
  c.unchecked = fc.unchecked;    // a checkpoint without checksums is refused under MPI too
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

namespace {

// Progress (summed over the ranks), the stop decision and the wall-clock checkpoint decision
// travel in a non-blocking MPI_Iallreduce posted at every sample and read `kLag` samples later:
// the ranks are coupled with that much slack instead of meeting at every sample (on shared or
// noisy cores that runs them in lockstep with each other's stalls). A stop asked on any rank at
// sample s stops every rank at sample s + kLag; the progress shown is `kLag` samples old (rank
// 0's own for the first ones), exact at the last sample, where every rank meets anyway.
// Wall-clock checkpoints: rank 0's clock asks, the reduction carries the request, and every
// rank checkpoints at the sample where it arrives (one request in flight at a time).
class RankCoupling {
 public:
  RankCoupling(const RunOptions& options, int members)
      : on_sample_(options.on_sample), wall_every_(options.checkpoint_wall_seconds), members_(members) {}
  // An exception leaving run_scene (a checkpoint write failing alike on every rank) still
  // completes the requests every rank posted.
  ~RankCoupling() { finish(); }
  RankCoupling(const RankCoupling&) = delete;
  RankCoupling& operator=(const RankCoupling&) = delete;

  // RunOptions::on_sample of this rank's run: false when the ranks agreed to stop.
  bool on_sample(const RunProgress& p) {
    const bool last = p.time >= p.t_end;
    RunProgress shown = p;
    shown.members = members_;
    bool stop = false;
    if (last) {
      post(p, false, false);
      for (auto& q : pending_) shown = global(q);
      pending_.clear();
    } else if (pending_.size() >= kLag) {
      shown = global(pending_.front());
      stop = pending_.front().out[3] > 0;
      wall_due_ = pending_.front().out[4] > 0;
      if (wall_due_) wall_asked_ = false;
      pending_.pop_front();
    }
    const bool ok = on_sample_ ? on_sample_(shown) : true;
    if (!last) {
      const bool ask = rank() == 0 && wall_every_ > 0 && !wall_asked_ &&
                       std::chrono::duration<double>(clock::now() - last_checkpoint_).count() >= wall_every_;
      wall_asked_ = wall_asked_ || ask;
      post(p, !ok, ask);
    }
    return !stop;
  }
  bool checkpoint_due() { return std::exchange(wall_due_, false); }
  void checkpoint_written() { last_checkpoint_ = clock::now(); }
  // Completes the requests still in flight (posted after a stop).
  void finish() {
    for (auto& q : pending_) MPI_Wait(&q.req, MPI_STATUS_IGNORE);
    pending_.clear();
  }

 private:
  using clock = std::chrono::steady_clock;
  struct Pending {
    MPI_Request req = MPI_REQUEST_NULL;
    double in[5] = {0, 0, 0, 0, 0}, out[5] = {0, 0, 0, 0, 0};
    RunProgress p;
  };
  static constexpr std::size_t kLag = 8;

  void post(const RunProgress& p, bool stop, bool ask) {
    Pending& q = pending_.emplace_back();
    q.p = p;
    q.in[0] = p.grain_steps, q.in[1] = p.failed, q.in[2] = p.finished, q.in[3] = stop, q.in[4] = ask;
    MPI_Iallreduce(q.in, q.out, 5, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD, &q.req);
  }
  RunProgress global(Pending& q) const {
    MPI_Wait(&q.req, MPI_STATUS_IGNORE);
    RunProgress g = q.p;
    g.grain_steps = q.out[0], g.failed = int(q.out[1]), g.finished = int(q.out[2]), g.members = members_;
    return g;
  }

  std::function<bool(const RunProgress&)> on_sample_;
  double wall_every_;
  int members_;
  std::deque<Pending> pending_;  // a deque: elements keep their addresses while MPI writes `out`
  clock::time_point last_checkpoint_ = clock::now();
  bool wall_asked_ = false, wall_due_ = false;
};

// Rank 0: the load-balance table on stderr from every rank's row (members, estimated cost,
// grain steps, wall, idle; collective).
void report_balance(const double (&row)[5], bool report) {
  const int ranks = size(), me = rank();
  std::vector<double> rows(me == 0 ? 5 * std::size_t(ranks) : 0);
  MPI_Gather(row, 5, MPI_DOUBLE, rows.data(), 5, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  if (me != 0 || !report) return;
  double total_cost = 0, max_wall = 0, sum_wall = 0;
  for (int r = 0; r < ranks; ++r)
    total_cost += rows[5 * r + 1], max_wall = std::max(max_wall, rows[5 * r + 3]), sum_wall += rows[5 * r + 3];
  print_or_drop(stderr, "load balance, {} ranks (cost: estimated grain-steps; idle: waiting for the slowest rank):\n",
                ranks);
  print_or_drop(stderr, "  rank  members   est. cost  share   grain-steps    wall s    idle s\n");
  for (int r = 0; r < ranks; ++r) {
    const double* x = &rows[5 * r];
    print_or_drop(stderr, "  {:4d}  {:7.0f}  {:10.3g}  {:4.1f}%  {:12.4g}  {:8.3f}  {:8.3f}\n", r, x[0], x[1],
                  total_cost > 0 ? 100 * x[1] / total_cost : 0.0, x[2], x[3], x[4]);
  }
  print_or_drop(stderr, "  imbalance (max / mean wall): {:.3f}\n", sum_wall > 0 ? max_wall * ranks / sum_wall : 1.0);
}

}  // namespace

RankResults run_scene_ranks(const Scene& scene, const RunOptions& options, const CheckpointWriter& write_checkpoint,
                            bool report) {
  using clock = std::chrono::steady_clock;
  const auto parts = partition(scene, size());
  const std::vector<int>& mine = parts[std::size_t(rank())];
  const Scene local_scene = subset(scene, mine);
  int n_max = 0;
  for (const auto& m : scene.members) n_max = std::max(n_max, m.grains);
  const std::size_t stops = series_stop_count(scene, sample_times(scene));

  RankCoupling coupling(options, int(scene.members.size()));
  RunOptions o;
  o.on_sample = [&](const RunProgress& p) { return coupling.on_sample(p); };
  o.checkpoint_every = options.checkpoint_every;
  o.checkpoint_wall_seconds = 0;  // rank clocks differ: the agreed request instead
  o.checkpoint_due = [&] { return coupling.checkpoint_due(); };
  if (write_checkpoint)
    o.on_checkpoint = [&](const RunResults& r) {
      RankResults part = file_part(mine, r, scene.members.size(), n_max, stops);
      write_checkpoint(part.local, part.share);
      coupling.checkpoint_written();
    };
  RunResults from;
  if (options.resume) {
    from = share_of(*options.resume, mine, rank());
    o.resume = &from;
  }

  const auto t0 = clock::now();
  RunResults local = run_scene(local_scene, o);
  coupling.finish();
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  MPI_Barrier(MPI_COMM_WORLD);  // the wait here is this rank's idle time
  const double idle = std::chrono::duration<double>(clock::now() - t0).count() - wall;

  double cost = 0;
  for (const auto& m : local_scene.members) cost += estimated_cost(scene, m);
  report_balance({double(mine.size()), cost, local.grain_steps, wall, idle}, report);
  return file_part(mine, std::move(local), scene.members.size(), n_max, stops);
}

}  // namespace chainsim::mpi
