#include <gtest/gtest.h>

#include <algorithm>

#include "memory_plugin_test_util.h"

namespace interact2ar::testing {
namespace {

using nlohmann::json;

json mixed(int64_t ms, int64_t ml, int64_t stride) {
  return {{"type", "memory.mixed"}, {"short_frames", ms}, {"long_frames", ml}, {"stride", stride}};
}

// Equations 5 and 6 with the paper's counting: the short part {kn-m_s .. kn-1} plus the long part
// {kn - m_s - m_l + i*delta | i = 0 .. m_l/delta - 1}, in time order, frames before 0 dropped.
std::vector<int64_t> equations5and6(int64_t kn, int64_t ms, int64_t ml, int64_t delta) {
  std::vector<int64_t> out;
  for (int64_t i = 0; i < ml / delta; ++i) out.push_back(kn - ms - ml + i * delta);
  for (int64_t t = kn - ms; t < kn; ++t) out.push_back(t);
  std::sort(out.begin(), out.end());
  out.erase(std::remove_if(out.begin(), out.end(), [](int64_t t) { return t < 0; }), out.end());
  return out;
}

TEST(MixedMemory, PaperDefaultIsASixtyFrameContextFromTwentyFourFrames) {
  auto s = make_memory(MEMORY_MIXED_PLUGIN, {{"type", "memory.mixed"}});
  EXPECT_EQ(s->size(), 24);
  EXPECT_EQ(s->span(), 60);
  EXPECT_EQ(selected_frames(*s, 200),
            (std::vector<int64_t>{140, 145, 150, 155, 160, 165, 170, 175, 180, 185, 186, 187, 188, 189,
                                  190, 191, 192, 193, 194, 195, 196, 197, 198, 199}));
}

TEST(MixedMemory, TableThreeTotals) {
  const std::pair<int64_t, int64_t> expected[] = {{15, 18}, {45, 24}, {75, 30}, {105, 36}};
  for (const auto& [ml, M] : expected) {
    auto s = make_memory(MEMORY_MIXED_PLUGIN, mixed(15, ml, 5));
    EXPECT_EQ(s->size(), M) << "m_l=" << ml;
    EXPECT_EQ(s->span(), 15 + ml) << "m_l=" << ml;
  }
}

TEST(MixedMemory, MatchesTheEquationsForManyParametersAndHistories) {
  for (int64_t ms : {0, 1, 15, 30}) {
    for (int64_t delta : {1, 2, 5}) {
      for (int64_t ml : {delta, 4 * delta, 9 * delta}) {
        auto s = make_memory(MEMORY_MIXED_PLUGIN, mixed(ms, ml, delta));
        EXPECT_EQ(s->size(), ms + ml / delta);
        for (int64_t kn : {0, 1, 13, 30, 60, 97, 240}) {
          EXPECT_EQ(selected_frames(*s, kn), equations5and6(kn, ms, ml, delta))
              << "m_s=" << ms << " m_l=" << ml << " delta=" << delta << " kn=" << kn;
        }
      }
    }
  }
}

TEST(MixedMemory, LongPartLiesBeforeTheShortPartWithoutOverlap) {
  auto s = make_memory(MEMORY_MIXED_PLUGIN, mixed(15, 45, 5));
  const std::vector<int64_t> o = s->offsets();
  ASSERT_EQ(o.size(), 24u);
  EXPECT_TRUE(std::is_sorted(o.begin(), o.end()));
  EXPECT_EQ(std::adjacent_find(o.begin(), o.end()), o.end());
  EXPECT_EQ(o[8], -20);  // last long frame: kn - m_s - delta
  EXPECT_EQ(o[9], -15);  // first short frame
}

TEST(MixedMemory, ShortHistoryKeepsOnlyFramesThatExist) {
  auto s = make_memory(MEMORY_MIXED_PLUGIN, mixed(15, 45, 5));
  // kn = 20: long part 20-60+5i is >= 0 only for i = 8 (frame 0); short part is 5..19.
  std::vector<int64_t> expected = {0};
  for (int64_t t = 5; t < 20; ++t) expected.push_back(t);
  EXPECT_EQ(selected_frames(*s, 20), expected);
}

TEST(MixedMemory, InvalidOptionsAreRejectedWithThePointer) {
  const std::string lib = MEMORY_MIXED_PLUGIN;
  EXPECT_EQ(memory_config_error(lib, mixed(-1, 45, 5)), "/generation/memory/short_frames: must be >= 0, got -1");
  EXPECT_EQ(memory_config_error(lib, mixed(15, -45, 5)), "/generation/memory/long_frames: must be >= 1, got -45");
  EXPECT_EQ(memory_config_error(lib, mixed(15, 45, 0)), "/generation/memory/stride: must be >= 1, got 0");
  EXPECT_EQ(memory_config_error(lib, mixed(15, 45, 50)),
            "/generation/memory/stride: stride 50 is larger than long_frames 45: the long part would be empty");
  EXPECT_EQ(memory_config_error(lib, mixed(15, 45, 7)),
            "/generation/memory/stride: stride 7 does not divide long_frames 45 (the long part has m_l/delta frames)");
  EXPECT_NE(memory_config_error(lib, {{"type", "memory.mixed"}, {"strid", 5}}).find("did you mean 'stride'"),
            std::string::npos);
}

}  // namespace
}  // namespace interact2ar::testing
