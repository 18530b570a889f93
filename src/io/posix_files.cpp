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

// Writes `bytes` to `path` (created or truncated) and flushes them to the disk. A full disk, a
// file-size limit or an I/O error is one Failure with the system's reason; `created` says
// whether the file exists by then (the caller removes it).
void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes, bool& created) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw h5::Failure(std::string("cannot create file: ") + std::strerror(errno));
  created = true;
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

void write_whole(const std::string& path, const std::vector<unsigned char>& bytes) {
  bool created = false;  // only a file this call created is removed on failure
  try {
    write_bytes(path, bytes, created);
  } catch (const h5::Failure& e) {
    if (created) std::remove(path.c_str());
    throw FileError(path + ": " + e.what());
  }
}

void move_into_place(const std::string& staging, const std::string& path) {
  if (std::rename(staging.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(staging.c_str());
    throw FileError(path + ": cannot rename " + staging + " to it: " + std::strerror(err));
  }
  sync_directory_of(path);
}

void sync_to_disk(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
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
