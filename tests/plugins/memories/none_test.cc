#include <gtest/gtest.h>

#include "memory_plugin_test_util.h"

namespace interact2ar::testing {
namespace {

TEST(NoMemory, SelectsNothingWhateverTheHistory) {
  auto s = make_memory(MEMORY_NONE_PLUGIN, {{"type", "memory.none"}});
  EXPECT_EQ(s->size(), 0);
  EXPECT_EQ(s->span(), 0);
  EXPECT_TRUE(selected_frames(*s, 0).empty());
  EXPECT_TRUE(selected_frames(*s, 300).empty());
}

TEST(NoMemory, TakesNoOptions) {
  const std::string e = memory_config_error(MEMORY_NONE_PLUGIN, {{"type", "memory.none"}, {"short_frames", 3}});
  EXPECT_NE(e.find("unknown key 'short_frames'"), std::string::npos) << e;
  EXPECT_NE(e.find("takes no options"), std::string::npos) << e;
}

}  // namespace
}  // namespace interact2ar::testing
