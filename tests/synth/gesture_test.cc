// Reach gestures: hands arrive at points of the partner's body, hold (and oscillate), return.
#include <gtest/gtest.h>

#include "interact2ar/errors.h"
#include "interact2ar/synth/gait.h"
#include "interact2ar/synth/gesture.h"

namespace interact2ar::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFps = 120.0;
constexpr int64_t kRightWrist = 21, kRightShoulder = 17, kSpine3 = 9;

TEST(Gesture, BodyFrameAndBodyPointsFollowTheHeading) {
  const Rig rig;
  const WorldPose facing_x = rig.forward(standing_pose(rig, 0, 0, kPi / 2));
  const BodyFrame f = body_frame(facing_x);
  EXPECT_NEAR(f.forward.x, 1.0, 1e-9);
  EXPECT_NEAR(f.left.z, -1.0, 1e-9);  // facing +X, the body's left is -Z
  const Vec3 p = body_point(facing_x, 0, {0, 0, 0.5});
  EXPECT_NEAR(p.x - facing_x.position[0].x, 0.5, 1e-9);
}

TEST(Gesture, HandshakeHandsMeetShakeAndReturn) {
  const Rig rig;
  const size_t frames = static_cast<size_t>(3.0 * kFps);
  // 0.6 m apart: SMPL-X arms are short (about 0.52 m shoulder to wrist).
  std::vector<Pose> a(frames, standing_pose(rig, 0, -0.3, 0)), b(frames, standing_pose(rig, 0, 0.3, kPi));
  const WorldPose wa = rig.forward(a[0]), wb = rig.forward(b[0]);
  // The meeting point: between the two right shoulders, at 1.1 m height; each palm 2 cm short of it.
  const Vec3 shoulders_mid = (wa.position[kRightShoulder] + wb.position[kRightShoulder]) * 0.5;
  const Vec3 meet{shoulders_mid.x, 1.1, shoulders_mid.z};
  Reach r;
  r.start = 0.3, r.arrive = 0.9, r.leave = 2.0, r.end = 2.6;
  r.oscillation_amplitude = 0.03;
  r.shape_contact = hand_shape("grasp");
  r.target = [&](double) { return meet + body_frame(wa).forward * -0.02; };
  EXPECT_EQ(apply_reach(rig, a, r, kFps), 0.0);
  r.target = [&](double) { return meet + body_frame(wb).forward * -0.02; };
  EXPECT_EQ(apply_reach(rig, b, r, kFps), 0.0);
  double lowest = 1e9, highest = -1e9;
  for (size_t i = static_cast<size_t>(0.9 * kFps); i <= static_cast<size_t>(2.0 * kFps); ++i) {
    const Vec3 ha = rig.forward(a[i]).position[kRightWrist], hb = rig.forward(b[i]).position[kRightWrist];
    EXPECT_LT((ha - hb).norm(), 0.06) << "frame " << i;
    lowest = std::min(lowest, ha.y);
    highest = std::max(highest, ha.y);
  }
  EXPECT_NEAR(highest - lowest, 0.06, 0.01);  // the shake: +-3 cm
  // Before the start and after the end the arm is where it was.
  EXPECT_LT((rig.forward(a[0]).position[kRightWrist] - wa.position[kRightWrist]).norm(), 1e-12);
  EXPECT_LT((rig.forward(a[frames - 1]).position[kRightWrist] - wa.position[kRightWrist]).norm(), 1e-9);
}

TEST(Gesture, PatOnTheBackFollowsThePartnersBodyAsItMoves) {
  const Rig rig;
  GaitOptions slow;
  slow.speed = 0.4;
  // The partner shifts 10 cm forward (one slow step) while being patted from behind.
  std::vector<Pose> partner = walk(rig, 0, 0.42, 0, 0, 0.52, 0, slow, kFps);
  while (partner.size() < static_cast<size_t>(2.0 * kFps)) partner.push_back(partner.back());
  std::vector<Pose> actor(partner.size(), standing_pose(rig, 0.1, 0, 0));
  const double duration = static_cast<double>(partner.size()) / kFps;
  Reach r;
  r.start = 0.0, r.arrive = 0.3, r.leave = duration * 0.6, r.end = duration * 0.8;
  r.oscillation_amplitude = 0.04;
  r.oscillation_axis = {0, 0, 1};
  r.target = [&](double t) {
    const size_t i = std::min(partner.size() - 1, static_cast<size_t>(std::lround(t * kFps)));
    return body_point(rig.forward(partner[i]), kSpine3, {0, 0.05, -0.16});
  };
  const double miss = apply_reach(rig, actor, r, kFps);
  EXPECT_LT(miss, 0.01);
  for (size_t i = static_cast<size_t>(0.3 * kFps); i < static_cast<size_t>(r.leave * kFps); ++i) {
    const Vec3 back = body_point(rig.forward(partner[i]), kSpine3, {0, 0.05, -0.16});
    const double d = (rig.forward(actor[i]).position[kRightWrist] - back).norm();
    EXPECT_LT(d, 0.04 + 0.011) << "frame " << i;  // the pat's amplitude plus what the arm cannot reach
  }
}

TEST(Gesture, MotionIsSmoothAndBadTimingIsRejected) {
  const Rig rig;
  std::vector<Pose> a(static_cast<size_t>(2 * kFps), standing_pose(rig, 0, 0, 0));
  Reach r;
  r.start = 0.2, r.arrive = 0.7, r.leave = 1.2, r.end = 1.8;
  r.target = [&](double) { return Vec3{-0.3, 1.5, 0.4}; };  // raise the right hand (a wave)
  r.oscillation_amplitude = 0.08;
  r.oscillation_axis = {1, 0, 0};
  apply_reach(rig, a, r, kFps);
  for (size_t i = 1; i < a.size(); ++i) {
    const double v = (rig.forward(a[i]).position[kRightWrist] - rig.forward(a[i - 1]).position[kRightWrist]).norm() * kFps;
    EXPECT_LT(v, 3.0) << "frame " << i;
  }
  r.arrive = 0.1;
  EXPECT_THROW(apply_reach(rig, a, r, kFps), DataError);
}

}  // namespace
}  // namespace interact2ar::synth
