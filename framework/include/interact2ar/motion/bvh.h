// BVH export and import.
//
// Export: one file per person, the 55 SMPL-X joints with their names, neutral rest offsets in
// metres, Y up, the rest pose facing +Z (Blender's BVH importer with its defaults, Scale 1.0,
// Forward -Z, Up Y, stands it upright at its size: docs/concepts/exports.md), and one fixed
// channel layout: the root has "Xposition Yposition Zposition Zrotation
// Yrotation Xrotation", every other joint "Zrotation Yrotation Xrotation" (R = Rz Ry Rx,
// degrees). The root position is the pelvis's world position, so several people exported from
// one clip share one world frame. Leaf joints end in an "End Site" 2 cm along their bone.
//
// Import reads any BVH with per-joint rotation channels in any order (and optional position
// channels), for round-trip checks and for motions made elsewhere.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

struct INTERACT2AR_API BvhJoint {
  std::string name;
  int64_t parent = -1;
  double offset[3] = {0, 0, 0};
  std::vector<std::string> channels;  // "Xposition", "Zrotation", ...
  int64_t channel_start = 0;          // index of its first channel in a frame
};

struct INTERACT2AR_API BvhMotion {
  std::vector<BvhJoint> joints;  // End Sites are not joints
  double frame_time = 1.0 / 30.0;
  at::Tensor frames;             // [F, channels] float64, as in the file (degrees)
};

// Person `person` of motion [T, P, 315] as BVH text.
INTERACT2AR_API std::string bvh_text(const at::Tensor& motion, int64_t person, double fps);
INTERACT2AR_API BvhMotion parse_bvh(const std::string& text, const std::string& where);
INTERACT2AR_API BvhMotion read_bvh(const std::filesystem::path& path);
// Global joint positions [F, J, 3] by FK of the BVH's own hierarchy and channels.
INTERACT2AR_API at::Tensor bvh_positions(const BvhMotion& bvh);

}  // namespace interact2ar::motion
