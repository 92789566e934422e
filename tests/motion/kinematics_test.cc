// Forward kinematics against hand computations on the rest skeleton.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "gradient_check.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar::motion {
namespace {

// Representation with every rotation the identity and root translation r.
at::Tensor rest_pose(int64_t B, int64_t T, int64_t P, const at::Tensor& r) {
  const at::Tensor identity6 = at::tensor({1.0, 0.0, 0.0, 0.0, 1.0, 0.0}, at::kDouble);
  return assemble(r.expand({B, T, P, 3}), identity6.expand({B, T, P, 6}),
                  identity6.expand({B, T, P, kBodyJoints, 6}), identity6.expand({B, T, P, kHandJoints, 6}));
}

// Representation from axis-angles: root [.., 3], body [.., 21, 3], hands [.., 30, 3].
at::Tensor from_axis_angles(const at::Tensor& r, const at::Tensor& root, const at::Tensor& body, const at::Tensor& hands) {
  return assemble(r, axis_angle_to_rot6d(root), axis_angle_to_rot6d(body), axis_angle_to_rot6d(hands));
}

const Skeleton& skel() { return smplx_skeleton(); }

TEST(Skeleton, LoadsTheShippedSmplxSkeleton) {
  EXPECT_EQ(skel().joint_names.size(), 55u);
  EXPECT_EQ(skel().index("left_wrist"), 20);
  EXPECT_EQ(skel().group("body22").size(), 22u);
  EXPECT_EQ(skel().group("hands").size(), 30u);
  EXPECT_EQ(skel().group("feet"), (std::vector<int64_t>{7, 8, 10, 11}));
  EXPECT_THROW(skel().index("tail"), DataError);
}

TEST(Kinematics, ZeroPoseIsTheRestSkeletonShiftedByTheTranslation) {
  const at::Tensor r = at::tensor({0.5, 0.1, -2.0}, at::kDouble);
  const KinematicsResult fk = forward_kinematics(rest_pose(2, 3, 2, r));
  ASSERT_EQ(fk.positions.sizes(), (at::IntArrayRef{2, 3, 2, 55, 3}));
  ASSERT_EQ(fk.rotations.sizes(), (at::IntArrayRef{2, 3, 2, 55, 3, 3}));
  EXPECT_TRUE(at::allclose(fk.positions, (skel().rest + r).expand({2, 3, 2, 55, 3}), 1e-12, 1e-12));
}

TEST(Kinematics, BoneLengthsArePreservedForRandomPoses) {
  at::Generator gen = at::detail::createCPUGenerator(5);
  const at::Tensor x = from_axis_angles(at::randn({4, 5, 2, 3}, gen, at::kDouble), at::randn({4, 5, 2, 3}, gen, at::kDouble),
                                        at::randn({4, 5, 2, 21, 3}, gen, at::kDouble), at::randn({4, 5, 2, 30, 3}, gen, at::kDouble));
  const at::Tensor p = forward_kinematics(x).positions;
  const at::Tensor rest_lengths = skel().offsets().narrow(0, 1, 54).norm(2, -1);
  for (int64_t j = 1; j < 55; ++j) {
    const at::Tensor bone = (p.select(-2, j) - p.select(-2, skel().parents[static_cast<size_t>(j)])).norm(2, -1);
    EXPECT_LT((bone - rest_lengths[j - 1]).abs().max().item<double>(), 1e-10) << skel().joint_names[static_cast<size_t>(j)];
  }
}

TEST(Kinematics, OneElbowRotationMovesExactlyItsDescendantsAsComputedByHand) {
  const int64_t elbow = skel().index("left_elbow");
  at::Tensor body = at::zeros({1, 1, 1, 21, 3}, at::kDouble);
  const double angle = 1.2;
  body[0][0][0][elbow - 1][1] = angle;  // body joint i is SMPL-X joint i + 1
  const at::Tensor x = from_axis_angles(at::zeros({1, 1, 1, 3}, at::kDouble), at::zeros({1, 1, 1, 3}, at::kDouble), body,
                                        at::zeros({1, 1, 1, 30, 3}, at::kDouble));
  const at::Tensor p = forward_kinematics(x).positions.view({55, 3});
  const at::Tensor rest = skel().rest;
  // Rotation about Y by `angle`, written out.
  const double c = std::cos(angle), s = std::sin(angle);
  const at::Tensor Ry = at::tensor({c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c}, at::kDouble).view({3, 3});
  std::vector<bool> below(55, false);
  for (int64_t j = 0; j < 55; ++j) {
    const int64_t parent = skel().parents[static_cast<size_t>(j)];
    below[static_cast<size_t>(j)] = parent >= 0 && (parent == elbow || below[static_cast<size_t>(parent)]);
  }
  int moved = 0;
  for (int64_t j = 0; j < 55; ++j) {
    at::Tensor expected = rest[j];
    if (below[static_cast<size_t>(j)]) {
      expected = rest[elbow] + at::matmul(Ry, rest[j] - rest[elbow]);
      ++moved;
    }
    EXPECT_TRUE(at::allclose(p[j], expected, 1e-12, 1e-12)) << skel().joint_names[static_cast<size_t>(j)];
  }
  EXPECT_EQ(moved, 16);  // left_wrist and the 15 left-hand joints
}

TEST(Kinematics, RootRotatesAboutItsOwnRestLocation) {
  const at::Tensor r = at::tensor({1.0, 0.0, 2.0}, at::kDouble).view({1, 1, 1, 3});
  const at::Tensor root = at::tensor({0.0, 1.0, 0.0}, at::kDouble).view({1, 1, 1, 3});
  const at::Tensor x = from_axis_angles(r, root, at::zeros({1, 1, 1, 21, 3}, at::kDouble), at::zeros({1, 1, 1, 30, 3}, at::kDouble));
  const at::Tensor p = forward_kinematics(x).positions.view({55, 3});
  const at::Tensor R = axis_angle_to_matrix(at::tensor({0.0, 1.0, 0.0}, at::kDouble));
  const at::Tensor rest = skel().rest;
  const at::Tensor expected = r.view({1, 3}) + rest[0] + at::matmul(rest - rest[0], R.transpose(0, 1));
  EXPECT_TRUE(at::allclose(p, expected, 1e-12, 1e-12));
}

TEST(Kinematics, GradientsFlowToTheRepresentation) {
  at::Generator gen = at::detail::createCPUGenerator(8);
  const at::Tensor x = from_axis_angles(at::randn({1, 1, 2, 3}, gen, at::kDouble), at::randn({1, 1, 2, 3}, gen, at::kDouble) * 0.5,
                                        at::randn({1, 1, 2, 21, 3}, gen, at::kDouble) * 0.5,
                                        at::randn({1, 1, 2, 30, 3}, gen, at::kDouble) * 0.5);
  testing::expect_gradient_matches([](const at::Tensor& v) { return forward_kinematics(v).positions; }, x);
}

TEST(Kinematics, RejectsWrongShapes) {
  EXPECT_THROW(forward_kinematics(at::zeros({2, 3, 2, 314})), DataError);
  EXPECT_THROW(check_representation(at::zeros({3, 2, 315}), "x"), DataError);
}

}  // namespace
}  // namespace interact2ar::motion
