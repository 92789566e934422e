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
