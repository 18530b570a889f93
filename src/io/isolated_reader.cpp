// Reading in a child process: libhdf5 on a damaged file can crash or spin; the parent only loses a child.
//
// libhdf5 trusts a file's metadata: a few flipped bytes can make it read through wild pointers
// (H5HG_read on a damaged global heap, for one) and crash the process, which no check before the
// read can rule out. So the child reads, and the parent gets the results as bytes through a pipe
// (the same binary on both ends: host byte order) or one error.
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <new>
#include <type_traits>
#include <variant>

#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"
#include "io/posix_files.hpp"
#include "io/results_reader.hpp"
#include "io/results_schema.hpp"

namespace chainsim {
namespace {

// Every field of RunResults, for the payload both ways: the schema's datasets and attributes,
// the presence of each group, and what only the reader sets.
template <class R, class F>
void each_field(R& r, F&& f) {
  for (const schema::Dataset& d : schema::datasets()) std::visit([&](auto* field) { f(*field); }, d.of(r));
  for (const schema::Attribute& a : schema::attributes()) std::visit([&](auto* field) { f(*field); }, a.of(r));
  for (const schema::Presence* p : schema::presences()) {
    if (!p->present) continue;
    bool present = p->present(r);
    f(present);
    if constexpr (!std::is_const_v<R>)
      if (present) p->mark(r);
  }
  f(r.checkpoint.unchecked);
}

// Buffered ends of the pipe: the payload streams through (a large file's tables are not copied
// into one buffer first, which made the read of a 130 MB file take twice as long).
struct PipeOut {
  int fd;
  bool ok = true;
  std::vector<char> buf = std::vector<char>(std::size_t(1) << 16);  // larger pieces bypass it
  std::size_t used = 0;
  void raw(const char* p, std::size_t n) {
    while (ok && n > 0) {
      const ssize_t w = ::write(fd, p, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) ok = false;
      else p += w, n -= std::size_t(w);
    }
  }
  void flush() { raw(buf.data(), used), used = 0; }
  void bytes(const void* p, std::size_t n) {
    if (n == 0) return;  // p may be an empty vector's null data(): memcpy must not see it (UBSan)
    if (used + n > buf.size()) flush();
    if (n >= buf.size()) return raw(static_cast<const char*>(p), n);
    std::memcpy(buf.data() + used, p, n), used += n;
  }
};

struct Truncated {};

struct PipeIn {
  int fd;
  std::vector<char> buf = std::vector<char>(std::size_t(1) << 16);  // larger pieces bypass it
  std::size_t at = 0, end = 0;
  // Up to n bytes straight from the pipe; 0 at its end.
  std::size_t raw(char* p, std::size_t n) {
    for (;;) {
      const ssize_t r = ::read(fd, p, n);
      if (r < 0 && errno == EINTR) continue;
      return r > 0 ? std::size_t(r) : 0;
    }
  }
  void bytes(void* out, std::size_t n) {
    if (n == 0) return;  // out may be an empty vector's null data()
    char* p = static_cast<char*>(out);
    const std::size_t have = std::min(n, end - at);
    std::memcpy(p, buf.data() + at, have), at += have, p += have, n -= have;
    while (n >= buf.size()) {  // large: no detour through the buffer
      const std::size_t r = raw(p, n);
      if (r == 0) throw Truncated{};
      p += r, n -= r;
    }
    while (n > 0) {
      at = 0, end = raw(buf.data(), buf.size());
      if (end == 0) throw Truncated{};
      const std::size_t k = std::min(n, end);
      std::memcpy(p, buf.data(), k), at = k, p += k, n -= k;
    }
  }
  std::string rest() {
    std::string s(buf.data() + at, end - at);
    for (std::size_t r; (r = raw(buf.data(), buf.size())) > 0;) s.append(buf.data(), r);
    return s;
  }
};

template <class Sink>
struct Packer {
  Sink& out;
  template <class T>
  void operator()(const T& x) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.bytes(&x, sizeof x);
  }
  void operator()(const std::string& s) { (*this)(std::uint64_t(s.size())), out.bytes(s.data(), s.size()); }
  void operator()(const Table& t) { (*this)(std::uint64_t(t.rows)), (*this)(std::uint64_t(t.cols)), (*this)(t.data); }
  template <class T>
  void operator()(const std::vector<T>& v) {
    (*this)(std::uint64_t(v.size()));
    if constexpr (std::is_trivially_copyable_v<T>)
      out.bytes(v.data(), v.size() * sizeof(T));
    else
      for (const T& x : v) (*this)(x);
  }
};

// The parent's end; the sizes are the child's own (this binary's), read from an intact stream.
template <class Source>
struct Unpack {
  Source& in;
  std::size_t count() {
    std::uint64_t n = 0;
    in.bytes(&n, sizeof n);
    return std::size_t(n);
  }
  template <class T>
  void operator()(T& x) {
    in.bytes(&x, sizeof x);
  }
  void operator()(std::string& s) {
    s.resize(count());
    in.bytes(s.data(), s.size());
  }
  void operator()(Table& t) {
    std::uint64_t rows = 0, cols = 0;
    in.bytes(&rows, sizeof rows), in.bytes(&cols, sizeof cols);
    t.rows = std::size_t(rows), t.cols = std::size_t(cols);
    (*this)(t.data);
  }
  template <class T>
  void operator()(std::vector<T>& v) {
    v.resize(count());
    if constexpr (std::is_trivially_copyable_v<T>)
      in.bytes(v.data(), v.size() * sizeof(T));
    else
      for (T& x : v) (*this)(x);
  }
};

// The reader's CPU time limit: a damaged file can also send libhdf5 round a loop for ever (4 of
// 500 fuzzed files at 420e20c). The allowance is 10 MB/s of what the file holds, far below any
// real read: first of its size on the disk (enough to walk its metadata), then of what its
// datasets declare (a deflated file holds far more than its size; a valid file chainsim wrote
// is never refused for it). What a file may declare is bounded by the memory that reading it
// would take.
constexpr double kAllowedBytesPerSecond = 1e7;

rlim_t cpu_seconds_for(const std::string& path) {
  struct stat st {};
  const double bytes = ::stat(path.c_str(), &st) == 0 ? double(st.st_size) : 0;
  return rlim_t(2 + bytes / kAllowedBytesPerSecond);
}

// The bytes the datasets of `path` declare (their shapes times their element sizes), by hard
// links only; 0 for a file libhdf5 cannot open (the work reports that).
double declared_bytes(const std::string& path) {
  h5::QuietErrors quiet;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return 0;
  double total = 0;
  H5Lvisit(
      file, H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t group, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        if (info->type != H5L_TYPE_HARD) return 0;
        const hid_t obj = H5Oopen(group, name, H5P_DEFAULT);
        if (obj < 0) return 0;
        if (H5Iget_type(obj) == H5I_DATASET) {
          const hid_t space = H5Dget_space(obj), type = H5Dget_type(obj);
          const hssize_t points = space >= 0 ? H5Sget_simple_extent_npoints(space) : 0;
          const std::size_t size = type >= 0 ? H5Tget_size(type) : 0;
          if (points > 0) *static_cast<double*>(data) += double(points) * double(size);
          if (space >= 0) H5Sclose(space);
          if (type >= 0) H5Tclose(type);
        }
        H5Oclose(obj);
        return 0;
      },
      &total);
  H5Fclose(file);
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  const double memory = pages > 0 && page > 0 ? double(pages) * double(page) : 1e11;
  return std::min(total, memory);
}

// The child's side: only HDF5 and the pipe; it sends "+" and the value, or "-" and one error, and
// leaves by _exit, so no atexit handler or buffer of the parent's runs.
template <class Compute, class Emit>
[[noreturn]] void run_child(const std::string& path, int fd, rlim_t cpu, Compute& compute, Emit& emit) {
  // libhdf5 prints some findings on a damaged file straight to stderr: the parent's one line says it.
  const int null = ::open("/dev/null", O_WRONLY);
  if (null >= 0) ::dup2(null, STDERR_FILENO), ::close(null);
  // A caller's crash handler (a test framework's, say) is not for this child: a crash here is
  // the finding, reported by the parent.
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGXCPU}) std::signal(sig, SIG_DFL);
#ifdef __linux__
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a parent killed while this child reads takes it along
#endif
  const rlimit no_core{0, 0};
  ::setrlimit(RLIMIT_CORE, &no_core);
  rlimit limit{};
  ::getrlimit(RLIMIT_CPU, &limit);
  const rlim_t hard = limit.rlim_max;
  auto allow = [hard](rlim_t seconds) {
    const rlimit l{std::min(seconds, hard), std::min(seconds + 5, hard)};
    ::setrlimit(RLIMIT_CPU, &l);
  };
  limit.rlim_cur = std::min(cpu, hard);  // the walk of the metadata: by the size on the disk
  ::setrlimit(RLIMIT_CPU, &limit);
  allow(cpu + rlim_t(declared_bytes(path) / kAllowedBytesPerSecond));
  PipeOut out{fd};
  std::string error;
  try {
    const auto value = compute();
    out.bytes("+", 1);
    emit(out, value);
  } catch (const FileError& e) {
    error = e.what();
  } catch (const std::bad_alloc&) {
    error = path + ": out of memory while reading";
  } catch (...) {
    error = path + ": the reader failed";
  }
  if (!error.empty()) out.bytes("-", 1), out.bytes(error.data(), error.size());
  out.flush();
  ::close(fd);  // the parent goes on while this process is torn down
  ::_exit(out.ok ? 0 : 3);
}

// The reading child, from the parent: however the parent leaves, the child is reaped (and ended
// first if it is still reading).
struct Child {
  pid_t pid;
  int fd;
  bool reaped = false;
  int status = 0;
  int wait() {
    ::close(fd), fd = -1;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    reaped = true;
    return status;
  }
  ~Child() {
    if (reaped) return;
    ::kill(pid, SIGKILL);
    wait();
  }
};

// The parent's verdict on how the child ended (`tag`: the first byte it sent).
void check_ending(const std::string& path, int status, bool truncated, char tag, const std::string& error) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    throw FileError(path + (sig == SIGXCPU ? ": corrupt file (the HDF5 library was stuck reading it)"
                            : sig == SIGKILL ? ": the reader was killed (out of memory reading a corrupt file?)"
                                             : ": corrupt file (the HDF5 library crashed reading it)"));
  }
  if (truncated || !WIFEXITED(status) || WEXITSTATUS(status) != 0 || (tag != '+' && tag != '-'))
    throw FileError(path + ": the reader failed");
  if (tag == '-') throw FileError(error);
}

// `compute` runs in a forked child; `emit(PipeOut&, value)` sends its value, `absorb(PipeIn&, T&)`
// takes it in the parent. A FileError of `compute` is rethrown here with its message.
template <class T, class Compute, class Emit, class Absorb>
T isolated(const std::string& path, Compute&& compute, Emit&& emit, Absorb&& absorb) {
  // A FIFO or a device would block the reader (and so its parent) before libhdf5 saw a byte.
  const std::string refusal = read_refusal(path);
  if (!refusal.empty()) throw FileError(path + ": " + refusal);
  int fds[2];
  if (::pipe(fds) != 0) throw FileError(path + ": cannot create a pipe to the reader: " + std::strerror(errno));
#ifdef F_SETPIPE_SZ
  ::fcntl(fds[1], F_SETPIPE_SZ, 1 << 20);  // fewer round trips for a large file (Linux; best effort)
#endif
  const rlim_t cpu = cpu_seconds_for(path);
  std::fflush(nullptr);  // nothing buffered is written twice
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]), ::close(fds[1]);
    throw FileError(path + ": cannot start the reader: " + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    run_child(path, fds[1], cpu, compute, emit);
  }
  ::close(fds[1]);
  Child child{pid, fds[0]};
  PipeIn in{fds[0]};
  T value{};
  char tag = 0;
  bool truncated = false;
  std::string error;
  try {
    in.bytes(&tag, 1);
    if (tag == '+') absorb(in, value);
    if (tag == '-') error = in.rest();
  } catch (const Truncated&) {
    truncated = true;
  }
  check_ending(path, child.wait(), truncated, tag, error);
  return value;
}

}  // namespace

std::string read_isolated(const std::string& path, const std::function<std::string()>& work) {
  return isolated<std::string>(
      path, work, [](PipeOut& out, const std::string& s) { out.bytes(s.data(), s.size()); },
      [](PipeIn& in, std::string& s) { s = in.rest(); });
}

RunResults read_results(const std::string& path) {
  auto read = [&path] {
    h5::QuietErrors quiet;
    try {
      return read_file(path);
    } catch (const h5::Failure& e) {
      throw FileError(path + ": " + e.what());
    } catch (const std::bad_alloc&) {
      throw FileError(path + ": out of memory (corrupt dataset sizes?)");
    } catch (const std::length_error&) {
      throw FileError(path + ": dataset too large (corrupt dataset sizes?)");
    }
  };
  return isolated<RunResults>(
      path, read,
      [](PipeOut& out, const RunResults& r) {
        Packer<PipeOut> p{out};
        each_field(r, p);
      },
      [](PipeIn& in, RunResults& r) {
        Unpack<PipeIn> u{in};
        each_field(r, u);
      });
}

}  // namespace chainsim
