#include "interact2ar/logging.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <cstdlib>

#include "console.h"
#include "interact2ar/errors.h"

namespace interact2ar {

namespace detail {
std::mutex& console_mutex() {
  static std::mutex m;
  return m;
}
std::string& active_progress_line() {
  static std::string line;
  return line;
}
bool stderr_is_terminal() {
  static const bool tty = [] {
    const char* term = std::getenv("TERM");
    return isatty(fileno(stderr)) == 1 && !(term != nullptr && std::string(term) == "dumb");
  }();
  return tty;
}
}  // namespace detail

namespace {
LogLevel initial_level() {
  const char* env = std::getenv("INTERACT2AR_LOG_LEVEL");
  if (env == nullptr) return LogLevel::kInfo;
  try {
    return parse_log_level(env);
  } catch (const Error&) {
    return LogLevel::kInfo;
  }
}
std::atomic<int>& level_storage() {
  static std::atomic<int> level{static_cast<int>(initial_level())};
  return level;
}
}  // namespace

LogLevel parse_log_level(const std::string& name) {
  for (LogLevel l : {LogLevel::kTrace, LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarn,
                     LogLevel::kError, LogLevel::kOff}) {
    if (name == to_string(l)) return l;
  }
  throw UsageError("unknown log level '" + name + "' (use trace, debug, info, warn, error or off)");
}

const char* to_string(LogLevel level) {
  switch (level) {
    case LogLevel::kTrace: return "trace";
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarn: return "warn";
    case LogLevel::kError: return "error";
    case LogLevel::kOff: return "off";
  }
  return "?";
}

void set_log_level(LogLevel level) { level_storage() = static_cast<int>(level); }
LogLevel log_level() { return static_cast<LogLevel>(level_storage().load()); }
bool log_enabled(LogLevel level) {
  return level != LogLevel::kOff && static_cast<int>(level) >= level_storage().load();
}

void log_message(LogLevel level, const std::string& message) {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  std::tm tm{};
  localtime_r(&t, &tm);
  const int ms = static_cast<int>(duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000);
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "%02d:%02d:%02d.%03d", tm.tm_hour, tm.tm_min, tm.tm_sec, ms);

  std::lock_guard<std::mutex> lock(detail::console_mutex());
  const std::string& bar = detail::active_progress_line();
  if (!bar.empty()) std::fputs("\r\033[K", stderr);
  std::fprintf(stderr, "[%s %s] %s\n", stamp, to_string(level), message.c_str());
  if (!bar.empty()) std::fputs(bar.c_str(), stderr);
  std::fflush(stderr);
}

}  // namespace interact2ar
