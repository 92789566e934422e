// GloVe cache conversion and loading, and the tokenizer, on a tiny package-format JSON written
// by the test (the real 307 MB file is never needed by the tests).
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/text/glove.h"
#include "interact2ar/text/tokenizer.h"

namespace interact2ar::text {
namespace {

using interact2ar::testing::TempDir;

// The package's layout: words in order, vectors as word -> [dims..., l2norm, index].
std::string wink_json(const std::vector<std::string>& words, int dims, const std::string& tweak = "") {
  std::string j = "{\"precision\":8,\"l2NormIndex\":" + std::to_string(dims) + ",\"wordIndex\":" + std::to_string(dims + 1) +
                  ",\"size\":" + std::to_string(words.size()) + ",\"dimensions\":" + std::to_string(dims) + ",\"words\":[";
  for (size_t i = 0; i < words.size(); ++i) j += (i ? ",\"" : "\"") + words[i] + "\"";
  j += "],\"vectors\":{";
  for (size_t i = 0; i < words.size(); ++i) {
    j += (i ? ",\"" : "\"") + words[i] + "\":[";
    for (int d = 0; d < dims; ++d) j += std::to_string(static_cast<double>(i) + 0.125 * d) + ",";
    const size_t index = tweak == "bad_index" && i == 1 ? 0 : i;
    j += "1.5," + std::to_string(index) + "]";
  }
  j += "},\"unkVector\":[";
  for (int d = 0; d < dims; ++d) j += "0,";
  return j + "-1]}";
}

const std::vector<std::string> kWords = {"the", "two", "people", "shake", "hands", "does", "not", "they", "are",
                                         "other", "an", "rock-paper-scissors", "high", "five", ",", "."};

GloveVectors tiny_vocabulary(const TempDir& dir) {
  const auto json = dir.write("wink.json", wink_json(kWords, 4));
  EXPECT_EQ(convert_wink_embeddings(json, dir.path() / "glove.bin"), static_cast<int64_t>(kWords.size()));
  return load_glove(dir.path() / "glove.bin");
}

TEST(Glove, ConvertsThePackageJsonAndLoadsTheCache) {
  TempDir dir;
  const GloveVectors g = tiny_vocabulary(dir);
  EXPECT_EQ(g.size(), 16);
  EXPECT_EQ(g.dims(), 4);
  EXPECT_EQ(g.words(), kWords);
  EXPECT_EQ(g.find("shake"), 3);
  EXPECT_EQ(g.find("hug"), -1);
  // Row i holds [i, i + 0.125, i + 0.25, i + 0.375]: the vector, without the norm and index.
  EXPECT_TRUE(at::allclose(g.vectors()[3], at::tensor({3.0f, 3.125f, 3.25f, 3.375f})));
  EXPECT_EQ(g.vectors().dtype(), at::kFloat);
}

TEST(Glove, BadPackagesAndCachesAreDataErrorsNamingTheFile) {
  TempDir dir;
  auto expect_bad = [&](const std::string& content, const std::string& needle) {
    const auto json = dir.write("bad.json", content);
    try {
      convert_wink_embeddings(json, dir.path() / "out.bin");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(e.file(), json.string());
    }
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "out.bin"));
  };
  expect_bad(wink_json({"a", "b"}, 3, "bad_index"), "index");
  std::string short_vector = wink_json({"a", "b"}, 3);
  short_vector.replace(short_vector.find("\"b\":[") + 5, 9, "");  // drop one value of b's vector
  expect_bad(short_vector, "values, expected 5");
  std::string missing = wink_json({"a", "b"}, 3);
  missing.replace(missing.find(",\"b\":["), missing.find("]}", missing.find(",\"b\":[")) + 1 - missing.find(",\"b\":["), "");
  expect_bad(missing, "no vector");
  expect_bad("{\"words\": [\"a\"", "syntax error");
  expect_bad("[1, 2]", "unexpected");

  // The cache: missing says how to make it; damaged says to rebuild.
  try {
    load_glove(dir.path() / "nope.bin");
    ADD_FAILURE();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("scripts/setup.sh"), std::string::npos) << e.what();
  }
  tiny_vocabulary(dir);
  std::string bytes = read_text_file(dir.path() / "glove.bin");
  write_file_atomic(dir.path() / "cut.bin", bytes.substr(0, bytes.size() - 3));
  EXPECT_THROW(load_glove(dir.path() / "cut.bin"), DataError);
  write_file_atomic(dir.path() / "junk.bin", "not a cache at all, no");
  EXPECT_THROW(load_glove(dir.path() / "junk.bin"), DataError);
}

TEST(Tokenizer, LowerCasePunctuationContractionsNumbers) {
  using V = std::vector<std::string>;
  EXPECT_EQ(tokenize("Two People SHAKE hands."), (V{"two", "people", "shake", "hands", "."}));
  EXPECT_EQ(tokenize("He doesn't; they're here, I'm sure!"), (V{"he", "does", "not", ";", "they", "are", "here", ",", "i", "am", "sure", "!"}));
  EXPECT_EQ(tokenize("can't won't we'll I've she'd"), (V{"can", "not", "will", "not", "we", "will", "i", "have", "she", "would"}));
  EXPECT_EQ(tokenize("the other's hand"), (V{"the", "other", "hand"}));
  EXPECT_EQ(tokenize("walks 3.5 m, then 10,000 steps (slowly)"),
            (V{"walks", "3.5", "m", ",", "then", "10,000", "steps", "(", "slowly", ")"}));
  EXPECT_EQ(tokenize("a 'quoted' word"), (V{"a", "quoted", "word"}));
  EXPECT_EQ(tokenize("  \t\n "), V{});
}

TEST(Tokenizer, HyphensSplitOnlyWhenTheVocabularyLacksTheWord) {
  TempDir dir;
  const GloveVectors g = tiny_vocabulary(dir);
  using V = std::vector<std::string>;
  EXPECT_EQ(tokenize("rock-paper-scissors high-five", &g), (V{"rock-paper-scissors", "high", "five"}));
  EXPECT_EQ(tokenize("high-five"), (V{"high-five"}));  // without a vocabulary nothing is known to be missing
}

TEST(Tokenizer, EncodeMapsUnknownWordsToOneExtraIdAndAToAn) {
  TempDir dir;
  const GloveVectors g = tiny_vocabulary(dir);
  const EncodedText e = encode("A person doesn't shake hands, they hug", g);
  EXPECT_EQ(e.tokens, (std::vector<std::string>{"a", "person", "does", "not", "shake", "hands", ",", "they", "hug"}));
  EXPECT_EQ(e.ids, (std::vector<int64_t>{g.find("an"), 16, g.find("does"), g.find("not"), 3, 4, g.find(","), g.find("they"), 16}));
  EXPECT_EQ(e.unknown, 2);
  EXPECT_EQ(unknown_id(g), 16);
  EXPECT_EQ(encode("two people shake hands", g, 2).ids, (std::vector<int64_t>{1, 2}));
}

}  // namespace
}  // namespace interact2ar::text
