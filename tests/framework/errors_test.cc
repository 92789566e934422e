#include <gtest/gtest.h>

#include "interact2ar/errors.h"
#include "interact2ar/json_pointer.h"
#include "interact2ar/suggest.h"

namespace interact2ar {
namespace {

TEST(Errors, MessageCarriesFilePointerAndPluginOnOneLine) {
  ConfigError e("must be >= 1, got 0", "/generation/memory/stride");
  e.set_file("exp.json").set_plugin_id("memory.mixed");
  EXPECT_STREQ(e.what(), "exp.json: /generation/memory/stride: must be >= 1, got 0 [plugin memory.mixed]");
  ConfigError multi("first\nsecond");
  EXPECT_EQ(std::string(multi.what()).find('\n'), std::string::npos);
}

TEST(Errors, InnermostContextWins) {
  ConfigError e("bad", "/inner");
  e.set_pointer("/outer").set_file("a.json").set_file("b.json");
  EXPECT_EQ(e.pointer(), "/inner");
  EXPECT_EQ(e.file(), "a.json");
}

TEST(Errors, EachKindHasItsOwnNonZeroExitCode) {
  const ErrorKind kinds[] = {ErrorKind::kUsage, ErrorKind::kConfig, ErrorKind::kPlugin,
                             ErrorKind::kData, ErrorKind::kIo};
  std::set<int> codes;
  for (ErrorKind k : kinds) {
    EXPECT_NE(exit_code(k), 0);
    EXPECT_NE(exit_code(k), kExitInternal);
    codes.insert(exit_code(k));
  }
  EXPECT_EQ(codes.size(), 5u);
  EXPECT_EQ(IoError("x", "f").kind(), ErrorKind::kIo);
  EXPECT_EQ(DataError("x").kind(), ErrorKind::kData);
}

TEST(Suggest, EditDistanceCountsTranspositionsOnce) {
  EXPECT_EQ(edit_distance("stride", "stride"), 0);
  EXPECT_EQ(edit_distance("strdie", "stride"), 1);
  EXPECT_EQ(edit_distance("short_frame", "short_frames"), 1);
  EXPECT_EQ(edit_distance("", "abc"), 3);
  EXPECT_EQ(edit_distance("Memory", "memory"), 0);
}

TEST(Suggest, NearestOnlyOffersPlausibleTypos) {
  const std::vector<std::string> ids = {"memory.mixed", "memory.none", "memory.regular"};
  EXPECT_EQ(nearest("memory.mixd", ids), std::vector<std::string>{"memory.mixed"});
  EXPECT_TRUE(nearest("denoiser.intergen", ids).empty());
  EXPECT_EQ(did_you_mean("memory.mixd", ids), " (did you mean 'memory.mixed'?)");
  EXPECT_EQ(did_you_mean("zzz", ids), "");
}

TEST(JsonPointer, EscapesAndConvertsDottedPaths) {
  EXPECT_EQ(pointer_append("/a", "b/c~d"), "/a/b~1c~0d");
  EXPECT_EQ(pointer_append("/a", size_t{3}), "/a/3");
  EXPECT_EQ(dotted_to_pointer("generation.memory.short_frames"), "/generation/memory/short_frames");
  EXPECT_THROW(dotted_to_pointer("a..b"), ConfigError);
  EXPECT_EQ(pointer_or_root(""), "/");
}

}  // namespace
}  // namespace interact2ar
