// baseline.retrieval from its library: which sequence it retrieves, the crops, continuing with
// alignment, determinism, bad input.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/baseline.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {
namespace {

PluginRegistry& registry() {
  static PluginRegistry* r = [] {
    auto* reg = new PluginRegistry;
    reg->load_library(BASELINE_RETRIEVAL_PLUGIN);
    return reg;
  }();
  return *r;
}

// Sequence i: every value of frame t is 100 i + t (person 2: the same, negated), so a crop tells
// which sequence and which frames it came from.
data::MotionSequence sequence(int i, int64_t frames, std::vector<std::string> texts) {
  data::MotionSequence s;
  s.id = "G" + std::to_string(i);
  s.texts = std::move(texts);
  s.motion = (at::arange(frames, at::kFloat) + 100.0f * static_cast<float>(i)).view({frames, 1, 1}).expand({frames, 2, 315}).clone();
  s.motion.select(1, 1).neg_();
  s.world_offset = at::zeros({3});
  return s;
}

struct Fixture {
  std::vector<data::MotionSequence> train = {
      sequence(0, 50, {"Two people shake hands.", "They shake hands firmly."}),
      sequence(1, 50, {"One person waves at the other."}),
      sequence(2, 10, {"Two people hug each other."})};
  std::unique_ptr<Baseline> baseline = registry().create_as<Baseline>(nlohmann::json("baseline.retrieval"), "/baseline");
  Fixture() {
    BaselineData d;
    d.train = &train;
    baseline->prepare(d);
  }
};

TEST(RetrievalBaseline, RetrievesTheSequenceSharingTheMostWordsAndCropsIt) {
  Fixture f;
  const at::Tensor x = f.baseline->generate({"the people shake hands", "a person waves", "hug each other"}, 20, 7);
  ASSERT_EQ(x.sizes(), at::IntArrayRef({3, 20, 2, 315}));
  for (int64_t b = 0; b < 2; ++b) {  // 50-frame sequences: a contiguous 20-frame crop of the right one
    const float first = x[b][0][0][0].item<float>();
    EXPECT_GE(first, 100.0f * static_cast<float>(b));
    EXPECT_LE(first, 100.0f * static_cast<float>(b) + 30.0f);
    EXPECT_TRUE(at::equal(x[b].select(1, 0).select(1, 0), at::arange(20, at::kFloat) + first)) << b;
    EXPECT_TRUE(at::equal(x[b].select(1, 1), -x[b].select(1, 0)));
  }
  // The 10-frame hug holds its last pose for the other 10 frames.
  EXPECT_TRUE(at::equal(x[2].narrow(0, 0, 10).select(1, 0).select(1, 0), at::arange(10, at::kFloat) + 200));
  EXPECT_TRUE((x[2].narrow(0, 10, 10).select(1, 0) == 209.0f).all().item<bool>());
  // The same seed, the same crops; another seed moves the crop.
  EXPECT_TRUE(at::equal(x, f.baseline->generate({"the people shake hands", "a person waves", "hug each other"}, 20, 7)));
  bool moved = false;
  for (uint64_t seed = 8; seed < 20 && !moved; ++seed) moved = !at::equal(x[0], f.baseline->generate({"the people shake hands"}, 20, seed)[0]);
  EXPECT_TRUE(moved);
}

TEST(RetrievalBaseline, ContinuesWherePersonOneLeftOff) {
  Fixture f;
  ASSERT_TRUE(f.baseline->can_continue());
  at::Tensor previous = f.baseline->generate({"two people hug"}, 10, 1);
  previous.select(-1, 0).add_(5.0f);  // person 1 walked off along x
  const at::Tensor next = f.baseline->continue_motion(previous, {"one person waves"}, 12, 2);
  ASSERT_EQ(next.sizes(), at::IntArrayRef({1, 12, 2, 315}));
  EXPECT_FLOAT_EQ(next[0][0][0][0].item<float>(), previous[0][9][0][0].item<float>());  // x of person 1 continues
  EXPECT_FLOAT_EQ(next[0][0][0][2].item<float>(), previous[0][9][0][2].item<float>());  // z too
  EXPECT_FLOAT_EQ(next[0][0][0][1].item<float>() + 0.0f, next[0][0][0][3].item<float>());  // height and rotations untouched
  EXPECT_FLOAT_EQ(next[0][1][0][0].item<float>() - next[0][0][0][0].item<float>(), 1.0f);  // the clip itself is unchanged
  auto plain = registry().create_as<Baseline>({{"type", "baseline.retrieval"}, {"align", false}}, "/baseline");
  BaselineData d;
  d.train = &f.train;
  plain->prepare(d);
  const at::Tensor cut = plain->continue_motion(previous, {"one person waves"}, 12, 2);
  EXPECT_LT(cut[0][0][0][0].item<float>(), 160.0f);  // not moved: still sequence 1's values (100..149)
}

TEST(RetrievalBaseline, BadInputIsAClearError) {
  Fixture f;
  auto b = registry().create_as<Baseline>(nlohmann::json("baseline.retrieval"), "/baseline");
  std::vector<data::MotionSequence> none;
  BaselineData d;
  d.train = &none;
  EXPECT_THROW(b->prepare(d), DataError);
  EXPECT_THROW(f.baseline->continue_motion(at::zeros({2, 3, 2, 315}), {"x"}, 5, 0), DataError);
  EXPECT_THROW(registry().create_as<Baseline>({{"type", "baseline.retrieval"}, {"alig", true}}, "/baseline"), ConfigError);
}

}  // namespace
}  // namespace interact2ar
