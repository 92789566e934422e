#include "interact2ar/progress.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "console.h"
#include "interact2ar/logging.h"

namespace interact2ar {

namespace {
std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
std::string field_value(double v) {
  const double a = std::fabs(v);
  char buf[64];
  if (a != 0.0 && (a < 1e-3 || a >= 1e5)) std::snprintf(buf, sizeof buf, "%.3e", v);
  else std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}
}  // namespace

std::string ProgressBar::format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

std::string ProgressBar::format(const std::string& label, int64_t done, int64_t total,
                                double elapsed, const std::map<std::string, double>& fields,
                                const std::string& unit) {
  std::ostringstream out;
  out << label << " " << done;
  if (total > 0) out << "/" << total << " " << (100 * done / total) << "%";
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  out << " " << (rate >= 100 ? fixed(rate, 0) : fixed(rate, rate >= 10 ? 1 : 2)) << " " << unit << "/s";
  if (total > 0) {
    if (done >= total) out << " elapsed " << format_duration(elapsed);
    else if (rate > 0) out << " ETA " << format_duration(static_cast<double>(total - done) / rate);
    else out << " ETA ?";
  } else {
    out << " elapsed " << format_duration(elapsed);
  }
  for (const auto& [name, value] : fields) out << " " << name << "=" << field_value(value);
  return out.str();
}

ProgressBar::ProgressBar(std::string label, int64_t total, ProgressOptions options)
    : label_(std::move(label)), total_(total), options_(std::move(options)) {
  const char* env = std::getenv("INTERACT2AR_PROGRESS");
  const std::string forced = env ? env : "";
  if (forced == "off") mode_ = Mode::kOff;
  else if (forced == "plain" || !detail::stderr_is_terminal()) mode_ = Mode::kPlain;
  else mode_ = Mode::kTerminal;
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::advance(int64_t n) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += n;
  draw(false);
}

void ProgressBar::set_field(const std::string& name, double value) {
  std::lock_guard<std::mutex> lock(mutex_);
  fields_[name] = value;
}

int64_t ProgressBar::done() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return done_;
}

void ProgressBar::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void ProgressBar::draw(bool final) {
  if (mode_ == Mode::kOff) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  if (!final) {
    const double interval = mode_ == Mode::kTerminal ? 0.1 : options_.log_interval_seconds;
    if (since_draw < interval) return;
  }
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const std::string line = format(label_, done_, total_, elapsed, fields_, options_.unit);
  if (mode_ == Mode::kPlain) {
    log_info(line);
    return;
  }
  std::lock_guard<std::mutex> lock(detail::console_mutex());
  std::fprintf(stderr, "\r\033[K%s", line.c_str());
  if (final) {
    std::fputc('\n', stderr);
    detail::active_progress_line().clear();
  } else {
    detail::active_progress_line() = line;
  }
  std::fflush(stderr);
}

}  // namespace interact2ar
