#include "interact2ar/synth/hand_shapes.h"

#include <map>

#include "interact2ar/errors.h"
#include "interact2ar/suggest.h"

namespace interact2ar::synth {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// First joint of each finger in the left hand, in HandShape order (thumb, index, middle, ring,
// pinky); the right hand's are 15 higher. SMPL-X orders a hand index, middle, pinky, ring, thumb.
constexpr int64_t kFingerBase[5] = {37, 25, 28, 34, 31};
// Full-curl angle of the three joints of a finger, and of the thumb.
constexpr double kFingerCurl[3] = {80 * kDeg, 95 * kDeg, 70 * kDeg};
constexpr double kThumbCurl[3] = {35 * kDeg, 45 * kDeg, 60 * kDeg};
// Fan-out per unit spread at the first joints: index and pinky most.
constexpr double kSpread[5] = {0.8, 1.0, 0.3, -0.3, -1.0};

const std::map<std::string, HandShape>& shapes() {
  static const std::map<std::string, HandShape> s = {
      {"open", {{0.0, 0.0, 0.0, 0.0, 0.0}, 0.0}},
      {"fist", {{0.7, 1.0, 1.0, 1.0, 1.0}, 0.0}},
      {"point", {{0.6, 0.0, 1.0, 1.0, 1.0}, 0.0}},
      {"thumb_up", {{0.0, 1.0, 1.0, 1.0, 1.0}, 0.0}},
      {"grasp", {{0.45, 0.55, 0.6, 0.6, 0.65}, 0.0}},
      {"rock", {{0.7, 1.0, 1.0, 1.0, 1.0}, 0.0}},
      {"paper", {{0.0, 0.0, 0.0, 0.0, 0.0}, -0.05}},
      {"scissors", {{0.7, 0.0, 0.0, 1.0, 1.0}, 0.25}},
      {"wave", {{0.0, 0.0, 0.0, 0.0, 0.0}, 0.3}},
      {"relaxed", {{0.15, 0.2, 0.25, 0.3, 0.35}, 0.05}},
  };
  return s;
}

}  // namespace

const std::vector<std::string>& hand_shape_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, shape] : shapes()) n.push_back(name);
    return n;
  }();
  return names;
}

HandShape hand_shape(const std::string& name) {
  auto it = shapes().find(name);
  if (it == shapes().end()) throw DataError("unknown hand shape '" + name + "'" + did_you_mean(name, hand_shape_names()));
  return it->second;
}

HandShape blend(const HandShape& a, const HandShape& b, double t) {
  HandShape out;
  for (size_t i = 0; i < 5; ++i) out.curl[i] = a.curl[i] + (b.curl[i] - a.curl[i]) * t;
  out.spread = a.spread + (b.spread - a.spread) * t;
  return out;
}

void apply_hand_shape(const Rig& rig, Pose& pose, Side side, const HandShape& shape) {
  const int64_t offset = side == Side::kLeft ? 0 : 15;
  const Vec3 palm_normal{0, -1, 0};  // palms face down in the rest pose
  // Fanning turns about the palm normal; mirrored between hands.
  const double mirror = side == Side::kLeft ? 1.0 : -1.0;
  for (size_t f = 0; f < 5; ++f) {
    const int64_t base = kFingerBase[f] + offset;
    for (int64_t k = 0; k < 3; ++k) {
      const int64_t j = base + k;
      // Bone direction at rest: towards the next joint (the last joint continues its parent's).
      const Vec3 dir = k < 2 ? rig.rest(j + 1) - rig.rest(j) : rig.rest(j) - rig.rest(j - 1);
      const Vec3 flex_axis = dir.cross(palm_normal);
      const double angle = shape.curl[f] * (f == 0 ? kThumbCurl[k] : kFingerCurl[k]);
      Quat q = Quat::about(flex_axis, angle);
      if (k == 0 && shape.spread != 0.0) q = Quat::about(palm_normal, mirror * kSpread[f] * shape.spread) * q;
      pose.local[static_cast<size_t>(j)] = q;
    }
  }
}

}  // namespace interact2ar::synth
