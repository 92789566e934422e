#include "interact2ar/motion/kinematics.h"

#include <ATen/ATen.h>

#include <map>
#include <mutex>

#include "interact2ar/errors.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"

namespace interact2ar::motion {

at::Tensor local_rotations(const at::Tensor& x) {
  if (x.size(-1) != kFeatures) throw DataError("forward kinematics: expected [..., " + std::to_string(kFeatures) + "]");
  const at::Tensor root = rot6d_to_matrix(root_6d(x)).unsqueeze(-3);  // [..., 1, 3, 3]
  const at::Tensor body = rot6d_to_matrix(body_6d(x));                // [..., 21, 3, 3]
  const at::Tensor hands = rot6d_to_matrix(hands_6d(x));              // [..., 30, 3, 3]
  std::vector<int64_t> face_shape(x.sizes().begin(), x.sizes().end() - 1);
  face_shape.insert(face_shape.end(), {3, 3, 3});
  const at::Tensor face = at::eye(3, x.options()).expand(face_shape);
  return at::cat({root, body, face, hands}, -3);                      // [..., 55, 3, 3]
}

namespace {

at::Tensor mul33(const at::Tensor& a, const at::Tensor& b) { return at::matmul(a, b); }
at::Tensor mul33v(const at::Tensor& a, const at::Tensor& v) {  // [..., 3, 3] x [..., 3]
  return at::matmul(a, v.unsqueeze(-1)).squeeze(-1);
}

// Joints grouped by depth in the tree. All parents of one level lie in the level before, so FK
// runs level by level (12 steps for SMPL-X) instead of joint by joint (54 steps).
struct Levels {
  std::vector<at::Tensor> joints;         // per level: joint indices [n]
  std::vector<at::Tensor> parent_slots;   // per level >= 1: index of each parent within the level before
  at::Tensor inverse;                     // position of joint j in the concatenation of levels
};

const Levels& levels_of(const Skeleton& skeleton) {
  static std::mutex mutex;
  static std::map<const Skeleton*, Levels> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(&skeleton);
  if (it != cache.end()) return it->second;
  std::vector<int64_t> depth(kJoints, 0);
  std::vector<std::vector<int64_t>> by_level(1, {0});
  for (int64_t j = 1; j < kJoints; ++j) {
    depth[static_cast<size_t>(j)] = depth[static_cast<size_t>(skeleton.parents[static_cast<size_t>(j)])] + 1;
    const auto d = static_cast<size_t>(depth[static_cast<size_t>(j)]);
    if (by_level.size() <= d) by_level.resize(d + 1);
    by_level[d].push_back(j);
  }
  Levels levels;
  std::vector<int64_t> order, slot_in_level(kJoints, 0);
  for (size_t l = 0; l < by_level.size(); ++l) {
    std::vector<int64_t> slots;
    for (size_t i = 0; i < by_level[l].size(); ++i) {
      const int64_t j = by_level[l][i];
      slot_in_level[static_cast<size_t>(j)] = static_cast<int64_t>(i);
      if (l > 0) slots.push_back(slot_in_level[static_cast<size_t>(skeleton.parents[static_cast<size_t>(j)])]);
      order.push_back(j);
    }
    levels.joints.push_back(at::tensor(by_level[l], at::kLong));
    levels.parent_slots.push_back(at::tensor(slots, at::kLong));
  }
  std::vector<int64_t> inverse(kJoints);
  for (size_t i = 0; i < order.size(); ++i) inverse[static_cast<size_t>(order[i])] = static_cast<int64_t>(i);
  levels.inverse = at::tensor(inverse, at::kLong);
  return cache.emplace(&skeleton, std::move(levels)).first->second;
}

}  // namespace

KinematicsResult forward_kinematics_local(const at::Tensor& local, const at::Tensor& translation,
                                          const Skeleton& skeleton) {
  if (local.dim() < 3 || local.size(-3) != kJoints || local.size(-1) != 3 || local.size(-2) != 3) {
    throw DataError("forward kinematics: local rotations must be [..., 55, 3, 3]");
  }
  const Levels& levels = levels_of(skeleton);
  const at::Tensor offsets = skeleton.offsets().to(local.options());  // [55, 3]
  // Per level: G_child = G_parent R_child, p_child = p_parent + G_parent offset_child. Results
  // are collected per level and concatenated once, so autograd sees no in-place writes.
  std::vector<at::Tensor> global{local.index_select(-3, levels.joints[0])};
  std::vector<at::Tensor> position{(translation + offsets[0]).unsqueeze(-2)};
  for (size_t l = 1; l < levels.joints.size(); ++l) {
    const at::Tensor parent_g = global.back().index_select(-3, levels.parent_slots[l]);
    const at::Tensor parent_p = position.back().index_select(-2, levels.parent_slots[l]);
    global.push_back(mul33(parent_g, local.index_select(-3, levels.joints[l])));
    position.push_back(parent_p + mul33v(parent_g, offsets.index_select(0, levels.joints[l])));
  }
  return {at::cat(position, -2).index_select(-2, levels.inverse),
          at::cat(global, -3).index_select(-3, levels.inverse)};
}

KinematicsResult forward_kinematics(const at::Tensor& x, const Skeleton& skeleton) {
  return forward_kinematics_local(local_rotations(x), translation(x), skeleton);
}

}  // namespace interact2ar::motion
