// The thread and device settings Kokkos reads, checked before Kokkos starts (Kokkos aborts on a
// bad one, with a backtrace) and the thread count capped (Kokkos' OpenMP pool holds 512 threads:
// more corrupt memory; hundreds on a few cores spin for ever), for both executables.
#pragma once

#include <fmt/format.h>

#include <Kokkos_Core.hpp>
#ifdef KOKKOS_ENABLE_OPENMP
#include <omp.h>
#endif
#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace chainsim {

// ---- Threads and Kokkos' settings

// Kokkos' OpenMP pool has room for this many threads (OpenMPTraits::MAX_THREAD_COUNT, 3.4 to 4.6).
constexpr int kKokkosMaxThreads = 512;
constexpr int kThreadsPerHardwareThread = 4;  // beyond that, spinning barriers only slow a run

inline int hardware_threads() { return int(std::max(1u, std::thread::hardware_concurrency())); }

// The most threads chainsim starts on this machine.
inline int thread_cap() {
  return int(std::min<long>(long(kThreadsPerHardwareThread) * hardware_threads(), kKokkosMaxThreads));
}

inline std::string thread_cap_reason() {
  return fmt::format("{} per hardware thread, {} here{}", kThreadsPerHardwareThread, hardware_threads(),
                     kThreadsPerHardwareThread * hardware_threads() > kKokkosMaxThreads
                         ? fmt::format(", and Kokkos' OpenMP runs at most {}", kKokkosMaxThreads)
                         : "");
}

// `text` as a whole decimal number (an optional sign, digits, nothing else), saturated to the
// range of long; nullopt for anything else ("", "4x", " 4", "1e3").
inline std::optional<long> whole_number(std::string_view text) {
  std::size_t i = 0;
  const bool negative = !text.empty() && text[0] == '-';
  if (!text.empty() && (text[0] == '-' || text[0] == '+')) i = 1;
  if (i == text.size()) return std::nullopt;
  long v = 0;
  for (; i < text.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return std::nullopt;
    const int d = text[i] - '0';
    v = v > (LONG_MAX - d) / 10 ? LONG_MAX : v * 10 + d;
  }
  return negative ? -v : v;
}

inline std::string lowercase(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// What Kokkos is started with: argv[0] and the --kokkos-* flags, checked and in this Kokkos'
// spelling. The environment is checked (and a thread count capped) in place.
class KokkosStart {
 public:
  // `program` names the executable in the capping lines. Throws std::invalid_argument naming the
  // variable or flag and its value.
  KokkosStart(int argc, char** argv, std::string program) : program_(std::move(program)) {
    args_.push_back(argc > 0 ? argv[0] : program_);
    check_environment();
    for (int i = 1; i < argc; ++i)
      if (std::string_view(argv[i]).rfind("--kokkos-", 0) == 0) check_flag(argv[i]);
    settle_threads();
    for (auto& a : args_) pointers_.push_back(a.data());
    pointers_.push_back(nullptr);
    count_ = int(args_.size());
  }
  KokkosStart(const KokkosStart&) = delete;
  KokkosStart& operator=(const KokkosStart&) = delete;

  // For Kokkos::ScopeGuard(argc(), argv()).
  int& argc() { return count_; }
  char** argv() { return pointers_.data(); }
  // One line each, for stderr: the thread counts capped.
  const std::vector<std::string>& notes() const { return notes_; }

 private:
  std::string program_;
  std::vector<std::string> args_, notes_;
  std::vector<char*> pointers_;
  int count_ = 0;
  std::optional<long> flag_threads_;
  std::string flag_threads_text_;
  bool warnings_flag_ = false;  // --kokkos-disable-warnings given

  [[noreturn]] static void refuse(const std::string& what, const std::string& value, const std::string& why) {
    throw std::invalid_argument(fmt::format("{} = {:?}: {}", what, value, why));
  }
  [[noreturn]] static void refuse_flag(const std::string& flag, const std::string& why) {
    const std::size_t eq = flag.find('=');
    if (eq == std::string::npos) throw std::invalid_argument(fmt::format("{}: {}", flag, why));
    refuse(flag.substr(0, eq), flag.substr(eq + 1), why);
  }

  static bool is_bool(const std::string& v) {
    const std::string l = lowercase(v);
    return l == "yes" || l == "true" || l == "1" || l == "no" || l == "false" || l == "0";
  }
  static bool truthy(const std::string& v) {
    const std::string l = lowercase(v);
    return l == "yes" || l == "true" || l == "1";
  }
  static std::string trimmed(std::string s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t") + 1);
    return s;
  }
  // The first count of a checked OMP_NUM_THREADS list.
  static long first_count(const std::string& list) {
    return whole_number(trimmed(list.substr(0, list.find(',')))).value_or(1);
  }
  // A comma-separated list of whole numbers >= `least`, each at most `most` (spaces around each
  // allowed when `spaces`).
  static bool is_list(const std::string& v, long least, bool spaces, long most = INT_MAX) {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = v.find(',', start);
      std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (spaces) item = trimmed(item);
      const auto n = whole_number(item);
      if (!n || *n < least || *n > most) return false;
      if (comma == std::string::npos) return true;
      start = comma + 1;
    }
  }

  // Every variable Kokkos 3.4 to 4.6 reads, whichever this one reads: an environment that one
  // build accepts, the other does too.
  void check_environment() {
    auto env = [](const char* name) -> std::optional<std::string> {
      const char* v = std::getenv(name);
      return v ? std::optional<std::string>(v) : std::nullopt;
    };
    if (auto v = env("KOKKOS_NUM_THREADS"); v && !thread_count(*v))
      refuse("KOKKOS_NUM_THREADS", *v, "not a thread count (a whole number >= 1)");
    if (auto v = env("OMP_NUM_THREADS"); v && !is_list(*v, 1, true, LONG_MAX))  // huge: capped
      refuse("OMP_NUM_THREADS", *v, "not a thread count (whole numbers >= 1, comma-separated for nested levels)");
    for (const char* name : {"KOKKOS_DEVICE_ID", "KOKKOS_SKIP_DEVICE"})
      if (auto v = env(name); v) {
        const auto n = whole_number(*v);
        if (!n || *n < 0 || *n > INT_MAX) refuse(name, *v, "not a device id (a whole number >= 0)");
      }
    for (const char* name : {"KOKKOS_NUM_DEVICES", "KOKKOS_RAND_DEVICES", "KOKKOS_NUMA"})
      if (auto v = env(name); v) {
        const auto n = whole_number(*v);
        if (!n || *n < 1 || *n > INT_MAX) refuse(name, *v, "not a count (a whole number >= 1)");
      }
    if (env("KOKKOS_NUM_DEVICES") && env("KOKKOS_RAND_DEVICES"))
      throw std::invalid_argument("KOKKOS_NUM_DEVICES and KOKKOS_RAND_DEVICES are both set: set one of them");
    if (auto v = env("KOKKOS_VISIBLE_DEVICES"); v && !is_list(*v, 0, false))
      refuse("KOKKOS_VISIBLE_DEVICES", *v, "not a list of device ids (whole numbers >= 0, comma-separated)");
    for (const char* name : {"KOKKOS_DISABLE_WARNINGS", "KOKKOS_PRINT_CONFIGURATION", "KOKKOS_TUNE_INTERNALS"})
      if (auto v = env(name); v && !is_bool(*v)) refuse(name, *v, "not yes, no, true, false, 1 or 0");
    if (auto v = env("KOKKOS_MAP_DEVICE_ID_BY"); v && *v != "random" && *v != "mpi_rank")
      refuse("KOKKOS_MAP_DEVICE_ID_BY", *v, "not random or mpi_rank");
    const auto profile = env("KOKKOS_PROFILE_LIBRARY"), tools = env("KOKKOS_TOOLS_LIBS");
    if (profile && tools && *profile != *tools)
      throw std::invalid_argument(fmt::format(
          "KOKKOS_PROFILE_LIBRARY = {:?} and KOKKOS_TOOLS_LIBS = {:?} differ: set one of them", *profile, *tools));
  }

  // A thread count: a whole number >= 1 (a huge one saturates, and is capped later).
  static std::optional<long> thread_count(const std::string& v) {
    const auto n = whole_number(v);
    return n && *n >= 1 ? n : std::nullopt;
  }

  // One --kokkos-* flag: checked, and kept in this Kokkos' spelling (threads are passed once, by
  // settle_threads). Kokkos 4 dropped some of 3.x's flags: those are refused here, not ignored.
  void check_flag(const std::string& flag) {
    const std::size_t eq = flag.find('=');
    const std::string name = flag.substr(0, eq);
    const std::optional<std::string> value =
        eq == std::string::npos ? std::nullopt : std::optional<std::string>(flag.substr(eq + 1));
    auto needs_value = [&](const char* what) {
      if (!value) refuse_flag(flag, fmt::format("needs a value: {}=<{}>", name, what));
    };
    constexpr bool kokkos4 = KOKKOS_VERSION >= 40000, kokkos37 = KOKKOS_VERSION >= 30700;
    if (name == "--kokkos-num-threads" || name == "--kokkos-threads") {
      needs_value("threads");
      const auto n = thread_count(*value);
      if (!n) refuse_flag(flag, "not a thread count (a whole number >= 1)");
      flag_threads_ = n, flag_threads_text_ = flag;
    } else if (name == "--kokkos-device-id" || (!kokkos4 && name == "--kokkos-device")) {
      needs_value("id");
      const auto n = whole_number(*value);
      if (!n || *n < 0 || *n > INT_MAX) refuse_flag(flag, "not a device id (a whole number >= 0)");
      args_.push_back(flag);
    } else if (!kokkos4 && name == "--kokkos-numa") {
      needs_value("regions");
      const auto n = whole_number(*value);
      if (!n || *n < 1 || *n > INT_MAX) refuse_flag(flag, "not a count (a whole number >= 1)");
      args_.push_back(flag);
    } else if (!kokkos4 && (name == "--kokkos-num-devices" || name == "--kokkos-ndevices")) {
      needs_value("devices[,skip]");
      if (!is_list(*value, 0, false) || std::count(value->begin(), value->end(), ',') > 1)
        refuse_flag(flag, "not a device count, optionally with the device to skip (N or N,SKIP)");
      args_.push_back(flag);
    } else if (kokkos37 && name == "--kokkos-map-device-id-by") {
      needs_value("random|mpi_rank");
      if (*value != "random" && *value != "mpi_rank") refuse_flag(flag, "not random or mpi_rank");
      args_.push_back(flag);
    } else if (name == "--kokkos-disable-warnings" || name == "--kokkos-tune-internals" ||
               (kokkos37 && name == "--kokkos-print-configuration")) {
      if (value && !is_bool(*value)) refuse_flag(flag, "not yes, no, true, false, 1 or 0");
      warnings_flag_ = warnings_flag_ || name == "--kokkos-disable-warnings";
      // Kokkos before 3.7 takes the bare flag only (and reads any value as yes).
      if (kokkos37)
        args_.push_back(flag);
      else if (!value || truthy(*value))
        args_.push_back(name);
    } else if (name == "--kokkos-tools-libs" || name == "--kokkos-tools-library" || name == "--kokkos-tools-args") {
      needs_value("text");
      if (value->empty()) refuse_flag(flag, fmt::format("needs a value: {}=<text>", name));
      args_.push_back(!kokkos37 && name == "--kokkos-tools-libs" ? "--kokkos-tools-library=" + *value : flag);
    } else if ((name == "--kokkos-help" || name == "--kokkos-tools-help") && !value) {
      args_.push_back(flag);
    } else {
      refuse_flag(flag, fmt::format("not an option of Kokkos {}.{}.{} (see --kokkos-help)", KOKKOS_VERSION / 10000,
                                    KOKKOS_VERSION / 100 % 100, KOKKOS_VERSION % 100));
    }
  }

  std::string capped_line(const std::string& what, long asked, int cap) const {
    return fmt::format("{}: warning: {}: {} threads is more than this machine runs well ({}); running {}", program_,
                       what, asked == LONG_MAX ? std::string("that many") : std::to_string(asked), thread_cap_reason(),
                       cap);
  }

  // The thread count Kokkos starts with: the flag, else KOKKOS_NUM_THREADS, else OpenMP's own
  // (OMP_NUM_THREADS, else the hardware's), each capped at thread_cap() with a line saying so.
  void settle_threads() {
    const int cap = thread_cap();
    std::optional<long> threads = flag_threads_;
    std::string source = flag_threads_text_;
    const char* env = std::getenv("KOKKOS_NUM_THREADS");
    if (!threads && env) threads = thread_count(env), source = fmt::format("KOKKOS_NUM_THREADS = {}", env);
    if (threads && *threads > cap) notes_.push_back(capped_line(source, *threads, cap)), threads = cap;
    if (threads) {
      // The flag is what Kokkos 4 takes over the variable; Kokkos 3 refuses the two if they differ.
      if (env) ::setenv("KOKKOS_NUM_THREADS", std::to_string(*threads).c_str(), 1);
      args_.push_back((KOKKOS_VERSION >= 30700 ? "--kokkos-num-threads=" : "--kokkos-threads=") +
                      std::to_string(*threads));
    }
    // Kokkos' OpenMP start-up opens one parallel region of OpenMP's own count before it takes its
    // own: that count is capped too (and handed on to child processes capped).
    const char* omp = std::getenv("OMP_NUM_THREADS");
    const long omp_threads = omp ? first_count(omp) : hardware_threads();
    if (omp_threads > cap) {
      if (!threads)
        notes_.push_back(capped_line(
            omp ? fmt::format("OMP_NUM_THREADS = {}", omp) : fmt::format("{} hardware threads", omp_threads),
            omp_threads, cap));
      if (omp) ::setenv("OMP_NUM_THREADS", std::to_string(cap).c_str(), 1);
#ifdef KOKKOS_ENABLE_OPENMP
      omp_set_num_threads(cap);
#endif
    }
    // The line above says it: not Kokkos' warning of oversubscribed cores besides.
    if (!notes_.empty() && !std::getenv("KOKKOS_DISABLE_WARNINGS") && !warnings_flag_)
      args_.push_back("--kokkos-disable-warnings");
  }
};

}  // namespace chainsim
