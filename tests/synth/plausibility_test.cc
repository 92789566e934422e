// The plausibility checks catch each kind of implausible motion they name, pass plain standing,
// and measure the same on rig poses as on the tensor representation the reader produces.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/synth/gait.h"
#include "interact2ar/synth/plausibility.h"

namespace interact2ar::synth {
namespace {

constexpr double kFps = 30.0;

std::vector<std::vector<Pose>> standing_pair(int frames = 40) {
  const Rig rig;
  return {std::vector<Pose>(static_cast<size_t>(frames), standing_pose(rig, 0, 0, 0)),
          std::vector<Pose>(static_cast<size_t>(frames), standing_pose(rig, 0.2, 0.8, 3.14159))};
}

std::vector<std::string> violations(const std::vector<std::vector<Pose>>& people, double min_pelvis = 0.3) {
  return measure_plausibility(Rig{}, people, kFps).violations(PlausibilityLimits{}, min_pelvis);
}

bool mentions(const std::vector<std::string>& v, const std::string& needle) {
  for (const std::string& s : v) {
    if (s.find(needle) != std::string::npos) return true;
  }
  return false;
}

TEST(Plausibility, StandingPeoplePass) {
  const auto people = standing_pair();
  const PlausibilityReport r = measure_plausibility(Rig{}, people, kFps);
  EXPECT_TRUE(r.violations(PlausibilityLimits{}, 0.3).empty());
  EXPECT_NEAR(r.min_foot_height, 0.0, 1e-9);
  EXPECT_NEAR(r.min_pelvis_distance, std::hypot(0.2, 0.8), 1e-6);
  EXPECT_EQ(r.contact_frames, 2 * 2 * 39);  // both ankles of both people, every frame after the first
  EXPECT_DOUBLE_EQ(r.contact_speed_max, 0.0);
}

TEST(Plausibility, SinkingIntoTheFloorIsCaught) {
  auto people = standing_pair();
  for (Pose& p : people[1]) p.trans.y -= 0.03;
  EXPECT_TRUE(mentions(violations(people), "below the floor"));
  for (Pose& p : people[1]) p.trans.y += 0.025;  // 5 mm down: within the 1 cm tolerance
  EXPECT_FALSE(mentions(violations(people), "below the floor"));
}

TEST(Plausibility, PlantedFeetSlidingIsCaught) {
  auto people = standing_pair();
  for (size_t t = 0; t < people[0].size(); ++t) people[0][t].trans.x += 0.01 * static_cast<double>(t);  // 0.3 m/s glide
  const auto v = violations(people);
  EXPECT_TRUE(mentions(v, "slide")) << v.size();
}

TEST(Plausibility, JumpsBetweenFramesAreCaught) {
  auto people = standing_pair();
  for (size_t t = 20; t < people[1].size(); ++t) people[1][t].trans.z += 0.5;  // teleport 0.5 m in one frame
  const auto v = violations(people);
  EXPECT_TRUE(mentions(v, "moves at"));
  EXPECT_TRUE(mentions(v, "accelerates"));
}

TEST(Plausibility, InterpenetrationUsesThePerActionMinimum) {
  auto people = standing_pair();
  for (Pose& p : people[1]) p.trans.z -= 0.65;  // pelvises 0.25 m apart
  EXPECT_TRUE(mentions(violations(people, 0.3), "pelvises come within"));
  EXPECT_FALSE(mentions(violations(people, 0.2), "pelvises come within"));
}

TEST(Plausibility, JointLimitsAndKneeHyperextensionAreCaught) {
  auto people = standing_pair();
  people[0][10].local[15] = Quat::about({0, 1, 0}, 1.6);  // head turned 92 degrees on the neck
  EXPECT_TRUE(mentions(violations(people), "head exceeds its limit"));
  people = standing_pair();
  for (Pose& p : people[0]) p.local[4] = Quat::about({1, 0, 0}, -0.4);  // left knee bent forwards
  EXPECT_TRUE(mentions(violations(people), "hyperextended"));
  people = standing_pair();
  for (Pose& p : people[0]) p.local[4] = Quat::about({1, 0, 0}, 1.2);  // a normal bend is fine
  EXPECT_FALSE(mentions(violations(people), "left_knee"));
}

TEST(Plausibility, TensorPathMeasuresTheSameAsRigPoses) {
  const Rig rig;
  GaitOptions g;
  std::vector<Pose> a = walk(rig, 0, 0, 0, 0, 1.5, 0, g, kFps);
  std::vector<Pose> b(a.size(), standing_pose(rig, 0.6, 2.5, 3.14159));
  b[5].local[5] = Quat::about({1, 0, 0}, -0.3);
  const PlausibilityReport from_rig = measure_plausibility(rig, {a, b}, kFps);
  const PlausibilityReport from_tensor = measure_plausibility(poses_to_motion({a, b}), kFps);
  EXPECT_NEAR(from_rig.min_foot_height, from_tensor.min_foot_height, 1e-5);
  EXPECT_NEAR(from_rig.contact_speed_mean, from_tensor.contact_speed_mean, 1e-4);
  EXPECT_NEAR(from_rig.min_pelvis_distance, from_tensor.min_pelvis_distance, 1e-5);
  EXPECT_NEAR(from_rig.max_joint_speed, from_tensor.max_joint_speed, 1e-3);
  EXPECT_NEAR(from_rig.joint_limit_excess, from_tensor.joint_limit_excess, 1e-4);
  EXPECT_EQ(from_rig.contact_frames, from_tensor.contact_frames);
  EXPECT_EQ(from_rig.joint_limit_joint, from_tensor.joint_limit_joint);
}

}  // namespace
}  // namespace interact2ar::synth
