// Batched, differentiable forward kinematics of the representation.
//
// For person motion x [B, T, P, 315] (representation.h):
//   local rotations: joint 0 from phi, joints 1..21 from theta_body, 25..54 from theta_hands,
//                    jaw and eyes (22..24) identity;
//   global rotation  G_j = G_parent(j) R_j,   G_0 = R_0;
//   position         p_0 = r + rest_0 (the root rotates about its own rest location),
//                    p_j = p_parent(j) + G_parent(j) (rest_j - rest_parent(j)).
// Everything is built from differentiable ATen ops: gradients flow to x.
#pragma once

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::motion {

struct INTERACT2AR_API KinematicsResult {
  at::Tensor positions;  // [..., 55, 3] global joint positions, metres
  at::Tensor rotations;  // [..., 55, 3, 3] global joint rotations
};

// x: [..., 315] (any leading shape, typically [B, T, P, 315]); dtype float or double.
INTERACT2AR_API KinematicsResult forward_kinematics(const at::Tensor& x, const Skeleton& skeleton = smplx_skeleton());

// Same from local rotation matrices [..., 55, 3, 3] and root translation [..., 3].
INTERACT2AR_API KinematicsResult forward_kinematics_local(const at::Tensor& local_rotations,
                                                          const at::Tensor& translation,
                                                          const Skeleton& skeleton = smplx_skeleton());

// Local rotations [..., 55, 3, 3] of a representation (jaw and eyes identity).
INTERACT2AR_API at::Tensor local_rotations(const at::Tensor& x);

}  // namespace interact2ar::motion
