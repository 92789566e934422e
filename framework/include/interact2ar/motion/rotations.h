// Batched, differentiable rotation conversions.
//
// Every function works on any leading batch shape ("..."), in float or double, and is built from
// differentiable ATen operations, with Taylor expansions near the singular points (angle 0 for
// axis-angle, angle pi for the matrix -> axis-angle direction via quaternions), so values and
// gradients stay finite. Conventions:
//   - matrices act on column vectors: v_world = R v_local;
//   - axis-angle is axis * angle (radians), as in SMPL-X / Inter-X;
//   - quaternions are (w, x, y, z), unit norm; outputs have w >= 0;
//   - 6D is the first two columns of the matrix, [c0 (3), c1 (3)] (Zhou et al. 2019); back by
//     Gram-Schmidt, so any 6D with independent halves maps to a rotation;
//   - Euler angles follow BVH: order "ZXY" means the channels Zrotation Xrotation Yrotation and
//     R = Rz(a0) * Rx(a1) * Ry(a2), angles in radians. The six Tait-Bryan orders are supported.
#pragma once

#include <string>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

INTERACT2AR_API at::Tensor axis_angle_to_matrix(const at::Tensor& axis_angle);   // [...,3] -> [...,3,3]
INTERACT2AR_API at::Tensor matrix_to_axis_angle(const at::Tensor& matrix);       // [...,3,3] -> [...,3]
INTERACT2AR_API at::Tensor matrix_to_quaternion(const at::Tensor& matrix);       // [...,3,3] -> [...,4]
INTERACT2AR_API at::Tensor quaternion_to_matrix(const at::Tensor& quaternion);   // [...,4] -> [...,3,3]
INTERACT2AR_API at::Tensor axis_angle_to_quaternion(const at::Tensor& axis_angle);
INTERACT2AR_API at::Tensor quaternion_to_axis_angle(const at::Tensor& quaternion);
INTERACT2AR_API at::Tensor matrix_to_rot6d(const at::Tensor& matrix);            // [...,3,3] -> [...,6]
INTERACT2AR_API at::Tensor rot6d_to_matrix(const at::Tensor& rot6d);             // [...,6] -> [...,3,3]
INTERACT2AR_API at::Tensor axis_angle_to_rot6d(const at::Tensor& axis_angle);
INTERACT2AR_API at::Tensor rot6d_to_axis_angle(const at::Tensor& rot6d);

// `order`: three distinct letters of X, Y, Z (case-insensitive). DataError otherwise.
INTERACT2AR_API at::Tensor euler_to_matrix(const at::Tensor& angles, const std::string& order);
// At gimbal lock (middle angle +-90 degrees) the last angle is set to 0; the matrix round-trips.
INTERACT2AR_API at::Tensor matrix_to_euler(const at::Tensor& matrix, const std::string& order);

// Rotation about one axis (0 = X, 1 = Y, 2 = Z) by `angle` [...] -> [...,3,3].
INTERACT2AR_API at::Tensor axis_rotation(int axis, const at::Tensor& angle);

}  // namespace interact2ar::motion
