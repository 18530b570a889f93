// Writing, flushing and renaming files by POSIX calls (see posix_files.hpp).
#include "io/posix_files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"

namespace chainsim {
namespace {

bool cannot_sync(int err) { return err == EINVAL || err == EROFS || err == ENOTSUP; }

std::string write_refusal(const struct stat& st) {
  const std::string kind = kind_refusal(st);
  if (!kind.empty()) return kind + ": chainsim writes only regular files";
  if (st.st_nlink > 1) return "has other hard links: chainsim never writes through a link (remove it)";
  return "";
}

// Opens `path` for writing without following a link or blocking on a FIFO, and checks that it is
// a regular file of one link before anything is written (O_TRUNC would have truncated a hard
// link's other name, or a FIFO's reader would have been waited for).
int open_for_writing(const std::string& path, int extra_flags) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | extra_flags, 0666);
  if (fd < 0) {
    const int err = errno;
    if (err == ELOOP) throw h5::Failure("is a symbolic link: chainsim never writes through one (remove it)");
    if (err == ENXIO) throw h5::Failure("is a FIFO, not a regular file: chainsim writes only regular files");
    if (err == EEXIST) throw h5::Failure("appeared while chainsim was creating it");
    throw h5::Failure(std::string("cannot create file: ") + std::strerror(err));
  }
  struct stat st {};
  const std::string refusal =
      ::fstat(fd, &st) != 0 ? std::string("cannot stat: ") + std::strerror(errno) : write_refusal(st);
  if (!refusal.empty()) {
    ::close(fd);
    throw h5::Failure(refusal);
  }
  ::fcntl(fd, F_SETFL, 0);  // a regular file: blocking writes, as ever
  return fd;
}

// Writes `bytes` to `path` (created or truncated) and flushes them to the disk. A full disk, a
// file-size limit or an I/O error is one Failure with the system's reason; `created` says
// whether the file is this call's by then (the caller removes it).
void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes, bool& created) {
  const int fd = open_for_writing(path, 0);
  created = true;
  if (::ftruncate(fd, 0) != 0) {
    const int err = errno;
    ::close(fd);
    throw h5::Failure(std::string("cannot truncate: ") + std::strerror(err));
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      throw h5::Failure(std::string("cannot write: ") + std::strerror(err));
    }
    done += std::size_t(n);
  }
  const int synced = ::fsync(fd), err = errno;
  if (synced != 0 && !cannot_sync(err)) {  // those cannot sync: fine
    ::close(fd);
    throw h5::Failure(std::string("cannot write (fsync): ") + std::strerror(err));
  }
  if (::close(fd) != 0) throw h5::Failure(std::string("cannot write (close): ") + std::strerror(errno));
}

}  // namespace

std::string replace_refusal(const std::string& path) {
  struct stat st {};
  switch (name_kind(path, &st)) {
    case NameKind::Absent:
      return "";
    case NameKind::Link:
      return "is a symbolic link: chainsim never writes through one, nor replaces it (remove it)";
    default: {  // a rename replaces a hard-linked name only: the other names keep the old file
      const std::string kind = kind_refusal(st);
      return kind.empty() ? kind : kind + ": chainsim writes only regular files";
    }
  }
}

void write_whole(const std::string& path, const std::vector<unsigned char>& bytes) {
  bool created = false;  // only a file this call created (or truncated) is removed on failure
  try {
    write_bytes(path, bytes, created);
  } catch (const h5::Failure& e) {
    if (created) std::remove(path.c_str());
    throw FileError(path + ": " + e.what());
  }
}

void create_fresh(const std::string& path) {
  try {
    if (name_kind(path) == NameKind::Regular) ::unlink(path.c_str());  // a stale file of ours, whole or not
    ::close(open_for_writing(path, O_EXCL));
  } catch (const h5::Failure& e) {
    throw FileError(path + ": " + e.what());
  }
}

void move_into_place(const std::string& staging, const std::string& path) {
  const std::string refusal = replace_refusal(path);
  if (!refusal.empty()) {
    std::remove(staging.c_str());
    throw FileError(path + ": " + refusal);
  }
  if (std::rename(staging.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(staging.c_str());
    throw FileError(path + ": cannot rename " + staging + " to it: " + std::strerror(err));
  }
  sync_directory_of(path);
}

void sync_to_disk(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return;
  const int status = ::fsync(fd), err = errno;
  ::close(fd);
  if (status != 0 && !cannot_sync(err)) throw h5::Failure(std::string("cannot flush to disk: ") + std::strerror(err));
}

void sync_directory_of(const std::string& path) {
  const std::string::size_type slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);  // best effort: the file itself is already whole on the disk
  ::close(fd);
}

}  // namespace chainsim
