#include "interact2ar/synth/rig.h"

#include <ATen/ATen.h>

#include <algorithm>

#include "interact2ar/errors.h"
#include "interact2ar/motion/representation.h"

namespace interact2ar::synth {

Vec3 Vec3::normalized() const {
  const double n = norm();
  return n > 1e-15 ? *this * (1.0 / n) : Vec3{};
}

Quat Quat::about(const Vec3& axis, double angle) {
  const Vec3 a = axis.normalized();
  const double s = std::sin(angle / 2);
  return Quat{std::cos(angle / 2), a.x * s, a.y * s, a.z * s};
}

Quat Quat::from_axis_angle(const Vec3& v) {
  const double angle = v.norm();
  return angle < 1e-15 ? Quat{} : about(v, angle);
}

Quat Quat::between(const Vec3& from, const Vec3& to) {
  const Vec3 a = from.normalized(), b = to.normalized();
  const double c = a.dot(b);
  if (c < -1.0 + 1e-12) {
    // Opposite directions: half a turn about any perpendicular axis.
    Vec3 axis = a.cross({1, 0, 0});
    if (axis.norm() < 1e-6) axis = a.cross({0, 1, 0});
    return about(axis, 3.14159265358979323846);
  }
  const Vec3 axis = a.cross(b);
  return Quat{1.0 + c, axis.x, axis.y, axis.z}.normalized();
}

Quat Quat::operator*(const Quat& o) const {
  return {w * o.w - x * o.x - y * o.y - z * o.z, w * o.x + x * o.w + y * o.z - z * o.y,
          w * o.y - x * o.z + y * o.w + z * o.x, w * o.z + x * o.y - y * o.x + z * o.w};
}

Vec3 Quat::rotate(const Vec3& v) const {
  // v' = v + 2 q_v x (q_v x v + w v)
  const Vec3 q{x, y, z};
  const Vec3 t = q.cross(v) * 2.0;
  return v + t * w + q.cross(t);
}

Vec3 Quat::axis_angle() const {
  Quat q = w < 0 ? Quat{-w, -x, -y, -z} : *this;
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
  if (n < 1e-12) return {2 * q.x, 2 * q.y, 2 * q.z};
  const double angle = 2 * std::atan2(n, q.w);
  return Vec3{q.x, q.y, q.z} * (angle / n);
}

Quat Quat::normalized() const {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  return {w / n, x / n, y / n, z / n};
}

Quat nlerp(const Quat& a, const Quat& b_in, double t) {
  const Quat b = (a.w * b_in.w + a.x * b_in.x + a.y * b_in.y + a.z * b_in.z) < 0
                     ? Quat{-b_in.w, -b_in.x, -b_in.y, -b_in.z}
                     : b_in;
  return Quat{a.w + (b.w - a.w) * t, a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t}.normalized();
}

Rig::Rig(const motion::Skeleton& skeleton) {
  const at::Tensor rest = skeleton.rest.contiguous();
  const double* r = rest.data_ptr<double>();
  for (size_t j = 0; j < static_cast<size_t>(motion::kJoints); ++j) {
    rest_[j] = {r[3 * j], r[3 * j + 1], r[3 * j + 2]};
    parents_[j] = skeleton.parents[j];
  }
}

double Rig::bone_length(int64_t joint) const {
  const int64_t p = parent(joint);
  return p < 0 ? 0.0 : (rest(joint) - rest(p)).norm();
}

WorldPose Rig::forward(const Pose& pose) const {
  WorldPose w;
  w.rotation[0] = pose.local[0];
  w.position[0] = pose.trans + rest_[0];
  for (size_t j = 1; j < static_cast<size_t>(motion::kJoints); ++j) {
    const auto p = static_cast<size_t>(parents_[j]);
    w.rotation[j] = w.rotation[p] * pose.local[j];
    w.position[j] = w.position[p] + w.rotation[p].rotate(rest_[j] - rest_[p]);
  }
  return w;
}

double Rig::solve_two_bone(Pose& pose, int64_t upper, int64_t middle, int64_t end, const Vec3& target,
                           const Vec3& pole, double softness) const {
  if (parent(middle) != upper || parent(end) != middle) {
    throw DataError("two-bone IK needs a parent chain upper -> middle -> end");
  }
  const WorldPose w = forward(pose);
  const auto U = static_cast<size_t>(upper), M = static_cast<size_t>(middle), E = static_cast<size_t>(end);
  const Vec3 A = w.position[U], B = w.position[M], C = w.position[E];
  const double l1 = (B - A).norm(), l2 = (C - B).norm();
  const Vec3 to = target - A;
  const double dist = to.norm();
  if (dist < 1e-12) return 0.0;
  const Vec3 u = to * (1.0 / dist);
  // Soft reach: over the last 3% of the chain's length the reached distance approaches full
  // extension exponentially instead of linearly. Hard IK snaps the middle joint there (its
  // offset grows like sqrt(L - d)): a visible knee pop when a foot comes within reach.
  const double reach = l1 + l2, soft = (1.0 - softness) * reach;
  double d = dist;
  if (d > soft && softness > 0) d = soft + (reach - soft) * (1.0 - std::exp(-(d - soft) / (reach - soft)));
  d = std::clamp(d, std::abs(l1 - l2) + 1e-9, reach - 1e-9);
  const double cos_a = std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0);
  const double sin_a = std::sqrt(1 - cos_a * cos_a);
  // Bend direction: the pole's component perpendicular to the target direction (the current
  // bend when the pole lies on that line).
  Vec3 v = (pole - A) - u * (pole - A).dot(u);
  if (v.norm() < 1e-9) v = (B - A) - u * (B - A).dot(u);
  if (v.norm() < 1e-9) v = u.cross({0, 1, 0}).norm() > 1e-6 ? u.cross({0, 1, 0}) : u.cross({1, 0, 0});
  v = v.normalized();
  const Vec3 B_goal = A + (u * cos_a + v * sin_a) * l1;
  const Vec3 C_goal = A + u * d;

  const Quat parent_rotation = parent(upper) >= 0 ? w.rotation[static_cast<size_t>(parent(upper))] : Quat{};
  const Quat q1 = Quat::between(B - A, B_goal - A);
  const Quat upper_global = (q1 * w.rotation[U]).normalized();
  pose.local[U] = (parent_rotation.conjugate() * upper_global).normalized();
  const Vec3 C_after = A + q1.rotate(C - A);
  const Quat q2 = Quat::between(C_after - B_goal, C_goal - B_goal);
  const Quat middle_global = (q2 * q1 * w.rotation[M]).normalized();
  pose.local[M] = (upper_global.conjugate() * middle_global).normalized();
  return std::max(0.0, dist - d);
}

void Rig::aim(Pose& pose, int64_t joint, int64_t child, const Vec3& target) const {
  const WorldPose w = forward(pose);
  const auto J = static_cast<size_t>(joint);
  const Quat q = Quat::between(w.position[static_cast<size_t>(child)] - w.position[J], target - w.position[J]);
  const Quat parent_rotation = parent(joint) >= 0 ? w.rotation[static_cast<size_t>(parent(joint))] : Quat{};
  pose.local[J] = (parent_rotation.conjugate() * (q * w.rotation[J])).normalized();
}

at::Tensor poses_to_motion(const std::vector<std::vector<Pose>>& people) {
  if (people.empty()) throw DataError("poses_to_motion: no people");
  const size_t T = people.front().size();
  for (const auto& p : people) {
    if (p.size() != T) throw DataError("poses_to_motion: people have different numbers of frames");
  }
  const auto P = static_cast<int64_t>(people.size());
  at::Tensor out = at::empty({static_cast<int64_t>(T), P, motion::kFeatures}, at::kFloat);
  float* data = out.data_ptr<float>();
  for (size_t t = 0; t < T; ++t) {
    for (size_t p = 0; p < people.size(); ++p) {
      const Pose& pose = people[p][t];
      float* x = data + (t * people.size() + p) * static_cast<size_t>(motion::kFeatures);
      x[0] = static_cast<float>(pose.trans.x);
      x[1] = static_cast<float>(pose.trans.y);
      x[2] = static_cast<float>(pose.trans.z);
      float* r = x + motion::kRootOffset;
      for (int64_t j = 0; j < motion::kJoints; ++j) {
        if (j >= 22 && j <= 24) continue;  // jaw and eyes are not represented
        // 6D: the first two columns of the rotation matrix.
        const Quat q = pose.local[static_cast<size_t>(j)].normalized();
        const Vec3 c0 = q.rotate({1, 0, 0}), c1 = q.rotate({0, 1, 0});
        const float six[6] = {static_cast<float>(c0.x), static_cast<float>(c0.y), static_cast<float>(c0.z),
                              static_cast<float>(c1.x), static_cast<float>(c1.y), static_cast<float>(c1.z)};
        std::copy(six, six + 6, r);
        r += 6;
      }
    }
  }
  return out;
}

}  // namespace interact2ar::synth
