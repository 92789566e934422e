// Exports of a motion clip to files other tools read.
//
//   npz    : P<n>.npz per person in Inter-X form (root_orient, pose_body (T,21,3), pose_lhand,
//            pose_rhand, trans, betas zeros, gender "neutral") plus AMASS-style poses (T,165),
//            mocap_frame_rate and surface_model_type "smplx"
//   bvh    : P<n>.bvh per person (bvh.h), all people in one shared world frame
//   glb    : motion.glb, every person as an animated skinned skeleton in one glTF 2.0 file (gltf.h)
//   joints : joints.npy, global joint positions [T, P, 55, 3] in metres
// The clip is resampled to `fps` first (0 keeps its own rate). world = "original" adds the
// preprocessing offset back, undoing floor and origin normalisation, so results can be compared
// with other tools in the dataset's own frame. export.json beside the files records what was done.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "interact2ar/export.h"
#include "interact2ar/motion/motion_file.h"

namespace interact2ar::motion {

struct INTERACT2AR_API ExportOptions {
  std::vector<std::string> formats = {"npz"};  // of "npz", "bvh", "glb", "joints"
  double fps = 0.0;
  std::string world = "normalised";            // or "original"
};

// Returns the files written. UsageError for an unknown format or world.
INTERACT2AR_API std::vector<std::filesystem::path> export_clip(const MotionClip& clip, const ExportOptions& options,
                                                               const std::filesystem::path& out_dir);

}  // namespace interact2ar::motion
