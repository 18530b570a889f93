// What both executables (chainsim, chainsim-bench) need of their process before any work: standard
// streams whose loss costs only the messages (a closed pipe, a full disk, a closed descriptor),
// and the memory it may still take.
#pragma once

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

namespace chainsim {

// ---- Standard streams

// Points `fd` at /dev/null: a stream that cannot be written (a pipe whose reader left, a full disk,
// a hung-up terminal) then takes later messages, from any writer, without failing again.
inline void drop_stream(int fd) {
  const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
  if (null < 0) return;
  ::dup2(null, fd);  // dup2 clears FD_CLOEXEC on fd
  ::close(null);
}

// First thing in main: 0, 1 and 2 are open (else the first file chainsim opens gets one of those
// numbers, and the messages land in it), and SIGPIPE does not kill: a write to a closed pipe fails
// instead, and costs that message only.
inline void guard_standard_streams() {
  for (int fd = 0; fd <= 2; ++fd)
    if (::fcntl(fd, F_GETFD) < 0 && errno == EBADF) {
      const int null = ::open("/dev/null", fd == 0 ? O_RDONLY : O_WRONLY);  // the lowest free number: fd
      if (null >= 0 && null != fd) ::dup2(null, fd), ::close(null);
    }
  std::signal(SIGPIPE, SIG_IGN);
}

// Before a child (a plot script) inherits stdout and stderr: one whose reader has left goes to
// /dev/null, so that the child does not fail on it.
inline void drop_broken_streams() {
  std::cout.flush();
  std::fflush(stdout);
  for (int fd : {STDOUT_FILENO, STDERR_FILENO}) {
    pollfd p{fd, 0, 0};  // POLLERR and POLLHUP are reported whatever `events` asks
    if (::poll(&p, 1, 0) == 1 && (p.revents & (POLLERR | POLLHUP | POLLNVAL))) drop_stream(fd);
  }
  std::cout.clear();
}

// Writes `text`, or drops it where the stream cannot take it. Never throws (fmt::print throws
// std::system_error there, which would end a run over a lost message).
inline void write_or_drop(std::FILE* stream, std::string_view text) {
  if (std::fwrite(text.data(), 1, text.size(), stream) == text.size()) return;
  std::clearerr(stream);
  drop_stream(::fileno(stream));
}

template <class... T>
void print_or_drop(std::FILE* stream, fmt::format_string<T...> format, T&&... args) {
  write_or_drop(stream, fmt::format(format, std::forward<T>(args)...));
}

// The machine's available memory, or less where this process's address space is limited
// (ulimit -v, a batch system's limit): what it may still map. -1 when unknown.
inline long available_memory_bytes() {
  auto field = [](const char* file, const std::string& name) {
    std::ifstream in(file);
    std::string key;
    long kb = -1;
    while (in >> key) {
      if (key == name) return (in >> kb) ? kb * 1024 : -1L;
      in.ignore(1 << 16, '\n');
    }
    return -1L;
  };
  long have = field("/proc/meminfo", "MemAvailable:");
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    const long mapped = field("/proc/self/status", "VmSize:");
    const long left = long(limit.rlim_cur) - std::max(mapped, 0L);
    have = have < 0 ? left : std::min(have, left);
  }
  return have;
}

}  // namespace chainsim
