// motion/quality.h against closed forms: jerk of a cubic, skating of a sliding foot, penetration
// depth, contact detection by height and speed.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/errors.h"
#include "interact2ar/motion/quality.h"

namespace interact2ar::motion {
namespace {

constexpr double kFps = 30.0;

// T frames, P people, every joint at rest height 1 m except the feet, which stand on the floor.
at::Tensor standing(int64_t T, int64_t P) {
  at::Tensor p = at::zeros({T, P, 55, 3}, at::kDouble);
  p.select(-1, 1).fill_(1.0);
  for (int64_t j : kFootJoints) p.select(2, j).select(-1, 1).fill_(j == 7 || j == 8 ? 0.08 : 0.02);
  return p;
}

TEST(Quality, JerkOfACubicIsSixTimesItsLeadingCoefficient) {
  at::Tensor p = standing(20, 1);
  for (int64_t t = 0; t < 20; ++t) p[t][0][15][0] = 0.5 * std::pow(static_cast<double>(t) / kFps, 3);  // head: x = 0.5 s^3
  const at::Tensor j = frame_jerk(p, kFps);
  ASSERT_EQ(j.size(0), 17);
  EXPECT_NEAR(j.min().item<double>(), 3.0, 1e-6);
  EXPECT_NEAR(j.max().item<double>(), 3.0, 1e-6);
  EXPECT_EQ(frame_jerk(standing(3, 1), kFps).size(0), 0);
}

TEST(Quality, ContactsNeedLowAndSlowFeet) {
  at::Tensor p = standing(10, 2);
  p.select(1, 1).select(1, 10).select(-1, 1).fill_(0.3);  // person 2 lifts the left toes
  for (int64_t t = 0; t < 10; ++t) p[t][0][11][0] = 0.02 * static_cast<double>(t);  // person 1's right toes slide at 0.6 m/s
  const at::Tensor c = detect_foot_contacts(p, kFps, {});
  EXPECT_TRUE(c.select(1, 0).select(1, 0).all().item<bool>());   // left ankle planted
  EXPECT_FALSE(c.select(1, 0).select(1, 3).any().item<bool>());  // too fast
  EXPECT_FALSE(c.select(1, 1).select(1, 2).any().item<bool>());  // too high
  ContactOptions slack;
  slack.speed = 1.0;
  EXPECT_TRUE(detect_foot_contacts(p, kFps, slack).select(1, 0).select(1, 3).all().item<bool>());
}

// Hysteresis: a toe that came into contact low stays in it while it bobs up to the release
// margin; the same height reached from above is no contact. Short runs are dropped.
TEST(Quality, ContactsHoldThroughSmallBobsAndDropShortRuns) {
  at::Tensor p = standing(12, 1);
  const double heights[12] = {0.02, 0.02, 0.02, 0.08, 0.08, 0.02, 0.02, 0.3, 0.08, 0.08, 0.08, 0.08};
  for (int64_t t = 0; t < 12; ++t) p[t][0][10][1] = heights[t];  // left toes
  ContactOptions o;
  o.speed = 100;  // heights only
  const at::Tensor c = detect_foot_contacts(p, kFps, o).select(1, 0).select(1, 2);
  for (int64_t t = 0; t < 7; ++t) EXPECT_TRUE(c[t].item<bool>()) << t;  // 8 cm < 6 + 3 cm after a contact
  for (int64_t t = 7; t < 12; ++t) EXPECT_FALSE(c[t].item<bool>()) << t;  // 8 cm from above: not a contact
  o.release_margin = 0;
  EXPECT_FALSE(detect_foot_contacts(p, kFps, o)[3][0][2].item<bool>());
  at::Tensor brief = standing(10, 1);
  brief.select(2, 10).select(-1, 1).fill_(0.3);
  brief[4][0][10][1] = 0.02;  // toes low on two frames only
  brief[5][0][10][1] = 0.02;
  EXPECT_FALSE(detect_foot_contacts(brief, kFps, o).select(2, 2).any().item<bool>());
  o.min_frames = 2;
  EXPECT_EQ(detect_foot_contacts(brief, kFps, o).select(2, 2).sum().item<int64_t>(), 2);
}

// The speed threshold follows the body: toes sliding at 0.8 m/s under a pelvis moving at 2 m/s
// are planted relative to it (threshold 0.5 x 2 = 1 m/s); under a still pelvis they are not.
TEST(Quality, ContactSpeedIsRelativeToThePelvis) {
  at::Tensor p = standing(10, 1);
  for (int64_t t = 0; t < 10; ++t) {
    p[t][0][0][0] = 2.0 * static_cast<double>(t) / kFps;   // pelvis: 2 m/s
    p[t][0][10][0] = 0.8 * static_cast<double>(t) / kFps;  // left toes: 0.8 m/s
  }
  EXPECT_TRUE(detect_foot_contacts(p, kFps, {}).select(2, 2).all().item<bool>());
  ContactOptions absolute;
  absolute.relative_speed = 0;
  EXPECT_FALSE(detect_foot_contacts(p, kFps, absolute).select(2, 2).any().item<bool>());
}

TEST(Quality, SkatingIsTheHorizontalSpeedOnContactFramesAndPenetrationTheDepth) {
  at::Tensor p = standing(11, 1);
  for (int64_t t = 0; t < 11; ++t) p[t][0][7][2] = 0.01 * static_cast<double>(t);  // left ankle: 0.3 m/s along z
  p[5][0][10][1] = -0.05;                                                             // left toes 5 cm under, once
  at::Tensor contacts = at::zeros({11, 1, 4}, at::kBool);
  contacts.select(2, 0).fill_(true);
  const QualityReport q = measure_quality(p, contacts, kFps);
  EXPECT_NEAR(q.foot_skating, 0.3, 1e-9);
  EXPECT_NEAR(q.contact_fraction, 0.25, 1e-12);
  EXPECT_NEAR(q.penetration_max, 0.05, 1e-12);
  EXPECT_NEAR(q.penetration_mean, 0.05 / 44.0, 1e-12);
  EXPECT_NEAR(measure_quality(p, contacts, kFps, -0.1).penetration_max, 0.0, 1e-12);  // a lower floor
  EXPECT_THROW(measure_quality(p, at::zeros({11, 1, 3}, at::kBool), kFps), DataError);
  EXPECT_NEAR(mean_joint_displacement(p, p + 0.01 * at::ones_like(p) / std::sqrt(3.0)), 0.01, 1e-12);
}

}  // namespace
}  // namespace interact2ar::motion
