// The files one run keeps beside its output PATH, and the rules for touching them. chainsim
// creates, replaces or removes only these, PATH itself only when the run ends (or with
// --overwrite), and nothing else:
//
//   PATH.lock     taken (flock) before any work and held to the end: a second run on the same
//                 PATH refuses at start, naming the holder
//   PATH.partial  the last periodic checkpoint; it survives until PATH is whole on the disk
//   PATH.tmp      every file (checkpoint or final) is written here, flushed, then renamed into place
//
// So a kill -9, a full disk or a crash at any moment leaves PATH (if it was there), the last
// checkpoint, or both, never a half-written file under either name.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ensemble/results.hpp"

namespace chainsim {

// Refusals before any work (bad path, file in the way, another run holds the lock): one line,
// exit status 2.
struct OutputRefused : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// PATH.lock, held for a scope: an exclusive flock on a small file that names its holder (pid,
// host, start). A second holder is refused with one line naming the first. `chainsim analyze`,
// which replaces PATH, takes it too.
class FileLock {
 public:
  FileLock() = default;
  // `what` starts the refusal's line (default: the path), `advice` ends it.
  explicit FileLock(const std::string& path, const std::string& what = "",
                    const std::string& advice = "wait for it to end, or choose another -o");  // throws OutputRefused
  ~FileLock() { release(); }
  FileLock(FileLock&& o) noexcept : lock_(std::move(o.lock_)), fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&& o) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  void release();  // removes PATH.lock while still holding it: a run that opened it retries

 private:
  std::string lock_;
  int fd_ = -1;
};

// The simulated time a checkpoint has reached (its furthest member).
double checkpoint_time(const RunResults& r);

class RunFiles {
 public:
  // The files a run reads, (what, path): the scene file, chain.profile.file, initial.file.
  using Inputs = std::vector<std::pair<std::string, std::string>>;
  // Checks the whole output path and takes the lock: no NUL byte, PATH and its companions
  // regular files of one link or absent (never a symbolic link), the directory writable (created
  // if missing), none of them a file the run reads, PATH absent unless --overwrite or --resume,
  // and no checkpoint of an earlier run unless --resume (continue it) or --overwrite (discard
  // it). `lead` false (MPI ranks other than 0): names only, no checks, no lock.
  RunFiles(std::string path, const Inputs& inputs, bool overwrite, bool resume, bool lead = true);
  RunFiles(const RunFiles&) = delete;
  RunFiles& operator=(const RunFiles&) = delete;

  const std::string& path() const { return path_; }
  const std::string& partial() const { return partial_; }
  const std::string& staging() const { return staging_; }

  // --resume: the newest valid checkpoint of PATH (an interrupted run) and PATH.partial (the
  // last periodic one), by simulated time; `which` says in one line where it came from.
  RunResults newest_checkpoint(std::string& which) const;

  // A periodic checkpoint: PATH.tmp, flushed, renamed to PATH.partial. Throws FileError.
  void write_checkpoint(const RunResults& r) const;
  // The run's file: PATH.tmp, flushed, renamed to PATH; then PATH.partial, now redundant, is
  // removed. Throws FileError with PATH.partial untouched.
  void write_final(const RunResults& r) const;
  // After a final file written elsewhere (the collective MPI writer): PATH.partial is redundant.
  void final_written() const;

 private:
  std::string path_, partial_, staging_, lock_path_;
  FileLock lock_;
};

}  // namespace chainsim
