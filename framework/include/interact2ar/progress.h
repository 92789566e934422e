// Progress reporting for long loops: count, rate, ETA and optional named fields (loss, ...).
//
// On a terminal the bar redraws in place at most ten times a second. When stderr is not a
// terminal (CI logs, `2> file`) it prints a plain log line every `log_interval_seconds` and one
// at the end instead, so logs stay readable. The environment variable
// INTERACT2AR_PROGRESS=plain forces log lines, INTERACT2AR_PROGRESS=off silences the reporter.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

struct INTERACT2AR_API ProgressOptions {
  double log_interval_seconds = 30.0;  // plain mode: seconds between log lines
  std::string unit = "it";             // "it", "seq", "step", ...
};

// advance, set_field, finish and done may be called from any thread (a parallel loop's workers
// advancing one bar); the bar orders them with a mutex of its own.
class INTERACT2AR_API ProgressBar {
 public:
  // `total` <= 0 means unknown (no ETA, no percentage).
  ProgressBar(std::string label, int64_t total, ProgressOptions options = {});
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void advance(int64_t n = 1);
  void set_field(const std::string& name, double value);
  // Prints the final line; later calls do nothing. Called by the destructor if needed.
  void finish();

  int64_t done() const;

  // The text of one progress line, e.g.
  // "train 120/1000 12% 35.2 step/s ETA 0:00:25 loss=0.123". Exposed for tests.
  static std::string format(const std::string& label, int64_t done, int64_t total,
                            double elapsed_seconds, const std::map<std::string, double>& fields,
                            const std::string& unit);
  // "1:02:03" or "2:03".
  static std::string format_duration(double seconds);

 private:
  void draw(bool final);  // with mutex_ held

  mutable std::mutex mutex_;
  enum class Mode { kTerminal, kPlain, kOff };
  std::string label_;
  int64_t total_;
  ProgressOptions options_;
  Mode mode_;
  int64_t done_ = 0;
  bool finished_ = false;
  std::map<std::string, double> fields_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace interact2ar
