#include "interact2ar/synth/choreography.h"

#include <algorithm>
#include <cmath>

#include "interact2ar/errors.h"

namespace interact2ar::synth {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kSettleSeconds = 0.3;  // rising from / lowering into the walking height

Vec3 body_axes_to_world(const Quat& root, const Vec3& v) {
  const double yaw = std::atan2(root.rotate({0, 0, 1}).x, root.rotate({0, 0, 1}).z);
  return yaw_rotation(yaw).rotate(v);
}

// Turns joint by the world rotation `delta` (applied after its current world rotation).
void turn_world(const WorldPose& w, const Rig& rig, Pose& pose, int64_t j, const Quat& delta) {
  const int64_t p = rig.parent(j);
  const Quat parent = p >= 0 ? w.rotation[static_cast<size_t>(p)] : Quat{};
  pose.local[static_cast<size_t>(j)] = (parent.conjugate() * delta * w.rotation[static_cast<size_t>(j)]).normalized();
}

// Both legs re-solved so that the ankles reach `ankle` with world rotations `ankle_rotation`.
void plant_legs(const Rig& rig, Pose& pose, const Vec3 ankle[2], const Quat ankle_rotation[2]) {
  solve_leg(rig, pose, Side::kLeft, ankle[0], ankle_rotation[0]);
  solve_leg(rig, pose, Side::kRight, ankle[1], ankle_rotation[1]);
}

// `base` with its pelvis at height y and the feet where `base` has them. Capped 3 mm below full
// standing height: blending the IK legs into straight ones instead would push the feet into the
// floor, while this leaves them at most a few millimetres above it (the IK's soft reach).
Pose at_height(const Rig& rig, const Pose& base, double y) {
  const WorldPose w = rig.forward(base);
  const Vec3 ankle[2] = {w.position[joint::kLeftAnkle], w.position[joint::kRightAnkle]};
  const Quat rot[2] = {w.rotation[joint::kLeftAnkle], w.rotation[joint::kRightAnkle]};
  Pose pose = base;
  pose.trans.y = std::min(y, standing_height(rig) - 0.003);
  plant_legs(rig, pose, ankle, rot);
  return pose;
}
}  // namespace

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

double heading_towards(double x0, double z0, double x1, double z1) { return std::atan2(x1 - x0, z1 - z0); }

double Envelope::weight(double t) const {
  if (t < start || t > end) return 0.0;
  if (t < arrive) return smoothstep((t - start) / std::max(arrive - start, 1e-9));
  if (t > leave) return 1.0 - smoothstep((t - leave) / std::max(end - leave, 1e-9));
  return 1.0;
}

Envelope Envelope::span(double from, double to, double ease) {
  ease = std::min(ease, (to - from) / 2);
  return {from, from + ease, to - ease, to};
}

Track::Track(const Rig& rig, double fps, double x, double z, double yaw) : rig_(&rig), fps_(fps) {
  if (!(fps > 0)) throw DataError("track: fps must be positive");
  append(standing_pose(rig, x, z, yaw));
}

void Track::append(Pose pose) {
  static const HandShape relaxed = hand_shape("relaxed");
  apply_hand_shape(*rig_, pose, Side::kLeft, relaxed);
  apply_hand_shape(*rig_, pose, Side::kRight, relaxed);
  frames_.push_back(pose);
}

double Track::x() const { return frames_.back().trans.x + rig_->rest(0).x; }
double Track::z() const { return frames_.back().trans.z + rig_->rest(0).z; }
double Track::yaw() const {
  const Vec3 f = frames_.back().local[0].rotate({0, 0, 1});
  return std::atan2(f.x, f.z);
}

void Track::hold(double seconds) {
  const auto n = static_cast<int64_t>(std::llround(seconds * fps_));
  const double full = standing_height(*rig_);
  const Pose last = frames_.back();
  const double y0 = last.trans.y;
  const auto settle = static_cast<int64_t>(std::llround(kSettleSeconds * fps_));
  const bool rise = ends_in_walk_ && y0 < full - 1e-4;
  for (int64_t i = 1; i <= n; ++i) {
    if (rise && i <= settle) {
      frames_.push_back(at_height(*rig_, last, y0 + (full - y0) * smoothstep(static_cast<double>(i) / settle)));
    } else {
      frames_.push_back(frames_.back());
    }
  }
  if (n > 0 && (!rise || n >= settle)) ends_in_walk_ = false;
}

void Track::hold_until(double seconds) {
  if (seconds > duration()) hold(seconds - duration());
}

void Track::walk_to(double x, double z, double end_yaw, const GaitOptions& gait) {
  // A walk turns into its direction over its first fifth and out of it over the last: more than
  // about 60 degrees there would twist the legs, so larger turns happen on the spot first/after.
  constexpr double kMaxWalkingTurn = 1.0;
  const double dx = x - this->x(), dz = z - this->z();
  if (std::hypot(dx, dz) > 1e-3) {
    const double travel = wrap_angle(std::atan2(dx, dz) + (gait.backwards ? kPi : 0.0));
    if (std::abs(wrap_angle(travel - yaw())) > kMaxWalkingTurn) {
      walk_once(this->x(), this->z(), travel, gait);
    }
    if (std::abs(wrap_angle(end_yaw - travel)) > kMaxWalkingTurn) {
      walk_once(x, z, travel, gait);
      walk_once(x, z, end_yaw, gait);
      return;
    }
  }
  walk_once(x, z, end_yaw, gait);
}

void Track::walk_once(double x, double z, double end_yaw, const GaitOptions& gait) {
  std::vector<Pose> steps = walk(*rig_, this->x(), this->z(), yaw(), x, z, end_yaw, gait, fps_);
  // Walking keeps the knees bent (gait.h): lower into the walking height over planted feet first.
  const double y0 = frames_.back().trans.y, y1 = steps.front().trans.y;
  if (y0 > y1 + 1e-4) {
    const Pose last = frames_.back();
    const auto settle = static_cast<int64_t>(std::llround(kSettleSeconds * fps_));
    for (int64_t i = 1; i <= settle; ++i) {
      frames_.push_back(at_height(*rig_, last, y0 + (y1 - y0) * smoothstep(static_cast<double>(i) / settle)));
    }
  }
  ends_in_walk_ = true;
  // The walk's first frame is the settled stance (same feet): skip it. Arms: the walk swings
  // them from the relaxed pose, which is what a standing pose has too.
  for (size_t i = 1; i < steps.size(); ++i) append(steps[i]);
}

void Track::turn_to(double yaw_goal, const GaitOptions& gait) { walk_to(x(), z(), yaw_goal, gait); }

std::vector<WorldPose> world_poses(const Rig& rig, const std::vector<Pose>& poses) {
  std::vector<WorldPose> w;
  w.reserve(poses.size());
  for (const Pose& p : poses) w.push_back(rig.forward(p));
  return w;
}

const WorldPose& at_time(const std::vector<WorldPose>& world, double t, double fps) {
  if (world.empty()) throw DataError("at_time: no frames");
  const auto i = std::clamp<int64_t>(std::llround(t * fps), 0, static_cast<int64_t>(world.size()) - 1);
  return world[static_cast<size_t>(i)];
}

void lean(std::vector<Pose>& poses, double fps, const Envelope& env, double forward, double side, double twist) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const double w = env.weight(static_cast<double>(i) / fps);
    if (w == 0) continue;
    // Local axes of the spine at rest are the body's: x left, y up, z forward. Bowing turns +y
    // towards +z, a rotation about +x; leaning left turns +y towards +x, about -z.
    const Quat q = Quat::about({0, 1, 0}, w * twist / 3) * Quat::about({1, 0, 0}, w * forward / 3) *
                   Quat::about({0, 0, 1}, -w * side / 3);
    for (int64_t j : {joint::kSpine1, joint::kSpine2, joint::kSpine3}) {
      poses[i].local[static_cast<size_t>(j)] = (q * poses[i].local[static_cast<size_t>(j)]).normalized();
    }
  }
}

void shift_pelvis(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                  const std::function<Vec3(double t)>& offset, double pitch) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t = static_cast<double>(i) / fps;
    const double w = env.weight(t);
    if (w == 0) continue;
    Pose& pose = poses[i];
    const WorldPose before = rig.forward(pose);
    const Vec3 ankle[2] = {before.position[joint::kLeftAnkle], before.position[joint::kRightAnkle]};
    const Quat rot[2] = {before.rotation[joint::kLeftAnkle], before.rotation[joint::kRightAnkle]};
    pose.trans = pose.trans + body_axes_to_world(pose.local[0], offset(t)) * w;
    const Vec3 left = body_axes_to_world(pose.local[0], {1, 0, 0});
    pose.local[0] = (Quat::about(left, pitch * w) * pose.local[0]).normalized();
    plant_legs(rig, pose, ankle, rot);
  }
}

void shift_pelvis_towards(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                          const std::function<Vec3(double t)>& target, double pitch) {
  const std::vector<WorldPose> base = world_poses(rig, poses);
  shift_pelvis(rig, poses, fps, env, [&](double t) {
    const WorldPose& w = at_time(base, t, fps);
    const Vec3 d = target(t) - w.position[joint::kPelvis];
    const BodyFrame f = body_frame(w);
    return Vec3{d.dot(f.left), d.dot(f.up), d.dot(f.forward)};
  }, pitch);
}

void sit_on_floor(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env, double height,
                  double lean_back) {
  const auto i0 = std::clamp<int64_t>(std::llround(env.start * fps), 0, static_cast<int64_t>(poses.size()) - 1);
  const WorldPose w = rig.forward(poses[static_cast<size_t>(i0)]);
  const BodyFrame f = body_frame(w);
  const Vec3 feet = (w.position[joint::kLeftAnkle] + w.position[joint::kRightAnkle]) * 0.5;
  const Vec3 pelvis = w.position[joint::kPelvis];
  const double ahead = (feet - pelvis).dot(f.forward);
  const Vec3 offset{0, height - pelvis.y, ahead - 0.42};
  // Trunk upright over the pelvis while sitting: pitch the pelvis back, bow the spine forward
  // by most of it again (the pelvis rolls back on the floor, the chest stays over it).
  shift_pelvis(rig, poses, fps, env, [offset](double) { return offset; }, -lean_back - 0.5);
  lean(poses, fps, env, 0.5);
}

void look_at(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
             const std::function<Vec3(double t)>& target) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t = static_cast<double>(i) / fps;
    const double w = env.weight(t);
    if (w == 0) continue;
    const Vec3 goal = target(t);
    const WorldPose before = rig.forward(poses[i]);
    const Vec3 face = before.rotation[static_cast<size_t>(joint::kHead)].rotate({0, 0, 1});
    const Vec3 want = (goal - before.position[static_cast<size_t>(joint::kHead)]).normalized();
    // People turn the head at most about 70 degrees (the rest would need the trunk), shared
    // evenly by the neck and the head.
    Vec3 aa = Quat::between(face, want).axis_angle();
    const double angle = aa.norm();
    if (angle > 1.2) aa = aa * (1.2 / angle);
    const Quat half = Quat::from_axis_angle(aa * (0.5 * w));
    for (int64_t j : {joint::kNeck, joint::kHead}) turn_world(rig.forward(poses[i]), rig, poses[i], j, half);
  }
}

void leg_reach(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env, Side side,
               const std::function<Vec3(double t)>& target) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t = static_cast<double>(i) / fps;
    const double w = env.weight(t);
    if (w == 0) continue;
    Pose& pose = poses[i];
    const WorldPose now = rig.forward(pose);
    const Vec3 ankle = now.position[static_cast<size_t>(joint::ankle(side))];
    // The foot lifts before it travels (a planted foot does not slide off): height follows the
    // weight plus an arc, the horizontal path starts a fifth of the way in.
    const Vec3 to = target(t);
    const double h = smoothstep((w - 0.2) / 0.8);
    Vec3 goal = ankle + (to - ankle) * h;
    goal.y = ankle.y + (to.y - ankle.y) * w + 0.1 * std::sin(kPi * w);
    const Vec3 forward = body_axes_to_world(pose.local[0], {0, 0, 1});
    rig.solve_two_bone(pose, joint::hip(side), joint::knee(side), joint::ankle(side), goal,
                       now.position[static_cast<size_t>(joint::knee(side))] + forward + Vec3{0, 0.3, 0});
  }
}

void idle_motion(std::vector<Pose>& poses, double fps, uint64_t seed, double amplitude) {
  // A few slow sinusoids per axis with seeded phases and periods: no two people sway alike.
  auto next = [&seed]() {
    seed += 0x9E3779B97F4A7C15ull;
    uint64_t z = seed;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
  };
  double phase[6], period[6];
  for (int k = 0; k < 6; ++k) {
    phase[k] = 2 * kPi * next();
    period[k] = 2.5 + 3.0 * next();
  }
  const double deg = kPi / 180 * amplitude;
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t = static_cast<double>(i) / fps;
    auto s = [&](int k) { return std::sin(2 * kPi * t / period[k] + phase[k]); };
    // Breathing bows the chest by a degree; the trunk weaves about 1.5 degrees; the head 3.
    const Quat spine = Quat::about({1, 0, 0}, 1.0 * deg * s(0)) * Quat::about({0, 0, 1}, 1.5 * deg * s(1)) *
                       Quat::about({0, 1, 0}, 1.5 * deg * s(2));
    const Quat head = Quat::about({1, 0, 0}, 3.0 * deg * s(3)) * Quat::about({0, 1, 0}, 3.0 * deg * s(4)) *
                      Quat::about({0, 0, 1}, 1.5 * deg * s(5));
    for (int64_t j : {joint::kSpine2, joint::kSpine3}) {
      poses[i].local[static_cast<size_t>(j)] = (spine * poses[i].local[static_cast<size_t>(j)]).normalized();
    }
    poses[i].local[joint::kHead] = (head * poses[i].local[joint::kHead]).normalized();
  }
}

}  // namespace interact2ar::synth
