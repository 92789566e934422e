#include <gtest/gtest.h>

#include "memory_plugin_test_util.h"

namespace interact2ar::testing {
namespace {

// Equation 3: M_k = { kn - m_s, ..., kn - 1 }, written out independently of the plugin.
std::vector<int64_t> equation3(int64_t kn, int64_t ms) {
  std::vector<int64_t> out;
  for (int64_t t = kn - ms; t <= kn - 1; ++t) if (t >= 0) out.push_back(t);
  return out;
}

TEST(RegularMemory, MatchesEquation3ForTableThreeSizes) {
  for (int64_t ms : {15, 30, 60, 90, 120}) {
    auto s = make_memory(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}, {"short_frames", ms}});
    EXPECT_EQ(s->size(), ms);
    EXPECT_EQ(s->span(), ms);
    for (int64_t kn : {0, 10, 30, 120, 200, 300}) {
      EXPECT_EQ(selected_frames(*s, kn), equation3(kn, ms)) << "m_s=" << ms << " kn=" << kn;
    }
  }
}

TEST(RegularMemory, DefaultIsFifteenFrames) {
  auto s = make_memory(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}});
  EXPECT_EQ(s->offsets().front(), -15);
  EXPECT_EQ(s->offsets().back(), -1);
  EXPECT_EQ(s->config()["short_frames"], 15);
}

TEST(RegularMemory, ShortHistoryIsMaskedNotDropped) {
  auto s = make_memory(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}, {"short_frames", 30}});
  EXPECT_EQ(selected_frames(*s, 7), (std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(s->size(), 30);  // M does not shrink: invalid frames are masked
}

TEST(RegularMemory, InvalidOptionsNameTheKey) {
  EXPECT_EQ(memory_config_error(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}, {"short_frames", 0}}),
            "/generation/memory/short_frames: must be >= 1, got 0");
  EXPECT_EQ(memory_config_error(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}, {"short_frames", -5}}),
            "/generation/memory/short_frames: must be >= 1, got -5");
  EXPECT_EQ(memory_config_error(MEMORY_REGULAR_PLUGIN, {{"type", "memory.regular"}, {"short_frames", 2.5}}),
            "/generation/memory/short_frames: expected integer, got 2.5");
}

}  // namespace
}  // namespace interact2ar::testing
