// stream's client side: command lines from stdin (bounded), commands on the schedule, and
// stdout lines to a reader that falls behind or goes away.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>

#include "interact2ar/errors.h"
#include "stream_io.h"

namespace interact2ar::cli {
namespace {

TEST(StreamInput, LinesSplitAcrossReadsAndAnOverLongLineIsDroppedNotBuffered) {
  CommandLines in(-1);
  EXPECT_TRUE(in.feed("{\"stop\"", 7, false).empty());
  const auto first = in.feed(": true}\n{\"fra", 13, false);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].text, "{\"stop\": true}");
  // The rest of that line, then 3 MiB without a newline in 1 MiB reads, then a good line.
  EXPECT_EQ(in.feed("mes\": 90}\n", 10, false).at(0).text, "{\"frames\": 90}");
  const std::string chunk(kMaxCommandBytes, 'x');
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(in.feed(chunk.data(), chunk.size(), false).empty());
  const auto after = in.feed("x\n{\"prompt\": \"hug\"}\n", 20, false);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].dropped_bytes, 3 * kMaxCommandBytes + 1);
  EXPECT_TRUE(after[0].text.empty());
  EXPECT_EQ(after[1].text, "{\"prompt\": \"hug\"}");
  EXPECT_EQ(in.feed("{\"stop\": true}", 14, true).at(0).text, "{\"stop\": true}");  // the last line needs no newline
}

TEST(StreamInput, LengthsAreBoundedAndNeverCutWhatExists) {
  std::vector<PromptSegment> schedule = {{"two people shake hands", 120}};
  std::vector<DisturbanceEvent> events;
  bool stop = false;
  EXPECT_THROW(apply_stream_command("{\"frames\": " + std::to_string(kMaxStreamFrames + 1) + "}", 0, 2, schedule, events, stop), ConfigError);
  EXPECT_THROW(apply_stream_command("{\"frames\": 30}", 60, 2, schedule, events, stop), ConfigError);
  EXPECT_THROW(apply_stream_command("{\"frames\": 1e9}", 0, 2, schedule, events, stop), ConfigError);
  EXPECT_EQ(schedule_frames(schedule), 120);
  apply_stream_command("{\"frames\": " + std::to_string(kMaxStreamFrames) + "}", 0, 2, schedule, events, stop);
  EXPECT_EQ(schedule_frames(schedule), kMaxStreamFrames);
  apply_stream_command("{\"prompt\": \"two people hug\"}", 60, 2, schedule, events, stop);
  ASSERT_EQ(schedule.size(), 2u);
  EXPECT_EQ(schedule[0].frames, 60);
  EXPECT_EQ(schedule[1].text, "two people hug");
  EXPECT_THROW(apply_stream_command("{\"disturbance\": {\"person\": 2, \"dx\": 1}}", 60, 2, schedule, events, stop), ConfigError);
  EXPECT_THROW(apply_stream_command("[1, 2]", 60, 2, schedule, events, stop), ConfigError);
}

TEST(StreamOutput, AReaderThatStopsReadingOrClosesEndsTheStreamWithAnError) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  {
    LineWriter out(fds[1], 0.3);
    const std::string line(10000, 'j');
    const auto start = std::chrono::steady_clock::now();
    bool refused = false;
    for (int i = 0; i < 100 && !refused; ++i) {  // a pipe holds 64 KiB: nobody reads
      try {
        out.write_line(line);
      } catch (const IoError& e) {
        refused = true;
        EXPECT_NE(std::string(e.what()).find("has not read for"), std::string::npos) << e.what();
      }
    }
    EXPECT_TRUE(refused);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  }
  ::close(fds[0]);  // the reader goes away: EPIPE, not SIGPIPE
  LineWriter out(fds[1], 0.3);
  try {
    out.write_line("{}");
    ADD_FAILURE() << "a write to a closed pipe succeeded";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("closed"), std::string::npos) << e.what();
  }
  ::close(fds[1]);
}

// The lead is the player's deadline for a window's first frame (the first window's arrival plus
// start / fps) minus the window's arrival; the inputs below are chosen so it is exact in binary.
TEST(StreamOutput, TheRealTimeClockSaysHowFarEachWindowLeadsAPlayer) {
  RealTimeClock clock(30.0);
  EXPECT_EQ(clock.window_ready(2.0, 0), 0.0);
  EXPECT_DOUBLE_EQ(clock.window_ready(2.5, 30), 0.5);
  EXPECT_TRUE(clock.kept_up());
  EXPECT_DOUBLE_EQ(clock.window_ready(4.25, 60), -0.25);
  EXPECT_FALSE(clock.kept_up());
  EXPECT_DOUBLE_EQ(clock.smallest_lead(), -0.25);
  EXPECT_DOUBLE_EQ(clock.first_window_seconds(), 2.0);
}

}  // namespace
}  // namespace interact2ar::cli
