// Levelled logging to stderr.
//
// One process-wide logger; the CLI sets its level from --log-level (or the environment variable
// INTERACT2AR_LOG_LEVEL). Lines look like "[17:42:01.123 info] message". Thread-safe: lines from
// TBB tasks never interleave. Progress bars (progress.h) cooperate with it so a log line
// printed while a bar is on screen does not garble the bar.
#pragma once

#include <sstream>
#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

enum class LogLevel { kTrace = 0, kDebug, kInfo, kWarn, kError, kOff };

INTERACT2AR_API LogLevel parse_log_level(const std::string& name);  // throws UsageError
INTERACT2AR_API const char* to_string(LogLevel level);

INTERACT2AR_API void set_log_level(LogLevel level);
INTERACT2AR_API LogLevel log_level();
INTERACT2AR_API bool log_enabled(LogLevel level);
INTERACT2AR_API void log_message(LogLevel level, const std::string& message);

namespace detail {
template <class... Args>
std::string concat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}
}  // namespace detail

template <class... Args>
void log_trace(const Args&... a) { if (log_enabled(LogLevel::kTrace)) log_message(LogLevel::kTrace, detail::concat(a...)); }
template <class... Args>
void log_debug(const Args&... a) { if (log_enabled(LogLevel::kDebug)) log_message(LogLevel::kDebug, detail::concat(a...)); }
template <class... Args>
void log_info(const Args&... a) { if (log_enabled(LogLevel::kInfo)) log_message(LogLevel::kInfo, detail::concat(a...)); }
template <class... Args>
void log_warn(const Args&... a) { if (log_enabled(LogLevel::kWarn)) log_message(LogLevel::kWarn, detail::concat(a...)); }
template <class... Args>
void log_error(const Args&... a) { if (log_enabled(LogLevel::kError)) log_message(LogLevel::kError, detail::concat(a...)); }

}  // namespace interact2ar
