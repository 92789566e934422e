// motion/ground_frame.h: the reference person ends at the origin facing +Z, every joint of every
// person moves rigidly (distances and heights kept), and the way back restores the motion.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/errors.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar::motion {
namespace {

// K samples of T frames of P people with random root placements, headings and body poses.
at::Tensor random_motion(int64_t K, int64_t T, int64_t P) {
  at::manual_seed(7);
  const at::Tensor r = at::rand({K, T, P, 3}, at::kDouble) * 4.0 - 2.0;
  const at::Tensor root = axis_angle_to_rot6d(at::randn({K, T, P, 3}, at::kDouble));
  const at::Tensor body = axis_angle_to_rot6d(at::randn({K, T, P, 21, 3}, at::kDouble) * 0.3);
  const at::Tensor hands = axis_angle_to_rot6d(at::randn({K, T, P, 30, 3}, at::kDouble) * 0.3);
  return assemble(r, root, body, hands);
}

TEST(GroundFrame, ReferencePersonEndsAtTheOriginFacingPlusZ) {
  const at::Tensor x = random_motion(3, 5, 2);
  const GroundFrame f = ground_frame_of(x.select(1, 2), 1);  // person 2's third frame
  const at::Tensor y = to_ground_frame(x, f);
  const at::Tensor joints = forward_kinematics(y).positions;  // [K, T, P, 55, 3]
  const at::Tensor pelvis = joints.select(1, 2).select(1, 1).select(1, 0);  // [K, 3]
  EXPECT_LT(pelvis.select(1, 0).abs().max().item<double>(), 1e-9);
  EXPECT_LT(pelvis.select(1, 2).abs().max().item<double>(), 1e-9);
  const at::Tensor forward = rot6d_to_matrix(root_6d(y.select(1, 2).select(1, 1))).select(-1, 2);  // [K, 3]
  EXPECT_LT(forward.select(1, 0).abs().max().item<double>(), 1e-9);
  EXPECT_TRUE((forward.select(1, 2) > 0).all().item<bool>());
  EXPECT_LT(ground_frame_of(y.select(1, 2), 1).yaw.abs().max().item<double>(), 1e-9);
}

TEST(GroundFrame, EveryJointMovesRigidlyAndKeepsItsHeight) {
  const at::Tensor x = random_motion(2, 4, 3);
  const at::Tensor y = to_ground_frame(x, ground_frame_of(x.select(1, 0)));
  const at::Tensor a = forward_kinematics(x).positions.reshape({2, -1, 3});
  const at::Tensor b = forward_kinematics(y).positions.reshape({2, -1, 3});
  // Across frames and people (to the float precision of the skeleton's rest offsets).
  EXPECT_LT((at::cdist(a, a) - at::cdist(b, b)).abs().max().item<double>(), 1e-6);
  EXPECT_LT((a.select(-1, 1) - b.select(-1, 1)).abs().max().item<double>(), 1e-6);
  EXPECT_GT((a - b).abs().max().item<double>(), 0.1);  // it did move them
  // Only the root changes: body and hand rotations are the same numbers.
  EXPECT_TRUE(at::equal(y.narrow(-1, kBodyOffset, kFeatures - kBodyOffset), x.narrow(-1, kBodyOffset, kFeatures - kBodyOffset)));
}

TEST(GroundFrame, FromUndoesTo) {
  const at::Tensor x = random_motion(4, 6, 2);
  const GroundFrame f = ground_frame_of(x.select(1, 5));
  EXPECT_LT((from_ground_frame(to_ground_frame(x, f), f) - x).abs().max().item<double>(), 1e-9);
  const at::Tensor xf = x.to(at::kFloat);  // and in float, as training uses it
  EXPECT_LT((from_ground_frame(to_ground_frame(xf, f), f) - xf).abs().max().item<double>(), 1e-4);
}

TEST(GroundFrame, RejectsShapesThatDoNotFit) {
  const at::Tensor x = random_motion(2, 3, 2);
  EXPECT_THROW(ground_frame_of(x), DataError);               // a motion, not one frame per sample
  EXPECT_THROW(ground_frame_of(x.select(1, 0), 2), DataError);  // no third person
  const GroundFrame f = ground_frame_of(x.select(1, 0));
  EXPECT_THROW(to_ground_frame(x.narrow(0, 0, 1), f), DataError);  // two frames for one sample
  EXPECT_THROW(from_ground_frame(x.narrow(-1, 0, 9), f), DataError);
}

}  // namespace
}  // namespace interact2ar::motion
