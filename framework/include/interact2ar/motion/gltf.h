// glTF 2.0 binary (.glb) export: every person of a clip as an animated, skinned skeleton in one
// file, for Blender, three.js and any glTF viewer.
//
// Conventions (glTF's own, which the toolkit's skeleton already uses): Y up, +Z the direction a
// person in the rest pose faces, metres, seconds. Per person p (named "P1", "P2", ...):
//   - 55 joint nodes "P<p>_<SMPL-X joint name>" in the SMPL-X hierarchy; the pelvis node is a
//     scene root; every node's translation is its rest offset from its parent (the pelvis's:
//     its rest position), its rotation the local joint rotation;
//   - a mesh node "P<p>" (a scene root, no transform, as skinned meshes must be): one octahedral
//     bone per joint, rigidly skinned to the parent joint, in the person's colour
//     (render/palette.h); its skin lists the 55 joints with inverse bind matrices of the rest pose;
//   - animation "motion": one key per frame (t = frame / fps, LINEAR), the pelvis's translation
//     (rest position + root translation) and every joint's rotation, quaternions kept on one
//     hemisphere from frame to frame so that interpolation takes the short way.
// Forward kinematics of the nodes at a key reproduces motion/kinematics.h's joint positions.
#pragma once

#include <string>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

// The .glb file's bytes for motion [T, P, 315] (representation.h) at `fps` frames per second.
INTERACT2AR_API std::string glb_bytes(const at::Tensor& motion, double fps);

}  // namespace interact2ar::motion
