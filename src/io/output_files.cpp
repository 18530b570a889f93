// The files beside a run's output (lock, checkpoint, staging) and the rules for touching them (see output_files.hpp).
#include "io/output_files.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <numeric>
#include <utility>

#include "io/hdf5_file.hpp"
#include "io/posix_files.hpp"

namespace chainsim {
namespace {

namespace fs = std::filesystem;

// A path as the user can read it on one line: control bytes (NUL, newline) escaped.
std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += c < 0x20 || c == 0x7f ? fmt::format("\\x{:02x}", c) : std::string(1, char(c));
  return out;
}

[[noreturn]] void refuse(const std::string& path, const std::string& why) {
  throw OutputRefused(fmt::format("output.path = \"{}\": {}", printable(path), why));
}

using Kind = NameKind;

Kind kind_of(const std::string& path, struct stat* st = nullptr) { return name_kind(path, st); }

// The output's directory may be reached through links (a user's own layout): stat, not lstat.
bool is_directory(const std::string& dir) {
  struct stat st {};
  return ::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// An empty file, one that starts with HDF5's signature, or one whose first bytes are still zeros
// (a collective writer killed before the superblock): a staging file a killed chainsim left.
bool looks_like_ours(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  unsigned char head[8] = {};
  const ssize_t n = ::pread(fd, head, sizeof head, 0);
  ::close(fd);
  static const unsigned char hdf5[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  static const unsigned char zeros[8] = {};
  return n == 0 || (n == 8 && (std::memcmp(head, hdf5, 8) == 0 || std::memcmp(head, zeros, 8) == 0));
}

constexpr const char* kLockTag = "chainsim lock: ";

std::string lock_text() {
  char host[256] = "?";
  ::gethostname(host, sizeof host - 1);
  const std::time_t now = std::time(nullptr);
  char when[32] = "";
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  return fmt::format("{}pid {} on {}, since {}\n", kLockTag, ::getpid(), host, when);
}

std::string read_text(int fd) {
  std::string s(512, '\0');
  const ssize_t n = ::pread(fd, s.data(), s.size(), 0);
  s.resize(n > 0 ? std::size_t(n) : 0);
  return s;
}

// Takes PATH.lock: an exclusive flock on a file whose inode is still the one under the name
// (a run that finished may remove the name between our open and our flock).
int take_lock(const std::string& lock, const std::string& what, const std::string& advice) {
  auto refuse = [&](const std::string& why) { throw OutputRefused(what + ": " + why); };
  for (int attempt = 0; attempt < 100; ++attempt) {
    // Never through a link, never blocking on a FIFO: the lock file is chainsim's own.
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0666);
    if (fd < 0 && errno == ELOOP)
      refuse(fmt::format("{} is a symbolic link: chainsim never writes through one (remove it)", printable(lock)));
    if (fd < 0) refuse(fmt::format("cannot create the lock file {}: {}", printable(lock), std::strerror(errno)));
    struct stat opened {};
    if (::fstat(fd, &opened) != 0 || !S_ISREG(opened.st_mode) || opened.st_nlink > 1) {
      ::close(fd);
      refuse(fmt::format("{} is not a regular file of chainsim's (a FIFO, device or hard link): move it away",
                         printable(lock)));
    }
    const std::string held = read_text(fd);
    if (!held.empty() && held.rfind(kLockTag, 0) != 0) {
      ::close(fd);
      refuse(fmt::format("{} exists and is not a chainsim lock file: move it away", printable(lock)));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EWOULDBLOCK) {
        std::string holder = held.substr(held.rfind(kLockTag, 0) == 0 ? std::strlen(kLockTag) : 0);
        while (!holder.empty() && holder.back() == '\n') holder.pop_back();
        refuse(fmt::format("another chainsim run is writing it ({}): {}",
                           holder.empty() ? "starting" : printable(holder), advice));
      }
      // File systems without flock (some NFS mounts): go on unlocked rather than not at all.
      std::fprintf(stderr, "chainsim: warning: %s: cannot lock (%s); not protected against a second run\n",
                   printable(lock).c_str(), std::strerror(err));
      return -1;
    }
    struct stat mine {}, named {};
    if (::fstat(fd, &mine) == 0 && ::lstat(lock.c_str(), &named) == 0 && mine.st_ino == named.st_ino &&
        mine.st_dev == named.st_dev) {
      const std::string text = lock_text();
      if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, text.data(), text.size(), 0) != ssize_t(text.size())) {
        // The holder's name is a courtesy; the lock itself is what protects the output.
      }
      return fd;
    }
    ::close(fd);  // the name now belongs to a newer lock file: take that one
  }
  throw OutputRefused(what + ": " + fmt::format("cannot take the lock {}: it keeps being replaced", printable(lock)));
}

// Progress of a checkpoint: the steps its members have done (a mid-sample checkpoint counts).
double progress_of(const RunResults& r) {
  return std::accumulate(r.status_step.begin(), r.status_step.end(), 0.0,
                         [](double a, std::int64_t b) { return a + double(b); });
}


}  // namespace

RunFiles::RunFiles(std::string path, const Inputs& inputs, bool overwrite, bool resume, bool lead)
    : path_(std::move(path)), partial_(path_ + ".partial"), staging_(path_ + ".tmp"), lock_path_(path_ + ".lock") {
  if (!lead) return;
  if (path_.empty()) throw OutputRefused("output.path: empty; give -o PATH or [output] path");
  if (path_.find('\0') != std::string::npos) refuse(path_, "contains a NUL byte");
  if (path_.back() == '/') refuse(path_, "names a directory, not a file");

  const fs::path parent = fs::path(path_).parent_path();
  const std::string dir = parent.empty() ? "." : parent.string();
  if (!is_directory(dir) && kind_of(dir) == Kind::Absent) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec)
      refuse(path_,
             fmt::format("cannot write there: cannot create the directory {}: {}", printable(dir), ec.message()));
  }
  if (!is_directory(dir)) refuse(path_, fmt::format("{} is not a directory", printable(dir)));
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    refuse(path_, fmt::format("cannot write there: {}: {}", printable(dir), std::strerror(errno)));

  std::vector<std::pair<std::string, struct stat>> read;  // what the run reads, as the files they are
  for (const auto& [what, file] : inputs) {
    struct stat st {};
    if (!file.empty() && ::stat(file.c_str(), &st) == 0) read.emplace_back(what, st);
  }
  for (const std::string* name : {&path_, &partial_, &staging_, &lock_path_}) {
    struct stat st {};
    const Kind k = kind_of(*name, &st);
    if (k == Kind::Directory) refuse(path_, fmt::format("{} is a directory", printable(*name)));
    if (k == Kind::Link)
      refuse(path_, fmt::format("{} is a symbolic link: chainsim never writes through one, nor replaces it (remove it)",
                                printable(*name)));
    if (k == Kind::Regular && st.st_nlink > 1 && (name == &staging_ || name == &lock_path_))  // opened for writing
      refuse(path_, fmt::format("{} has other hard links: chainsim never writes through a link (remove it)",
                                printable(*name)));
    if (k == Kind::Other)
      refuse(path_,
             fmt::format("{} is not a regular file (a device, FIFO or socket): chainsim writes only regular files",
                         printable(*name)));
    for (const auto& [what, input] : read)
      if (k == Kind::Regular && st.st_dev == input.st_dev && st.st_ino == input.st_ino)
        refuse(path_, fmt::format("{} is {}; choose another output path", printable(*name),
                                  what == "scene" ? std::string("the scene file itself") : "the scene's " + what));
  }
  if (kind_of(path_) == Kind::Regular && !overwrite && !resume)
    refuse(path_, "file exists (pass --overwrite to replace it, or --resume to continue an interrupted run)");

  FileLock lock(path_, fmt::format("output.path = \"{}\"", printable(path_)));
  {
    struct stat st {};
    if (kind_of(partial_, &st) == Kind::Regular && st.st_size > 0 && !resume && !overwrite)
      refuse(path_, fmt::format("a checkpoint exists ({}): --resume to continue it, or --overwrite to discard it",
                                printable(partial_)));
    if (kind_of(staging_) == Kind::Regular && !looks_like_ours(staging_))
      refuse(path_, fmt::format("{} exists and is not a chainsim file: move it away", printable(staging_)));
  }
  lock_ = std::move(lock);
}

FileLock::FileLock(const std::string& path, const std::string& what, const std::string& advice)
    : lock_(path + ".lock"), fd_(take_lock(lock_, what.empty() ? printable(path) : what, advice)) {}

FileLock& FileLock::operator=(FileLock&& o) noexcept {
  if (this != &o) {
    release();
    lock_ = std::move(o.lock_);
    fd_ = std::exchange(o.fd_, -1);
  }
  return *this;
}

void FileLock::release() {
  if (fd_ < 0) return;
  // Only the lock file this holder opened, never what replaced it.
  struct stat mine {};
  struct stat named {};
  if (::fstat(fd_, &mine) == 0 && ::lstat(lock_.c_str(), &named) == 0 && mine.st_ino == named.st_ino &&
      mine.st_dev == named.st_dev)
    ::unlink(lock_.c_str());
  ::close(fd_);
  fd_ = -1;
}

double checkpoint_time(const RunResults& r) {
  double t = 0;
  for (double x : r.status_time) t = std::max(t, x);
  return t;
}

RunResults RunFiles::newest_checkpoint(std::string& which) const {
  struct Found {
    const std::string* name;
    RunResults r;
  };
  std::vector<Found> found;
  std::string unreadable;
  for (const std::string* name : {&path_, &partial_}) {
    struct stat st {};
    if (kind_of(*name, &st) != Kind::Regular || st.st_size == 0) continue;
    RunResults r;
    try {
      r = read_results(*name);
    } catch (const FileError& e) {
      if (unreadable.empty()) unreadable = e.what();
      continue;
    }
    if (r.complete && name == &path_)
      throw OutputRefused(fmt::format("--resume: {} is a finished run; nothing to resume", printable(*name)));
    if (!r.complete && r.checkpoint.present) found.push_back({name, std::move(r)});
  }
  if (found.empty()) {
    if (!unreadable.empty()) throw FileError("--resume: " + unreadable);
    throw OutputRefused(fmt::format("--resume: no checkpoint at {} or {}", printable(path_), printable(partial_)));
  }
  std::size_t best = 0;  // ties go to PATH, the first
  for (std::size_t k = 1; k < found.size(); ++k)
    if (progress_of(found[k].r) > progress_of(found[best].r)) best = k;
  which = fmt::format("resuming from {} (t = {:.6g})", printable(*found[best].name), checkpoint_time(found[best].r));
  if (found.size() > 1)
    which += fmt::format("; {} holds an older checkpoint (t = {:.6g})", printable(*found[1 - best].name),
                         checkpoint_time(found[1 - best].r));
  else if (!unreadable.empty())
    which += fmt::format("; skipped {}", unreadable);
  return std::move(found[best].r);
}

void RunFiles::write_checkpoint(const RunResults& r) const { write_results(r, partial_, staging_); }

void RunFiles::write_final(const RunResults& r) const {
  write_results(r, path_, staging_);
  final_written();
}

void RunFiles::final_written() const {
  if (kind_of(partial_) == Kind::Regular) std::remove(partial_.c_str());
}

}  // namespace chainsim
