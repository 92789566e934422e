// The SMPL-X neutral skeleton used for forward kinematics.
//
// 55 joints in SMPL-X order (0 pelvis, 1-21 body, 22 jaw, 23-24 eyes, 25-39 left hand, 40-54
// right hand), parents (each parent precedes its children), rest positions in metres (Y up, +X
// the body's left, +Z forward) and named groups. Loaded from smplx_neutral_skeleton.json, which
// ships with the toolkit (framework/data/, installed to <build>/share/interact2ar/).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {

inline constexpr int64_t kJoints = 55;

struct INTERACT2AR_API Skeleton {
  std::vector<std::string> joint_names;   // 55
  std::vector<int64_t> parents;           // -1 for the root
  at::Tensor rest;                        // [55, 3] float64, metres
  std::map<std::string, std::vector<int64_t>> groups;  // root, body, face, left_hand, right_hand, feet

  // Joint index by name; DataError for an unknown name.
  int64_t index(const std::string& name) const;
  // Named groups derived for evaluation: "body22" (pelvis + 21 body joints, the SMPL body),
  // "hands" (30 hand joints), "all" (55).
  std::vector<int64_t> group(const std::string& name) const;
  // Rest offset of each joint from its parent ([55, 3]; the root's is its rest position).
  at::Tensor offsets() const;
};

// Loads and validates a skeleton file (55 joints, parents topologically ordered, finite rest
// positions). DataError naming the file and what is wrong.
INTERACT2AR_API Skeleton load_skeleton(const std::filesystem::path& path);

// The skeleton shipped with the toolkit, loaded once.
INTERACT2AR_API const Skeleton& smplx_skeleton();

// Folder of the toolkit's data files: $INTERACT2AR_DATA_DIR, else <exe>/../share/interact2ar,
// else the source tree's framework/data (for tests run from the build tree).
INTERACT2AR_API std::filesystem::path data_dir();

}  // namespace interact2ar::motion
