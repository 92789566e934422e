// An animator's rig on the SMPL-X skeleton, in plain double-precision math.
//
// The synthetic-data generator poses tens of thousands of frames a second, one frame at a time,
// with IK in between: per-frame ATen calls would cost more in dispatch than in arithmetic, so
// the rig works on small value types. A Pose is what Inter-X stores (local rotations of the 55
// joints and the root translation); forward() gives world positions and rotations with the same
// conventions as motion/kinematics.h (p_0 = trans + rest_0, G_j = G_parent R_j).
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::synth {

struct INTERACT2AR_API Vec3 {
  double x = 0, y = 0, z = 0;
  Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  double dot(const Vec3& o) const { return x * o.x + y * o.y + z * o.z; }
  Vec3 cross(const Vec3& o) const { return {y * o.z - z * o.y, z * o.x - x * o.z, x * o.y - y * o.x}; }
  double norm() const { return std::sqrt(dot(*this)); }
  Vec3 normalized() const;  // the zero vector stays zero
};

// Unit quaternion (w, x, y, z) acting on column vectors.
struct INTERACT2AR_API Quat {
  double w = 1, x = 0, y = 0, z = 0;
  static Quat from_axis_angle(const Vec3& axis_times_angle);
  static Quat about(const Vec3& axis, double angle);  // axis need not be unit
  // The shortest rotation taking direction `from` to direction `to`.
  static Quat between(const Vec3& from, const Vec3& to);
  Quat operator*(const Quat& o) const;
  Quat conjugate() const { return {w, -x, -y, -z}; }
  Vec3 rotate(const Vec3& v) const;
  Vec3 axis_angle() const;  // angle <= pi
  Quat normalized() const;
};

// Normalised interpolation along the shorter arc; t in [0, 1].
INTERACT2AR_API Quat nlerp(const Quat& a, const Quat& b, double t);

struct INTERACT2AR_API Pose {
  std::array<Quat, motion::kJoints> local{};  // identity = rest (T-pose)
  Vec3 trans;                                 // Inter-X `trans`
};

struct INTERACT2AR_API WorldPose {
  std::array<Vec3, motion::kJoints> position{};
  std::array<Quat, motion::kJoints> rotation{};
};

class INTERACT2AR_API Rig {
 public:
  explicit Rig(const motion::Skeleton& skeleton = motion::smplx_skeleton());

  WorldPose forward(const Pose& pose) const;
  const Vec3& rest(int64_t joint) const { return rest_[static_cast<size_t>(joint)]; }
  int64_t parent(int64_t joint) const { return parents_[static_cast<size_t>(joint)]; }
  double bone_length(int64_t joint) const;  // distance to its parent at rest

  // Two-bone IK on the chain upper -> middle -> end (shoulder-elbow-wrist, hip-knee-ankle):
  // rewrites the local rotations of `upper` and `middle` so that `end` reaches `target` (or
  // points at it, fully stretched, when out of reach), with the chain bending in the plane of
  // `pole` (a world point the middle joint bends towards: in front of the knee, behind the
  // elbow). Shortest-arc rotations: the bones do not twist. Reach is soft over the last 3% of
  // the chain's length (no snap at full extension), so targets there are missed by a few mm.
  // Returns the distance left between `end` and `target` (0 when within 97% of the reach).
  // `softness` is that zone as a fraction of the chain's length (0: hard IK).
  double solve_two_bone(Pose& pose, int64_t upper, int64_t middle, int64_t end, const Vec3& target,
                        const Vec3& pole, double softness = 0.03) const;

  // Turns `joint` (by its local rotation) so that the world direction of its bone to `child`
  // points at `target` by the shortest arc.
  void aim(Pose& pose, int64_t joint, int64_t child, const Vec3& target) const;

 private:
  std::array<Vec3, motion::kJoints> rest_{};
  std::array<int64_t, motion::kJoints> parents_{};
};

// People's pose sequences (equal lengths) as a representation [T, P, 315] float32.
INTERACT2AR_API at::Tensor poses_to_motion(const std::vector<std::vector<Pose>>& people);

}  // namespace interact2ar::synth
