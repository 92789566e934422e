// The procedural walk: planted feet do not slide, nothing sinks into the floor, the walk ends
// where and how it should, and it agrees with the tensor FK through poses_to_motion().
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/motion/kinematics.h"
#include "interact2ar/synth/gait.h"

namespace interact2ar::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFps = 120.0;

std::vector<WorldPose> world(const Rig& rig, const std::vector<Pose>& poses) {
  std::vector<WorldPose> w;
  for (const Pose& p : poses) w.push_back(rig.forward(p));
  return w;
}

TEST(Gait, PlantedFeetDoNotSlideAndNothingSinksIntoTheFloor) {
  const Rig rig;
  for (bool backwards : {false, true}) {
    GaitOptions o;
    o.backwards = backwards;
    const std::vector<Pose> poses = walk(rig, 0.0, 0.0, 0.3, 1.2, 2.5, kPi, o, kFps);
    const std::vector<WorldPose> w = world(rig, poses);
    ASSERT_GT(poses.size(), 100u);
    // Contact: the ankle within 5 mm of its standing height. On contact frames the foot may not
    // slide (move horizontally) faster than 1 cm/s; lifting off and touching down are vertical.
    int planted = 0, swinging = 0;
    double worst = 0.0;
    for (size_t t = 0; t < w.size(); ++t) {
      for (int64_t j : {7, 8, 10, 11}) {
        EXPECT_GT(w[t].position[static_cast<size_t>(j)].y, -0.01) << "frame " << t << " joint " << j;
      }
      if (t == 0) continue;
      for (int64_t ankle : {7, 8}) {
        const auto a = static_cast<size_t>(ankle);
        const double height = w[t].position[a].y - w[0].position[a].y;
        if (height > 0.02) ++swinging;
        if (height < 0.005 && w[t - 1].position[a].y - w[0].position[a].y < 0.005) {
          ++planted;
          const Vec3 d = w[t].position[a] - w[t - 1].position[a];
          worst = std::max(worst, std::hypot(d.x, d.z) * kFps);
        }
      }
    }
    EXPECT_LT(worst, 0.01) << "a planted foot slides";
    EXPECT_GT(planted, static_cast<int>(w.size()) / 2);
    EXPECT_GT(swinging, 20);
    // Ends at the goal, facing the end heading, feet side by side on the floor.
    const WorldPose& last = w.back();
    EXPECT_NEAR(last.position[0].x, 1.2, 0.01);
    EXPECT_NEAR(last.position[0].z, 2.5, 0.01);
    const Vec3 facing = last.rotation[0].rotate({0, 0, 1});
    EXPECT_NEAR(facing.z, -1.0, 1e-6);
    EXPECT_NEAR(last.position[7].y, last.position[8].y, 1e-6);
  }
}

TEST(Gait, BodyFacesTheWayItWalksUnlessSteppingBack) {
  const Rig rig;
  GaitOptions o;
  const std::vector<Pose> fwd = walk(rig, 0, 0, 0, 0, 3, 0, o, kFps);
  o.backwards = true;
  const std::vector<Pose> back = walk(rig, 0, 0, 0, 0, -1.5, 0, o, kFps);
  EXPECT_GT(rig.forward(fwd[fwd.size() / 2]).rotation[0].rotate({0, 0, 1}).z, 0.99);
  EXPECT_GT(rig.forward(back[back.size() / 2]).rotation[0].rotate({0, 0, 1}).z, 0.99);  // still facing +Z
  EXPECT_LT(rig.forward(back.back()).position[0].z, -1.49);
}

TEST(Gait, MotionIsSmooth) {
  const Rig rig;
  const std::vector<WorldPose> w = world(rig, walk(rig, 0, 0, 0, 2.0, 0.5, 1.0, GaitOptions{}, kFps));
  for (size_t t = 1; t < w.size(); ++t) {
    for (size_t j = 0; j < 55; ++j) {
      EXPECT_LT((w[t].position[j] - w[t - 1].position[j]).norm() * kFps, 5.0) << "frame " << t << " joint " << j;
    }
  }
}

TEST(Gait, TurningOnTheSpotStepsAndStandingStillIsOneFrame) {
  const Rig rig;
  const std::vector<Pose> turn = walk(rig, 0, 0, 0, 0, 0, kPi / 2, GaitOptions{}, kFps);
  EXPECT_GT(turn.size(), 10u);
  EXPECT_NEAR(rig.forward(turn.back()).rotation[0].rotate({0, 0, 1}).x, 1.0, 1e-6);
  EXPECT_EQ(walk(rig, 1, 1, 0.5, 1, 1, 0.5, GaitOptions{}, kFps).size(), 1u);
}

TEST(Gait, PosesToMotionAgreesWithTheTensorForwardKinematics) {
  const Rig rig;
  const std::vector<Pose> a = walk(rig, 0, 0, 0, 1, 1, 0, GaitOptions{}, 30);
  std::vector<Pose> b(a.size(), standing_pose(rig, 2, 0, -kPi / 2));
  const at::Tensor m = poses_to_motion({a, b});
  ASSERT_EQ(m.sizes(), (at::IntArrayRef{static_cast<int64_t>(a.size()), 2, 315}));
  const at::Tensor fk = motion::forward_kinematics(m.to(at::kDouble)).positions;
  for (size_t t = 0; t < a.size(); t += 7) {
    const WorldPose w = rig.forward(a[t]);
    for (int64_t j : {0, 7, 11, 20, 15}) {
      EXPECT_NEAR(fk[static_cast<int64_t>(t)][0][j][0].item<double>(), w.position[static_cast<size_t>(j)].x, 1e-5);
      EXPECT_NEAR(fk[static_cast<int64_t>(t)][0][j][1].item<double>(), w.position[static_cast<size_t>(j)].y, 1e-5);
    }
  }
  // Standing pose: feet on the floor.
  EXPECT_NEAR(fk[0][1].select(-1, 1).min().item<double>(), 0.0, 1e-5);
}

}  // namespace
}  // namespace interact2ar::synth
