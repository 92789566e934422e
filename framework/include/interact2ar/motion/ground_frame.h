// Ground frames: the rigid motions of the floor plane (a turn about the vertical axis and a
// horizontal shift) that put one person's pelvis at the origin, facing +Z.
//
// Training crops and autoregressive windows are expressed in such a frame (InterGen does the
// same after cropping): where in the room a crop was taken, and which way its people faced, is
// then not something the model has to learn or guess. A crop is put in the frame of P1's first
// frame; a window in the frame of P1's last frame before it (the last frame its memory can see),
// so that generated windows are turned back into the world with the same transform.
//
// Heading: the root's +Z axis projected on the floor. Height (Y) is never changed.
#pragma once

#include <cstdint>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

struct INTERACT2AR_API GroundFrame {
  at::Tensor yaw;     // [K] heading of the reference person (radians, 0 = facing +Z)
  at::Tensor origin;  // [K, 2] x and z of the reference person's pelvis
};

// The frame in which person `person` of `frames` [K, P, 315] (one frame per sample, world units)
// stands at the origin facing +Z.
INTERACT2AR_API GroundFrame ground_frame_of(const at::Tensor& frames, int64_t person = 0);

// `motion` [K, T, P, 315] (world units) expressed in `frame`, and back: every person's root
// translation and orientation turned by -yaw about the vertical through `origin` (the pelvis,
// trans + the rest offset of the root, is what turns), then shifted so `origin` is at 0.
INTERACT2AR_API at::Tensor to_ground_frame(const at::Tensor& motion, const GroundFrame& frame);
INTERACT2AR_API at::Tensor from_ground_frame(const at::Tensor& motion, const GroundFrame& frame);

// `motion` [K, T, P, 315] (world units), each sample in the ground frame of person `person`'s
// first frame: the one frame in which evaluation puts every set (real, ground truth, generated),
// so that where a set stands in the room and which way it faces do not show in its metrics.
INTERACT2AR_API at::Tensor in_first_ground_frame(const at::Tensor& motion, int64_t person = 0);

}  // namespace interact2ar::motion
