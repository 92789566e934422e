// The choreography layers do what their comments promise: envelopes ease, planted feet stay
// planted under pelvis shifts, sitting keeps knees and feet sane, big turns do not twist legs,
// heads turn towards targets, leg reaches lift before they travel.
#include <gtest/gtest.h>

#include "interact2ar/synth/choreography.h"
#include "interact2ar/synth/plausibility.h"

namespace interact2ar::synth {
namespace {

constexpr double kFps = 30.0;
constexpr double kPi = 3.14159265358979323846;

TEST(Choreography, EnvelopeEasesInHoldsAndEasesOut) {
  const Envelope e{1.0, 2.0, 3.0, 4.0};
  EXPECT_EQ(e.weight(0.5), 0.0);
  EXPECT_NEAR(e.weight(1.5), 0.5, 1e-12);
  EXPECT_EQ(e.weight(2.5), 1.0);
  EXPECT_NEAR(e.weight(3.25), 1.0 - smoothstep(0.25), 1e-12);
  EXPECT_EQ(e.weight(4.5), 0.0);
  // Zero slope at the ends: a layer starts without a jerk.
  EXPECT_LT(e.weight(1.01), 0.001);
  const Envelope s = Envelope::span(0, 1, 0.8);  // ease clamped to half the span
  EXPECT_DOUBLE_EQ(s.arrive, 0.5);
}

TEST(Choreography, TrackHoldsRiseBackToStandingAfterAWalk) {
  const Rig rig;
  Track t(rig, kFps, 0, 0, 0);
  t.walk_to(0, 1.2, 0, GaitOptions{});
  const double walking_height = t.frames().back().trans.y;
  EXPECT_LT(walking_height, standing_height(rig) - 0.03);
  t.hold(1.0);
  EXPECT_NEAR(t.frames().back().trans.y, standing_height(rig), 0.004);
  EXPECT_NEAR(t.z(), 1.2, 0.01);
  t.hold_until(0.5);  // already longer: nothing happens
  const size_t n = t.size();
  t.hold_until(t.duration());
  EXPECT_EQ(t.size(), n);
}

TEST(Choreography, TurningAroundDoesNotTwistLegsBeyondLimits) {
  const Rig rig;
  Track t(rig, kFps, 0, 0, 0);
  t.walk_to(0, -1.5, kPi, GaitOptions{});  // walk away behind, then face back
  t.walk_to(0, 0, 0, GaitOptions{});
  const std::vector<double>& limits = joint_angle_limits();
  for (const Pose& p : t.frames()) {
    for (int64_t j : {1, 2, 4, 5, 7, 8}) {
      EXPECT_LE(p.local[static_cast<size_t>(j)].axis_angle().norm(), limits[static_cast<size_t>(j)]) << "joint " << j;
    }
  }
  const auto r = measure_plausibility(rig, {t.frames()}, kFps);
  EXPECT_TRUE(r.violations(PlausibilityLimits{}, 0).empty());
}

TEST(Choreography, ShiftPelvisKeepsTheFeetPlanted) {
  const Rig rig;
  std::vector<Pose> poses(60, standing_pose(rig, 0.3, -0.2, 0.7));
  const WorldPose before = rig.forward(poses[0]);
  shift_pelvis(rig, poses, kFps, {0.2, 1.0, 1.5, 1.9}, [](double) { return Vec3{0.05, -0.3, -0.1}; }, 0.2);
  const WorldPose crouched = rig.forward(poses[36]);
  EXPECT_NEAR(crouched.position[0].y, before.position[0].y - 0.3, 0.01);
  for (const Pose& p : poses) {
    const WorldPose w = rig.forward(p);
    for (int64_t a : {7, 8}) EXPECT_LT((w.position[static_cast<size_t>(a)] - before.position[static_cast<size_t>(a)]).norm(), 0.003);
    EXPECT_GT(p.local[4].axis_angle().x, -0.05);  // knees bend the right way
    EXPECT_GT(p.local[5].axis_angle().x, -0.05);
  }
}

TEST(Choreography, SittingOnTheFloorLowersThePelvisWithKneesUp) {
  const Rig rig;
  std::vector<Pose> poses(60, standing_pose(rig, 0, 0, 0));
  sit_on_floor(rig, poses, kFps, {0.0, 1.0, 10, 10}, 0.12);
  const WorldPose w = rig.forward(poses.back());
  EXPECT_NEAR(w.position[0].y, 0.12, 0.02);
  EXPECT_GT(w.position[4].y, w.position[0].y + 0.15);  // knees up
  EXPECT_GT(w.position[4].y, w.position[7].y + 0.15);
  const auto r = measure_plausibility(rig, {poses}, kFps);
  EXPECT_TRUE(r.violations(PlausibilityLimits{}, 0).empty()) << r.violations(PlausibilityLimits{}, 0).front();
}

TEST(Choreography, LookAtTurnsTheFaceTowardsTheTarget) {
  const Rig rig;
  std::vector<Pose> poses(30, standing_pose(rig, 0, 0, 0));
  const Vec3 target{1.0, 1.5, 1.0};  // 45 degrees to the left, at eye height
  look_at(rig, poses, kFps, {0, 0.2, 10, 10}, [&](double) { return target; });
  const WorldPose w = rig.forward(poses.back());
  const Vec3 face = w.rotation[15].rotate({0, 0, 1});
  const Vec3 want = (target - w.position[15]).normalized();
  EXPECT_GT(face.dot(want), std::cos(5 * kPi / 180));
  // Far behind: the turn is capped, the head does not spin round.
  std::vector<Pose> behind(30, standing_pose(rig, 0, 0, 0));
  look_at(rig, behind, kFps, {0, 0.2, 10, 10}, [](double) { return Vec3{0, 1.5, -3}; });
  EXPECT_LE(behind.back().local[15].axis_angle().norm(), 0.61);
  EXPECT_LE(behind.back().local[12].axis_angle().norm(), 0.61);
}

TEST(Choreography, LegReachLiftsBeforeItTravelsAndReachesTheTarget) {
  const Rig rig;
  std::vector<Pose> poses(60, standing_pose(rig, 0, 0, 0));
  const Vec3 ankle0 = rig.forward(poses[0]).position[8];
  const Vec3 target = ankle0 + Vec3{0, 0.25, 0.35};
  leg_reach(rig, poses, kFps, {0.0, 1.0, 1.5, 1.9}, Side::kRight, [&](double) { return target; });
  EXPECT_LT((rig.forward(poses[36]).position[8] - target).norm(), 0.01);
  for (int i = 1; i <= 6; ++i) {  // the first 20% of the weight: straight up
    const Vec3 a = rig.forward(poses[static_cast<size_t>(i)]).position[8];
    EXPECT_LT(std::hypot(a.x - ankle0.x, a.z - ankle0.z), 0.002) << i;
    EXPECT_GE(a.y, ankle0.y);
  }
  // The other foot does not move.
  const Vec3 left0 = rig.forward(poses[0]).position[7];
  EXPECT_LT((rig.forward(poses[36]).position[7] - left0).norm(), 1e-9);
}

TEST(Choreography, IdleMotionIsSmallAndSeeded) {
  const Rig rig;
  std::vector<Pose> a(90, standing_pose(rig, 0, 0, 0)), b = a, c = a;
  idle_motion(a, kFps, 7);
  idle_motion(b, kFps, 7);
  idle_motion(c, kFps, 8);
  double diff = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT(a[i].local[15].axis_angle().norm(), 0.1);
    EXPECT_NEAR(a[i].local[15].w, b[i].local[15].w, 1e-15);
    diff += std::abs(a[i].local[15].w - c[i].local[15].w) + std::abs(a[i].local[9].x - c[i].local[9].x);
  }
  EXPECT_GT(diff, 1e-4);
}

}  // namespace
}  // namespace interact2ar::synth
