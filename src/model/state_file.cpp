#include "model/state_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string_view>

#include "common/file_kinds.hpp"  // read_refusal

namespace chainsim {

namespace {

constexpr std::size_t kMaxStateBytes = std::size_t(256) << 20;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// The fields of a line: split at commas where it has one (CSV), else at runs of blanks.
std::vector<std::string_view> fields_of(std::string_view line) {
  std::vector<std::string_view> out;
  if (line.find(',') != std::string_view::npos) {
    for (std::size_t b = 0;;) {
      const std::size_t e = line.find(',', b);
      out.push_back(trim(line.substr(b, e == std::string_view::npos ? e : e - b)));
      if (e == std::string_view::npos) break;
      b = e + 1;
    }
    return out;
  }
  for (std::size_t i = 0; i < line.size();) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

// A decimal number, the whole field (locale-independent); false where it is none.
bool number_of(std::string_view f, double& x) {
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  if (f.empty()) return false;
  const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), x);
  return ec == std::errc() && end == f.data() + f.size();
}

std::string quoted(std::string_view f) {
  std::string out = "\"";
  for (char c : f.substr(0, 40)) out += static_cast<unsigned char>(c) < 0x20 ? '?' : c;
  return out + (f.size() > 40 ? "...\"" : "\"");
}

}  // namespace

StateColumns parse_state_columns(const std::string& text, const std::string& name) {
  StateColumns s;
  std::size_t width = 0, line_no = 0, rows = 0;
  for (std::size_t b = 0; b <= text.size();) {
    std::size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    const std::string_view line = trim(std::string_view(text).substr(b, e - b));
    b = e + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    const std::vector<std::string_view> f = fields_of(line);
    std::vector<double> x(f.size());
    std::size_t bad = f.size();
    for (std::size_t k = 0; k < f.size() && bad == f.size(); ++k)
      if (!number_of(f[k], x[k])) bad = k;
    if (bad < f.size() && rows == 0 && !s.header) {  // the first row names its columns
      s.header = true;
      continue;
    }
    auto refuse = [&](std::size_t column, const std::string& why) {
      throw StateFileError(fmt::format("{}: line {}, column {}: {}", name, line_no, column, why));
    };
    if (bad < f.size()) refuse(bad + 1, f[bad].empty() ? "an empty field" : quoted(f[bad]) + " is not a number");
    if (f.size() != 2 && f.size() != 3)
      refuse(f.size() < 2 ? f.size() + 1 : 4,
             fmt::format("{} fields: a row is position, velocity and optionally acceleration", f.size()));
    if (width == 0) width = f.size();
    if (f.size() != width)
      refuse(std::min(width, f.size()) + 1,
             fmt::format("{} fields where the rows above have {}: every row has the same columns", f.size(), width));
    for (std::size_t k = 0; k < f.size(); ++k)
      if (!std::isfinite(x[k])) refuse(k + 1, quoted(f[k]) + " is not a finite number");
    s.position.push_back(x[0]);
    s.velocity.push_back(x[1]);
    if (width == 3) s.acceleration.push_back(x[2]);
    ++rows;
    if (e == text.size()) break;
  }
  if (rows == 0) throw StateFileError(fmt::format("{}: no rows (position, velocity per grain)", name));
  return s;
}

std::string read_text_file(const std::string& path, std::size_t max_bytes) {
  if (const std::string why = read_refusal(path); !why.empty()) throw StateFileError(path + ": " + why);
  // Checked again on the file opened here: the name may have changed in between.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw StateFileError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw StateFileError(path + ": not a regular file: chainsim reads only regular files");
  }
  std::string text;
  char chunk[1 << 14];
  ssize_t n = 0;
  while ((n = ::read(fd, chunk, sizeof chunk)) > 0 || (n < 0 && errno == EINTR)) {
    if (n > 0) text.append(chunk, std::size_t(n));
    if (text.size() > max_bytes) {
      ::close(fd);
      throw StateFileError(fmt::format("{}: more than {} bytes", path, max_bytes));
    }
  }
  const int err = errno;
  ::close(fd);
  if (n < 0) throw StateFileError(fmt::format("{}: cannot read: {}", path, std::strerror(err)));
  return text;
}

StateColumns read_state_columns(const std::string& path) {
  return parse_state_columns(read_text_file(path, kMaxStateBytes), path);
}

}  // namespace chainsim
