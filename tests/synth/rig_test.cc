// The synthetic-data rig: FK agrees with the tensor FK, IK reaches targets and bends towards its
// pole, hand shapes close the fingers they should.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <random>

#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/synth/hand_shapes.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {
namespace {

constexpr int64_t kLeftShoulder = 16, kLeftElbow = 18, kLeftWrist = 20;
constexpr int64_t kRightHip = 2, kRightKnee = 5, kRightAnkle = 8;

Pose random_pose(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0.0, scale);
  Pose p;
  for (auto& q : p.local) q = Quat::from_axis_angle({n(rng), n(rng), n(rng)});
  p.trans = {n(rng), 1.0 + n(rng), n(rng)};
  return p;
}

// The same pose as a representation [1, 1, 1, 315] for motion::forward_kinematics.
at::Tensor as_representation(const Pose& p) {
  std::vector<double> aa;
  for (int64_t j = 0; j < 55; ++j) {
    if (j >= 22 && j <= 24) continue;
    const Vec3 v = p.local[static_cast<size_t>(j)].axis_angle();
    aa.insert(aa.end(), {v.x, v.y, v.z});
  }
  const at::Tensor r6 = motion::axis_angle_to_rot6d(at::tensor(aa, at::kDouble).view({52, 3}));
  return motion::assemble(at::tensor({p.trans.x, p.trans.y, p.trans.z}, at::kDouble), r6[0], r6.narrow(0, 1, 21),
                          r6.narrow(0, 22, 30))
      .view({1, 1, 1, 315});
}

TEST(Rig, ForwardAgreesWithTheTensorForwardKinematics) {
  std::mt19937 rng(1);
  const Rig rig;
  for (int i = 0; i < 5; ++i) {
    Pose p = random_pose(rng, 0.5);
    for (int64_t j = 22; j <= 24; ++j) p.local[static_cast<size_t>(j)] = Quat{};
    const WorldPose w = rig.forward(p);
    const at::Tensor fk = motion::forward_kinematics(as_representation(p)).positions.view({55, 3});
    for (int64_t j = 0; j < 55; ++j) {
      const Vec3& q = w.position[static_cast<size_t>(j)];
      EXPECT_NEAR(q.x, fk[j][0].item<double>(), 1e-9);
      EXPECT_NEAR(q.y, fk[j][1].item<double>(), 1e-9);
      EXPECT_NEAR(q.z, fk[j][2].item<double>(), 1e-9);
    }
  }
}

TEST(Rig, QuaternionHelpers) {
  const Quat q = Quat::between({1, 0, 0}, {0, 1, 0});
  const Vec3 v = q.rotate({1, 0, 0});
  EXPECT_NEAR(v.y, 1.0, 1e-12);
  const Vec3 back = Quat::between({0, 0, 1}, {0, 0, -1}).rotate({0, 0, 1});
  EXPECT_NEAR(back.z, -1.0, 1e-12);
  const Vec3 aa = Quat::from_axis_angle({0.3, -0.2, 0.5}).axis_angle();
  EXPECT_NEAR(aa.x, 0.3, 1e-12);
  EXPECT_NEAR(aa.z, 0.5, 1e-12);
  const Quat half = nlerp(Quat{}, Quat::about({0, 1, 0}, 1.0), 0.5);
  EXPECT_NEAR(half.axis_angle().y, 0.5, 1e-2);
}

TEST(Rig, TwoBoneIkReachesTargetsBendsTowardsThePoleAndKeepsBoneLengths) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Rig rig;
  int solved = 0;
  for (int i = 0; i < 200; ++i) {
    Pose p = random_pose(rng, 0.3);
    const WorldPose before = rig.forward(p);
    const Vec3 A = before.position[kLeftShoulder];
    const double reach = rig.bone_length(kLeftElbow) + rig.bone_length(kLeftWrist);
    Vec3 dir = Vec3{u(rng), u(rng), u(rng)}.normalized();
    const Vec3 target = A + dir * (reach * (0.2 + 0.76 * (u(rng) * 0.5 + 0.5)));  // within the hard 97%
    const Vec3 pole = A + Vec3{0, -1, -1} * 0.5;
    const double left = rig.solve_two_bone(p, kLeftShoulder, kLeftElbow, kLeftWrist, target, pole);
    const WorldPose w = rig.forward(p);
    EXPECT_EQ(left, 0.0);
    EXPECT_LT((w.position[kLeftWrist] - target).norm(), 1e-6) << i;
    EXPECT_NEAR((w.position[kLeftElbow] - w.position[kLeftShoulder]).norm(), rig.bone_length(kLeftElbow), 1e-9);
    EXPECT_NEAR((w.position[kLeftWrist] - w.position[kLeftElbow]).norm(), rig.bone_length(kLeftWrist), 1e-9);
    // The shoulder did not move, and the elbow lies on the pole's side of the shoulder-target line.
    EXPECT_LT((w.position[kLeftShoulder] - A).norm(), 1e-12);
    const Vec3 axis = (target - A).normalized();
    const Vec3 bend = (w.position[kLeftElbow] - A) - axis * (w.position[kLeftElbow] - A).dot(axis);
    const Vec3 pole_side = (pole - A) - axis * (pole - A).dot(axis);
    if (pole_side.norm() > 1e-3 && bend.norm() > 1e-3) {
      EXPECT_GT(bend.dot(pole_side), 0.0) << i;
      ++solved;
    }
  }
  EXPECT_GT(solved, 150);
}

TEST(Rig, OutOfReachTargetsStretchTheChainTowardsThem) {
  const Rig rig;
  Pose p;
  const WorldPose w0 = rig.forward(p);
  const Vec3 hip = w0.position[kRightHip];
  const Vec3 target = hip + Vec3{0.3, -5.0, 0.4};
  const double left = rig.solve_two_bone(p, kRightHip, kRightKnee, kRightAnkle, target, hip + Vec3{0, -0.4, 1});
  const double reach = rig.bone_length(kRightKnee) + rig.bone_length(kRightAnkle);
  EXPECT_NEAR(left, (target - hip).norm() - reach, 1e-6);  // soft reach converges to full extension
  const WorldPose w = rig.forward(p);
  const Vec3 ankle_dir = (w.position[kRightAnkle] - hip).normalized(), want = (target - hip).normalized();
  EXPECT_GT(ankle_dir.dot(want), 1.0 - 1e-6);
  EXPECT_THROW(rig.solve_two_bone(p, kRightHip, kRightAnkle, kRightKnee, target, target), DataError);
}

TEST(Rig, KneeBendsForwardWithAPoleInFront) {
  const Rig rig;
  Pose p;
  const WorldPose w0 = rig.forward(p);
  const Vec3 target = w0.position[kRightAnkle] + Vec3{0, 0.25, 0.05};  // foot lifted: the knee must bend
  rig.solve_two_bone(p, kRightHip, kRightKnee, kRightAnkle, target, w0.position[kRightKnee] + Vec3{0, 0, 1});
  const WorldPose w = rig.forward(p);
  EXPECT_GT(w.position[kRightKnee].z, w0.position[kRightKnee].z + 0.05);
}

TEST(Rig, AimPointsABoneAtATarget) {
  const Rig rig;
  Pose p;
  const int64_t neck = 12, head = 15;
  const WorldPose w0 = rig.forward(p);
  const Vec3 target = w0.position[neck] + Vec3{0.3, 0.5, 0.4};
  rig.aim(p, neck, head, target);
  const WorldPose w = rig.forward(p);
  EXPECT_GT((w.position[head] - w.position[neck]).normalized().dot((target - w.position[neck]).normalized()), 1 - 1e-9);
}

// Distance of each fingertip (third joint) from the wrist, thumb first.
std::array<double, 5> tip_distances(const Rig& rig, const HandShape& shape, Side side) {
  Pose p;
  apply_hand_shape(rig, p, side, shape);
  const WorldPose w = rig.forward(p);
  const int64_t wrist = side == Side::kLeft ? 20 : 21, offset = side == Side::kLeft ? 0 : 15;
  const int64_t tips[5] = {39, 27, 30, 36, 33};
  std::array<double, 5> d{};
  for (size_t f = 0; f < 5; ++f) d[f] = (w.position[static_cast<size_t>(tips[f] + offset)] - w.position[static_cast<size_t>(wrist)]).norm();
  return d;
}

TEST(HandShapes, FistPointAndThumbUpCloseTheRightFingersOnBothHands) {
  const Rig rig;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const auto open = tip_distances(rig, hand_shape("open"), side);
    const auto fist = tip_distances(rig, hand_shape("fist"), side);
    const auto point = tip_distances(rig, hand_shape("point"), side);
    const auto thumb = tip_distances(rig, hand_shape("thumb_up"), side);
    for (size_t f = 1; f < 5; ++f) EXPECT_LT(fist[f], 0.75 * open[f]) << "finger " << f;
    EXPECT_NEAR(point[1], open[1], 1e-9);            // index stays straight
    for (size_t f = 2; f < 5; ++f) EXPECT_LT(point[f], 0.75 * open[f]);
    EXPECT_NEAR(thumb[0], open[0], 1e-9);            // thumb stays up
    for (size_t f = 1; f < 5; ++f) EXPECT_LT(thumb[f], 0.75 * open[f]);
    const auto half = tip_distances(rig, blend(hand_shape("open"), hand_shape("fist"), 0.5), side);
    EXPECT_LT(half[2], open[2]);
    EXPECT_GT(half[2], fist[2]);
  }
}

TEST(HandShapes, FingersCloseTowardsThePalmNotTheBackOfTheHand) {
  const Rig rig;
  for (Side side : {Side::kLeft, Side::kRight}) {
    Pose p;
    apply_hand_shape(rig, p, side, hand_shape("fist"));
    const WorldPose w = rig.forward(p);
    const int64_t middle_tip = side == Side::kLeft ? 30 : 45, wrist = side == Side::kLeft ? 20 : 21;
    EXPECT_LT(w.position[static_cast<size_t>(middle_tip)].y, w.position[static_cast<size_t>(wrist)].y);  // palms face down
  }
}

TEST(HandShapes, UnknownNamesSuggestTheNearest) {
  try {
    hand_shape("fsit");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'fist'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(hand_shape_names().size(), 10u);
}

}  // namespace
}  // namespace interact2ar::synth
