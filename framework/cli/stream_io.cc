#include "stream_io.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <chrono>
#include <csignal>
#include <cstring>

#include <nlohmann/json.hpp>

#include "interact2ar/errors.h"

namespace interact2ar::cli {

std::vector<CommandLines::Line> CommandLines::feed(const char* data, size_t size, bool end_of_input) {
  std::vector<Line> lines;
  size_t at = 0;
  while (at < size) {
    const char* newline = static_cast<const char*>(std::memchr(data + at, '\n', size - at));
    const size_t end = newline ? static_cast<size_t>(newline - data) : size;
    const size_t piece = end - at;
    if (dropping_ > 0 || pending_.size() + piece > kMaxCommandBytes) {
      dropping_ += pending_.size() + piece;
      pending_.clear();
    } else {
      pending_.append(data + at, piece);
    }
    if (!newline) break;
    if (dropping_ > 0) lines.push_back({"", dropping_});
    else lines.push_back({std::move(pending_), 0});
    pending_.clear();
    dropping_ = 0;
    at = end + 1;
  }
  if (end_of_input) {
    if (dropping_ > 0) lines.push_back({"", dropping_});
    else if (!pending_.empty()) lines.push_back({std::move(pending_), 0});
    pending_.clear();
    dropping_ = 0;
  }
  return lines;
}

std::vector<CommandLines::Line> CommandLines::poll_lines() {
  std::vector<Line> lines;
  while (open_) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0 || !(p.revents & (POLLIN | POLLHUP))) break;
    char buffer[4096];
    const ssize_t n = ::read(fd_, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    open_ = n > 0;
    std::vector<Line> more = feed(buffer, n > 0 ? static_cast<size_t>(n) : 0, !open_);
    lines.insert(lines.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
  }
  return lines;
}

void truncate_schedule(std::vector<PromptSegment>& schedule, int64_t frames) {
  std::vector<PromptSegment> out;
  int64_t used = 0;
  for (const auto& s : schedule) {
    if (used >= frames) break;
    out.push_back({s.text, std::min(s.frames, frames - used)});
    used += out.back().frames;
  }
  schedule = std::move(out);
}

int64_t schedule_frames(const std::vector<PromptSegment>& schedule) {
  int64_t n = 0;
  for (const auto& s : schedule) n += s.frames;
  return n;
}

void apply_stream_command(const std::string& line, int64_t start, int64_t persons, std::vector<PromptSegment>& schedule,
                          std::vector<DisturbanceEvent>& events, bool& stop) {
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (!j.is_object()) throw ConfigError("a command is a JSON object, got: " + line.substr(0, 200));
  for (const auto& [key, value] : j.items()) {
    if (key != "prompt" && key != "disturbance" && key != "frames" && key != "stop") {
      throw ConfigError("unknown command key '" + key + "' (prompt, disturbance, frames, stop)");
    }
  }
  if (j.contains("frames")) {
    const nlohmann::json& f = j["frames"];
    if (!f.is_number_integer() || f.get<int64_t>() < start || f.get<int64_t>() > kMaxStreamFrames) {
      throw ConfigError("frames must be an integer from the frames already generated (" + std::to_string(start) + ") to " +
                        std::to_string(kMaxStreamFrames) + ", got " + f.dump());
    }
    const int64_t wanted = f.get<int64_t>();
    if (wanted < schedule_frames(schedule)) truncate_schedule(schedule, wanted);
    else if (!schedule.empty()) schedule.back().frames += wanted - schedule_frames(schedule);
  }
  if (j.contains("prompt")) {
    if (!j["prompt"].is_string() || j["prompt"].get<std::string>().empty()) throw ConfigError("prompt must be a non-empty string");
    const int64_t total = schedule_frames(schedule);
    truncate_schedule(schedule, start);
    if (total > start) schedule.push_back({j["prompt"].get<std::string>(), total - start});
  }
  if (j.contains("disturbance")) {
    nlohmann::json d = j["disturbance"];
    if (d.is_object()) d["frame"] = start;
    std::vector<DisturbanceEvent> parsed = read_disturbances(nlohmann::json::array({d}), "stdin/disturbance");
    if (parsed[0].person >= persons) {
      throw ConfigError("disturbance person " + std::to_string(parsed[0].person) + " is not one of the " + std::to_string(persons) + " people");
    }
    events.push_back(parsed[0]);
  }
  if (j.contains("stop") && j["stop"] == true) stop = true;
}

LineWriter::LineWriter(int fd, double timeout_seconds) : fd_(fd), timeout_seconds_(timeout_seconds) {
  // A reader that closes its end makes write() fail with EPIPE instead of killing the process.
  std::signal(SIGPIPE, SIG_IGN);
}

void LineWriter::write_line(const std::string& line) {
  const std::string bytes = line + "\n";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds_);
  size_t done = 0;
  while (done < bytes.size()) {
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    pollfd p{fd_, POLLOUT, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::max(0.0, left) * 1000));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      throw IoError("the reader of stdout has not read for " + std::to_string(static_cast<int>(timeout_seconds_)) +
                    " s (--stdout-timeout); stopping the stream", "stdout");
    }
    if (p.revents & (POLLERR | POLLHUP)) throw IoError("the reader of stdout has closed it; stopping the stream", "stdout");
    // One pipe buffer at a time: a write of at most PIPE_BUF bytes into a pipe that polled
    // writable does not block.
    const ssize_t n = ::write(fd_, bytes.data() + done, std::min<size_t>(bytes.size() - done, PIPE_BUF));
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      if (errno == EPIPE) throw IoError("the reader of stdout has closed it; stopping the stream", "stdout");
      throw IoError(std::string("cannot write: ") + std::strerror(errno), "stdout");
    }
    done += static_cast<size_t>(n);
  }
}

double RealTimeClock::window_ready(double elapsed, int64_t start_frame) {
  if (first_ < 0) {
    first_ = elapsed;
    return 0.0;
  }
  const double lead = first_ + static_cast<double>(start_frame) / fps_ - elapsed;
  smallest_ = std::min(smallest_, lead);
  return lead;
}

}  // namespace interact2ar::cli
