// The per-person motion representation, defined once.
//
// Each frame of each person is x = (r, phi, theta_body, theta_hands), 315 values:
//
//   offset  size  part
//        0     3  r            root translation (metres, world frame, Y up)
//        3     6  phi          root orientation, 6D (first two columns of the rotation matrix)
//        9   126  theta_body   21 body joints (SMPL-X joints 1..21), 6D each
//      135   180  theta_hands  30 hand joints (SMPL-X joints 25..39 left, 40..54 right), 6D each
//
// Tensors are [B, T, P, 315]: batch, frames, persons (2 for dyads, more allowed), features.
// The model's heads split it as trajectory = r + phi (9), body (126), hands (180). Jaw and eyes
// (SMPL-X joints 22..24) are not represented: they stay at rest.
#pragma once

#include <cstdint>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

inline constexpr int64_t kRotationDim = 6;
inline constexpr int64_t kBodyJoints = 21;
inline constexpr int64_t kHandJoints = 30;

inline constexpr int64_t kTranslationOffset = 0, kTranslationSize = 3;
inline constexpr int64_t kRootOffset = 3, kRootSize = kRotationDim;
inline constexpr int64_t kBodyOffset = 9, kBodySize = kBodyJoints * kRotationDim;
inline constexpr int64_t kHandsOffset = kBodyOffset + kBodySize, kHandsSize = kHandJoints * kRotationDim;
inline constexpr int64_t kFeatures = kHandsOffset + kHandsSize;  // 315
inline constexpr int64_t kTrajectoryOffset = 0, kTrajectorySize = kTranslationSize + kRootSize;  // 9

static_assert(kFeatures == 315, "the representation has 315 values per person and frame");

// Views of the last dimension of a [..., 315] tensor (no copies).
INTERACT2AR_API at::Tensor translation(const at::Tensor& x);  // [..., 3]
INTERACT2AR_API at::Tensor root_6d(const at::Tensor& x);      // [..., 6]
INTERACT2AR_API at::Tensor trajectory(const at::Tensor& x);   // [..., 9]   r + phi
INTERACT2AR_API at::Tensor body_6d(const at::Tensor& x);      // [..., 21, 6]
INTERACT2AR_API at::Tensor hands_6d(const at::Tensor& x);     // [..., 30, 6]

// Joins parts back: translation [..., 3], root [..., 6], body [..., 21, 6], hands [..., 30, 6].
INTERACT2AR_API at::Tensor assemble(const at::Tensor& translation, const at::Tensor& root_6d,
                                    const at::Tensor& body_6d, const at::Tensor& hands_6d);

// Throws DataError unless x is [B, T, P, 315] with P >= 1 (names `what` in the message).
INTERACT2AR_API void check_representation(const at::Tensor& x, const char* what);

}  // namespace interact2ar::motion
