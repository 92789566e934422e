// data_reference.h: a prompt meets the action whose descriptions share its telling words (not
// the words every action shares), hyphenated words meet their parts, and the reference is the
// mean statistics of that action's sequences only.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/data_reference.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar {
namespace {

data::MotionSequence still_sequence(int64_t action, std::vector<std::string> texts, double step_m) {
  data::MotionSequence s;
  s.id = "G001T000A" + std::string(action < 10 ? "00" : "0") + std::to_string(action) + "R000";
  s.action = action;
  s.texts = std::move(texts);
  // Two people in the rest pose 2 m apart, sliding along x at step_m per frame.
  const at::Tensor eye = motion::matrix_to_rot6d(at::eye(3, at::kFloat));
  at::Tensor translation = at::zeros({40, 2, 3});
  for (int64_t t = 0; t < 40; ++t)
    for (int64_t p = 0; p < 2; ++p) translation[t][p][0] = static_cast<float>(step_m * static_cast<double>(t) + 2.0 * static_cast<double>(p));
  const at::Tensor m = motion::assemble(translation, eye.expand({40, 2, 6}), eye.expand({40, 2, 21, 6}), eye.expand({40, 2, 30, 6}));
  s.motion = m;
  return s;
}

TEST(DataReference, TellingWordsPickTheActionAndItsSequencesMakeTheReference) {
  data::DatasetSplit split;
  split.sequences.push_back(still_sequence(1, {"Two people shake hands with each other."}, 0.0));
  split.sequences.push_back(still_sequence(7, {"One person pushes the other person away.", "Two people stand, then one pushes."}, 0.01));
  split.sequences.push_back(still_sequence(16, {"Two people give each other a high five."}, 0.02));
  split.sequences.push_back(still_sequence(16, {"The two people slap hands in a high five."}, 0.04));
  // "two", "people", "the", "other" belong to every action; "pushes" only to Push.
  EXPECT_EQ(nearest_action(split, "one person pushes the other"), 7);
  EXPECT_EQ(nearest_action(split, "two people shake hands"), 1);
  EXPECT_EQ(nearest_action(split, "two people high-five"), 16);
  EXPECT_EQ(nearest_action(split, "two people"), -1);  // nothing telling
  const auto ref = data_reference(split, "a high-five", 20, 30.0, 1);
  ASSERT_TRUE(ref.has_value());
  EXPECT_EQ(ref->action, "High-five");
  EXPECT_EQ(ref->sequences, 2);
  // The two High-five sequences slide at 0.6 and 1.2 m/s: the reference speed is their mean.
  EXPECT_NEAR(ref->statistics.mean_speed, 0.9, 1e-4);
  EXPECT_FALSE(data_reference(split, "two people", 20, 30.0, 1).has_value());
}

}  // namespace
}  // namespace interact2ar
