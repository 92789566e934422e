// What `stream` reads from its client and writes to it, apart from the generation itself: the
// JSON command lines on stdin and the JSON lines on stdout. Kept out of stream_command.cc so the
// tests and the fuzz target (tests/fuzz/stream_commands_fuzz.cc) drive them without a model.
//
// Both sides are bounded, so a client cannot take the stream down: a command line longer than
// kMaxCommandBytes is dropped (and reported) instead of buffered, a requested length above
// kMaxStreamFrames is an error, and a client that stops reading stdout for longer than the
// writer's timeout, or closes it, ends the stream with an IoError instead of blocking it forever
// (window files already written under --out-dir stay).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "interact2ar/autoregressive.h"

namespace interact2ar::cli {

constexpr size_t kMaxCommandBytes = 1 << 20;
// Two hours at 30 fps: the whole motion is kept (motion.npz), about 2.5 KB per frame for two people.
constexpr int64_t kMaxStreamFrames = 216000;

// Complete lines available on a file descriptor now (no waiting); after the end of input there
// are none. A line longer than kMaxCommandBytes comes back with `dropped_bytes` > 0 and no text.
class CommandLines {
 public:
  struct Line {
    std::string text;
    size_t dropped_bytes = 0;
  };
  explicit CommandLines(int fd) : fd_(fd) {}
  std::vector<Line> poll_lines();
  // The same splitting on bytes already read (what poll_lines() does with each read).
  std::vector<Line> feed(const char* data, size_t size, bool end_of_input);

 private:
  int fd_;
  bool open_ = true;
  std::string pending_;
  size_t dropping_ = 0;  // bytes of an over-long line dropped so far (0: not dropping)
};

// The schedule cut to its first `frames` frames.
void truncate_schedule(std::vector<PromptSegment>& schedule, int64_t frames);
int64_t schedule_frames(const std::vector<PromptSegment>& schedule);

// Applies one command line before the window starting at `start`; ConfigError for a bad one:
//   {"prompt": "..."}  {"disturbance": {...}}  {"frames": N}  {"stop": true}
void apply_stream_command(const std::string& line, int64_t start, int64_t persons, std::vector<PromptSegment>& schedule,
                          std::vector<DisturbanceEvent>& events, bool& stop);

// Writes whole lines to a file descriptor, waiting at most `timeout_seconds` for the reader to
// make room; IoError when it does not, or when the reader has gone (SIGPIPE is ignored).
class LineWriter {
 public:
  LineWriter(int fd, double timeout_seconds);
  void write_line(const std::string& line);

 private:
  int fd_;
  double timeout_seconds_;
};

// Whether a stream keeps up with a player that starts when the first window is ready and then
// plays `fps` frames per second without pausing: each window has a lead, the time between its
// arrival and the moment that player reaches its first frame (negative: the player would have
// run dry that long before it came). The first window's lead is 0 by definition.
class RealTimeClock {
 public:
  explicit RealTimeClock(double fps) : fps_(fps) {}
  // A window whose first frame is `start_frame` became ready `elapsed` seconds after the stream
  // started; returns its lead.
  double window_ready(double elapsed, int64_t start_frame);
  double first_window_seconds() const { return first_ < 0 ? 0.0 : first_; }
  double smallest_lead() const { return smallest_; }
  bool kept_up() const { return smallest_ >= 0; }

 private:
  double fps_, first_ = -1, smallest_ = 0;
};

}  // namespace interact2ar::cli
