#include <gtest/gtest.h>

#include "interact2ar/errors.h"
#include "interact2ar/options.h"

namespace interact2ar {
namespace {

using nlohmann::json;

// The message of the ConfigError `f` throws ("" when it does not throw).
template <class F>
std::string config_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(OptionReader, ReturnsValuesOrDocumentedDefaultsAndRecordsBoth) {
  OptionReader r(json{{"stride", 3}}, "/generation/memory", "memory.mixed");
  EXPECT_EQ(r.get<int64_t>("stride", 5, "doc"), 3);
  EXPECT_EQ(r.get<int64_t>("short_frames", 15, "doc"), 15);
  EXPECT_EQ(r.get<double>("scale", 2.5, "doc"), 2.5);
  EXPECT_EQ(r.get<std::string>("name", "x", "doc"), "x");
  r.finish();
  EXPECT_EQ(r.resolved(), (json{{"stride", 3}, {"short_frames", 15}, {"scale", 2.5}, {"name", "x"}}));
  EXPECT_EQ(r.documentation()["stride"]["default"], 5);
  EXPECT_EQ(r.documentation()["stride"]["type"], "integer");
}

TEST(OptionReader, UnknownKeyIsAnErrorWithSuggestion) {
  OptionReader r(json{{"short_frame", 3}, {"type", "memory.regular"}}, "/generation/memory", "memory.regular");
  (void)r.get<int64_t>("short_frames", 15, "doc");
  const std::string msg = config_error([&] { r.finish(); });
  EXPECT_NE(msg.find("/generation/memory/short_frame: unknown key 'short_frame'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'short_frames'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[plugin memory.regular]"), std::string::npos) << msg;
}

TEST(OptionReader, TypeErrorsNameThePointerAndTheBadValue) {
  OptionReader r(json{{"short_frames", "15"}, {"flag", 1}, {"ratio", true}}, "/m", "memory.x");
  EXPECT_EQ(config_error([&] { r.get<int64_t>("short_frames", 1, ""); }),
            "/m/short_frames: expected integer, got \"15\" [plugin memory.x]");
  EXPECT_NE(config_error([&] { r.get<bool>("flag", false, ""); }).find("expected boolean, got 1"), std::string::npos);
  EXPECT_NE(config_error([&] { r.get<double>("ratio", 0.5, ""); }).find("expected number, got true"), std::string::npos);
}

TEST(OptionReader, RejectsFractionalIntegersAndOutOfRangeValues) {
  OptionReader r(json{{"a", 1.5}, {"b", -3}, {"c", 0}, {"d", 5000000000LL}}, "", "sec");
  EXPECT_NE(config_error([&] { r.get<int64_t>("a", 1, ""); }).find("expected integer, got 1.5"), std::string::npos);
  EXPECT_EQ(config_error([&] { r.get<int64_t>("b", 1, "", Bounds::at_least(0)); }), "/b: must be >= 0, got -3");
  EXPECT_EQ(config_error([&] { r.get<double>("c", 1, "", Bounds::greater_than(0)); }), "/c: must be > 0, got 0");
  EXPECT_NE(config_error([&] { r.get<int>("d", 1, ""); }).find("integer out of range"), std::string::npos);
}

TEST(OptionReader, RequireFailsOnMissingKeysExceptWhenDocumenting) {
  OptionReader r(json::object(), "/x", "sec");
  EXPECT_EQ(config_error([&] { r.require<int64_t>("seed", "doc"); }), "/x/seed: required integer is missing");
  OptionReader d(json::object(), "", "sec");
  d.set_documenting(true);
  EXPECT_EQ(d.require<int64_t>("seed", "doc"), 0);
  EXPECT_TRUE(d.documentation()["seed"]["required"].get<bool>());
}

TEST(OptionReader, ChoicesAndVectors) {
  OptionReader r(json{{"mode", "mixd"}, {"sizes", {1, 2, -1}}, {"names", {"a", 3}}}, "", "sec");
  EXPECT_NE(config_error([&] { r.choice("mode", "mixed", {"mixed", "regular"}, ""); })
                .find("'mixd' is not one of mixed, regular (did you mean 'mixed'?)"),
            std::string::npos);
  EXPECT_EQ(config_error([&] { r.get<std::vector<int64_t>>("sizes", {}, "", Bounds::at_least(0)); }),
            "/sizes/2: must be >= 0, got -1");
  EXPECT_EQ(config_error([&] { r.get<std::vector<std::string>>("names", {}, ""); }),
            "/names/1: expected string, got 3");
}

TEST(OptionReader, NonObjectOptionsAreRejected) {
  EXPECT_EQ(config_error([] { OptionReader r(json::array({1}), "/generation", "generation"); }),
            "/generation: expected an object, got [1]");
  EXPECT_NO_THROW(OptionReader(json(nullptr), "/generation", "generation").finish());
}

TEST(Bounds, DescribeAndViolation) {
  EXPECT_EQ(Bounds::in_range(0, 1).describe(), "[0, 1]");
  EXPECT_EQ(Bounds::in_range(0, 1).violation(1.5), "must be <= 1");
  EXPECT_EQ(Bounds::in_range(0, 1).violation(0.5), "");
  EXPECT_EQ(Bounds::at_least(0).violation(std::nan("")), "must be a finite number");
}

// An error message quoting a value never throws, even for bytes that are not UTF-8.
TEST(JsonExcerpt, QuotesBytesThatAreNotUtf8AsReplacementCharacters) {
  EXPECT_EQ(json_excerpt(nlohmann::json("a\xff" "b")), "\"a\xef\xbf\xbd" "b\"");
}

}  // namespace
}  // namespace interact2ar
