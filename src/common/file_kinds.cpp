// What a name is and whether it may be read (see file_kinds.hpp).
#include "common/file_kinds.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace chainsim {

NameKind name_kind(const std::string& path, struct stat* st) {
  struct stat s {};
  if (::lstat(path.c_str(), &s) != 0) return NameKind::Absent;
  if (st) *st = s;
  return S_ISLNK(s.st_mode)   ? NameKind::Link
         : S_ISREG(s.st_mode) ? NameKind::Regular
         : S_ISDIR(s.st_mode) ? NameKind::Directory
                              : NameKind::Other;
}

std::string kind_refusal(const struct stat& st) {
  if (S_ISDIR(st.st_mode)) return "is a directory";
  if (S_ISFIFO(st.st_mode)) return "is a FIFO, not a regular file";
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) return "is a device, not a regular file";
  if (S_ISSOCK(st.st_mode)) return "is a socket, not a regular file";
  if (!S_ISREG(st.st_mode)) return "is not a regular file";
  return "";
}

std::string read_refusal(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int err = errno;
    return err == ENOENT ? std::string("no such file") : std::string("cannot read: ") + std::strerror(err);
  }
  struct stat st {};
  const std::string refusal =
      ::fstat(fd, &st) != 0 ? std::string("cannot stat: ") + std::strerror(errno) : kind_refusal(st);
  ::close(fd);
  return refusal.empty() || refusal == "is a directory" ? refusal : refusal + ": chainsim reads only regular files";
}

}  // namespace chainsim
