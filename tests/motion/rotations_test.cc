// Rotation conversions, against closed forms and each other, in double precision.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>

#include "gradient_check.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar::motion {
namespace {

constexpr double kPi = 3.14159265358979323846;

class Rotations : public ::testing::Test {
 protected:
  at::Generator gen = at::detail::createCPUGenerator(1234);
  // Random axis-angles with angles spread over [0, pi).
  at::Tensor random_axis_angle(int64_t n) {
    const at::Tensor axis = at::randn({n, 3}, gen, at::kDouble);
    const at::Tensor angle = at::rand({n, 1}, gen, at::kDouble) * (kPi - 1e-3);
    return axis / axis.norm(2, -1, true) * angle;
  }
};

void expect_rotation_matrices(const at::Tensor& R) {
  const at::Tensor eye = at::eye(3, R.options()).expand(R.sizes());
  EXPECT_LT((at::matmul(R.transpose(-1, -2), R) - eye).abs().max().item<double>(), 1e-10);
  EXPECT_LT((at::linalg_det(R) - 1).abs().max().item<double>(), 1e-10);
}

TEST_F(Rotations, KnownClosedForms) {
  // 90 degrees about Z maps X to Y.
  const at::Tensor Rz = axis_angle_to_matrix(at::tensor({0.0, 0.0, kPi / 2}, at::kDouble));
  const at::Tensor expected = at::tensor({0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0}, at::kDouble).view({3, 3});
  EXPECT_TRUE(at::allclose(Rz, expected, 1e-12, 1e-12));
  // 180 degrees about X.
  const at::Tensor Rx = axis_angle_to_matrix(at::tensor({kPi, 0.0, 0.0}, at::kDouble));
  EXPECT_TRUE(at::allclose(Rx, at::diag(at::tensor({1.0, -1.0, -1.0}, at::kDouble)), 1e-12, 1e-12));
  // Quaternion of 90 degrees about Y is (cos 45, 0, sin 45, 0).
  const at::Tensor q = axis_angle_to_quaternion(at::tensor({0.0, kPi / 2, 0.0}, at::kDouble));
  EXPECT_TRUE(at::allclose(q, at::tensor({std::sqrt(0.5), 0.0, std::sqrt(0.5), 0.0}, at::kDouble), 1e-12, 1e-12));
  // The identity everywhere.
  EXPECT_TRUE(at::allclose(axis_angle_to_matrix(at::zeros({3}, at::kDouble)), at::eye(3, at::kDouble)));
  EXPECT_TRUE(at::allclose(matrix_to_rot6d(at::eye(3, at::kDouble)),
                           at::tensor({1.0, 0.0, 0.0, 0.0, 1.0, 0.0}, at::kDouble)));
  // axis_rotation agrees with axis-angle for every axis.
  for (int axis = 0; axis < 3; ++axis) {
    at::Tensor aa = at::zeros({3}, at::kDouble);
    aa[axis] = 0.7;
    EXPECT_TRUE(at::allclose(axis_rotation(axis, at::tensor(0.7, at::kDouble)), axis_angle_to_matrix(aa), 1e-12, 1e-12));
  }
}

TEST_F(Rotations, RoundTripsOnRandomRotations) {
  const at::Tensor aa = random_axis_angle(2000);
  const at::Tensor R = axis_angle_to_matrix(aa);
  expect_rotation_matrices(R);
  EXPECT_LT((matrix_to_axis_angle(R) - aa).abs().max().item<double>(), 1e-9);
  EXPECT_LT((quaternion_to_matrix(matrix_to_quaternion(R)) - R).abs().max().item<double>(), 1e-12);
  EXPECT_LT((rot6d_to_matrix(matrix_to_rot6d(R)) - R).abs().max().item<double>(), 1e-12);
  EXPECT_LT((quaternion_to_axis_angle(axis_angle_to_quaternion(aa)) - aa).abs().max().item<double>(), 1e-9);
  EXPECT_LT((quaternion_to_matrix(axis_angle_to_quaternion(aa)) - R).abs().max().item<double>(), 1e-12);
  EXPECT_TRUE((matrix_to_quaternion(R).select(-1, 0) >= 0).all().item<bool>());
}

TEST_F(Rotations, StableNearZeroAndPi) {
  for (double angle : {0.0, 1e-12, 1e-7, 1e-5, 1e-3, kPi - 1e-3, kPi - 1e-7, kPi}) {
    const at::Tensor aa = at::tensor({angle * 0.6, -angle * 0.8, 0.0}, at::kDouble);
    const at::Tensor R = axis_angle_to_matrix(aa);
    expect_rotation_matrices(R.unsqueeze(0));
    const at::Tensor back = matrix_to_axis_angle(R);
    // At exactly pi, axis and -axis are the same rotation.
    const at::Tensor err = at::minimum((back - aa).abs().max(), (back + aa).abs().max());
    EXPECT_LT(err.item<double>(), 1e-6) << "angle " << angle;
    EXPECT_TRUE(at::allclose(axis_angle_to_matrix(back), R, 1e-9, 1e-9)) << "angle " << angle;
  }
  // Float32 stays accurate for small angles (no 1 - cos cancellation).
  const at::Tensor small = at::tensor({1e-3f, 0.0f, 0.0f});
  const at::Tensor Rf = axis_angle_to_matrix(small);
  EXPECT_NEAR(Rf[1][1].item<float>(), std::cos(1e-3), 1e-7);
  EXPECT_NEAR(Rf[2][1].item<float>(), std::sin(1e-3), 1e-9);
}

TEST_F(Rotations, SixDGramSchmidtMapsAnyInputToARotation) {
  const at::Tensor raw = at::randn({500, 6}, gen, at::kDouble) * 3;
  const at::Tensor R = rot6d_to_matrix(raw);
  expect_rotation_matrices(R);
  // The first column is the normalised first half.
  EXPECT_TRUE(at::allclose(R.select(-1, 0), raw.narrow(-1, 0, 3) / raw.narrow(-1, 0, 3).norm(2, -1, true)));
}

TEST_F(Rotations, EulerEveryOrderRoundTripsAndComposesAsBvhReadsIt) {
  const at::Tensor angles = (at::rand({300, 3}, gen, at::kDouble) - 0.5) * at::tensor({2 * kPi, kPi - 0.02, 2 * kPi}, at::kDouble);
  for (const std::string order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const at::Tensor R = euler_to_matrix(angles, order);
    expect_rotation_matrices(R);
    const int a0 = order[0] - 'X', a1 = order[1] - 'X', a2 = order[2] - 'X';
    const at::Tensor manual = at::matmul(at::matmul(axis_rotation(a0, angles.select(-1, 0)), axis_rotation(a1, angles.select(-1, 1))),
                                         axis_rotation(a2, angles.select(-1, 2)));
    EXPECT_TRUE(at::allclose(R, manual, 1e-12, 1e-12)) << order;
    EXPECT_LT((matrix_to_euler(R, order) - angles).abs().max().item<double>(), 1e-8) << order;
    // Gimbal lock: middle angle +-90 degrees; the matrix must still round-trip.
    at::Tensor locked = angles.clone();
    locked.select(-1, 1).fill_(kPi / 2);
    locked.narrow(0, 0, 150).select(-1, 1).fill_(-kPi / 2);
    const at::Tensor RL = euler_to_matrix(locked, order);
    EXPECT_LT((euler_to_matrix(matrix_to_euler(RL, order), order) - RL).abs().max().item<double>(), 1e-6) << order;
  }
  EXPECT_THROW(euler_to_matrix(angles, "XXY"), DataError);
  EXPECT_THROW(euler_to_matrix(angles, "XY"), DataError);
  EXPECT_THROW(matrix_to_euler(at::eye(3, at::kDouble), "ABC"), DataError);
}

TEST_F(Rotations, GradientsMatchFiniteDifferences) {
  const at::Tensor aa = random_axis_angle(4);
  testing::expect_gradient_matches([](const at::Tensor& x) { return axis_angle_to_matrix(x); }, aa);
  testing::expect_gradient_matches([](const at::Tensor& x) { return axis_angle_to_matrix(x); },
                                   at::tensor({1e-6, -2e-6, 5e-7}, at::kDouble).view({1, 3}));
  testing::expect_gradient_matches([](const at::Tensor& x) { return matrix_to_axis_angle(axis_angle_to_matrix(x)); }, aa);
  testing::expect_gradient_matches([](const at::Tensor& x) { return rot6d_to_matrix(x); }, at::randn({3, 6}, gen, at::kDouble));
  testing::expect_gradient_matches([](const at::Tensor& x) { return quaternion_to_matrix(x); }, at::randn({3, 4}, gen, at::kDouble));
  testing::expect_gradient_matches([](const at::Tensor& x) { return euler_to_matrix(x, "ZXY"); }, at::randn({3, 3}, gen, at::kDouble));
  testing::expect_gradient_matches([](const at::Tensor& x) { return quaternion_to_axis_angle(x); },
                                   axis_angle_to_quaternion(aa));
}

}  // namespace
}  // namespace interact2ar::motion
