#include "interact2ar/synth/gesture.h"

#include <algorithm>
#include <cmath>

#include "interact2ar/errors.h"

namespace interact2ar::synth {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int64_t kShoulder[2] = {16, 17}, kElbow[2] = {18, 19}, kWrist[2] = {20, 21};  // left, right

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}
}  // namespace

BodyFrame body_frame(const WorldPose& pose) {
  const Quat& root = pose.rotation[0];
  // The dataset's people face +Z at rest; heading is the root's rotation about the vertical.
  Vec3 forward = root.rotate({0, 0, 1});
  forward = Vec3{forward.x, 0, forward.z}.normalized();
  const Vec3 up{0, 1, 0};
  return {forward, up, up.cross(forward)};
}

Vec3 body_point(const WorldPose& pose, int64_t joint, const Vec3& offset) {
  const BodyFrame f = body_frame(pose);
  return pose.position[static_cast<size_t>(joint)] + f.left * offset.x + f.up * offset.y + f.forward * offset.z;
}

double apply_reach(const Rig& rig, std::vector<Pose>& poses, const Reach& r, double fps) {
  if (!(r.start <= r.arrive && r.arrive <= r.leave && r.leave <= r.end)) {
    throw DataError("reach: times must satisfy start <= arrive <= leave <= end");
  }
  if (!r.target) throw DataError("reach: no target");
  const int s = r.side == Side::kLeft ? 0 : 1;
  double worst_miss = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t = static_cast<double>(i) / fps;
    if (t < r.start || t > r.end) continue;
    Pose& pose = poses[i];
    const WorldPose w = rig.forward(pose);
    const Vec3 rest_hand = w.position[static_cast<size_t>(kWrist[s])];
    // Weight of the target: eased in, held, eased out.
    double weight = 1.0;
    if (t < r.arrive) weight = smoothstep((t - r.start) / std::max(r.arrive - r.start, 1e-9));
    else if (t > r.leave) weight = 1.0 - smoothstep((t - r.leave) / std::max(r.end - r.leave, 1e-9));
    Vec3 target = r.target(t);
    const bool holding = t >= r.arrive && t <= r.leave;
    if (holding && r.oscillation_amplitude > 0) {
      target = target + r.oscillation_axis.normalized() *
                            (r.oscillation_amplitude * std::sin(2 * kPi * r.oscillation_hz * (t - r.arrive)));
    }
    const Vec3 goal = rest_hand + (target - rest_hand) * weight;
    // Elbow down, out to its own side and a little back: how people reach in front of them.
    const BodyFrame f = body_frame(w);
    const Vec3 shoulder = w.position[static_cast<size_t>(kShoulder[s])];
    const Vec3 pole = shoulder + f.up * r.pole.y + f.left * (s == 0 ? r.pole.x : -r.pole.x) + f.forward * r.pole.z;
    const double miss = rig.solve_two_bone(pose, kShoulder[s], kElbow[s], kWrist[s], goal, pole);
    if (holding) worst_miss = std::max(worst_miss, miss);
    apply_hand_shape(rig, pose, r.side, blend(r.shape_moving, r.shape_path ? r.shape_path(t) : r.shape_contact, weight));
  }
  return worst_miss;
}

}  // namespace interact2ar::synth
