#include "interact2ar/synth/gait.h"

#include <algorithm>
#include <cmath>

namespace interact2ar::synth {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int64_t kHip[2] = {1, 2}, kKnee[2] = {4, 5}, kAnkle[2] = {7, 8}, kFoot[2] = {10, 11};  // left, right
constexpr int64_t kShoulder[2] = {16, 17};
constexpr double kArmDown = 1.25;  // rad from the T-pose towards the sides

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

double wrap(double a) {  // to (-pi, pi]
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

double lerp_angle(double a, double b, double t) { return a + wrap(b - a) * t; }

double lowest_foot_y(const Rig& rig) {
  double y = 1e9;
  for (int s = 0; s < 2; ++s) y = std::min({y, rig.rest(kAnkle[s]).y, rig.rest(kFoot[s]).y});
  return y;
}

// Where a foot's ankle stands, on the floor, for a body at ground point (x, z) facing yaw.
Vec3 footprint(const Rig& rig, int side, double x, double z, double yaw) {
  const Vec3 offset = rig.rest(kAnkle[side]) - rig.rest(0);
  const Vec3 turned = yaw_rotation(yaw).rotate({offset.x, 0, offset.z});
  return {x + turned.x, 0, z + turned.z};
}

void relax_arms(Pose& pose, double swing) {
  for (int s = 0; s < 2; ++s) {
    const double down = s == 0 ? -kArmDown : kArmDown;
    const double forward = s == 0 ? swing : -swing;  // arms swing against each other
    pose.local[static_cast<size_t>(kShoulder[s])] = Quat::about({1, 0, 0}, -forward) * Quat::about({0, 0, 1}, down);
  }
}

struct Step {
  int side;
  Vec3 from, to;
  double from_yaw, to_yaw;
  double start, end;  // seconds
};

}  // namespace

double standing_height(const Rig& rig) { return -lowest_foot_y(rig); }

void solve_leg(const Rig& rig, Pose& pose, Side side, const Vec3& ankle, const Quat& foot) {
  const int s = side == Side::kLeft ? 0 : 1;
  const auto hip = static_cast<size_t>(kHip[s]), knee = static_cast<size_t>(kKnee[s]), ankle_j = static_cast<size_t>(kAnkle[s]);
  const Vec3 toe = foot.rotate({0, 0, 1});
  const double yaw = std::atan2(toe.x, toe.z);
  // Start from a straight leg facing the foot's heading; the IK's shortest arcs keep that twist.
  pose.local[hip] = (pose.local[0].conjugate() * yaw_rotation(yaw)).normalized();
  pose.local[knee] = Quat{};
  const WorldPose w = rig.forward(pose);
  // Pole ahead of and above the hip: the knee goes forward when standing and up when sitting
  // (the up part is along the leg, and so ignored, when the ankle is below the hip).
  // A narrow soft zone (0.8% of the leg): planted feet of a person standing nearly straight miss
  // their spot by at most 2-3 mm, and a walk's stance never reaches it (gait.h).
  rig.solve_two_bone(pose, kHip[s], kKnee[s], kAnkle[s], ankle, w.position[hip] + yaw_rotation(yaw).rotate({0, 0, 1}) + Vec3{0, 1, 0},
                     0.008);
  const WorldPose after = rig.forward(pose);
  pose.local[ankle_j] = (after.rotation[knee].conjugate() * foot).normalized();
  // An ankle bends about 50 degrees at most: beyond that (sitting with the knees up) the heel
  // stays down and the foot rolls with the shin.
  constexpr double kAnkleLimit = 0.9;
  const Vec3 bend = pose.local[ankle_j].axis_angle();
  if (bend.norm() > kAnkleLimit) pose.local[ankle_j] = Quat::from_axis_angle(bend * (kAnkleLimit / bend.norm()));
}

Quat yaw_rotation(double yaw) { return Quat::about({0, 1, 0}, yaw); }

Pose standing_pose(const Rig& rig, double x, double z, double yaw) {
  Pose pose;
  pose.trans = {x - rig.rest(0).x, standing_height(rig), z - rig.rest(0).z};
  pose.local[0] = yaw_rotation(yaw);
  relax_arms(pose, 0.0);
  return pose;
}

std::vector<Pose> walk(const Rig& rig, double x0, double z0, double yaw0, double x1, double z1, double yaw1,
                       const GaitOptions& o, double fps) {
  const double dx = x1 - x0, dz = z1 - z0, distance = std::hypot(dx, dz);
  const bool travels = distance > 1e-3;
  const double travel_yaw = travels ? wrap(std::atan2(dx, dz) + (o.backwards ? kPi : 0.0)) : yaw0;
  // Heading along the path: turn into the walking direction over the first fifth, out of it
  // over the last fifth; without travel, turn on the spot over the whole walk.
  auto heading = [&](double f) {
    if (!travels) return lerp_angle(yaw0, yaw1, smoothstep(f));
    if (f < 0.2) return lerp_angle(yaw0, travel_yaw, smoothstep(f / 0.2));
    if (f > 0.8) return lerp_angle(travel_yaw, yaw1, smoothstep((f - 0.8) / 0.2));
    return travel_yaw;
  };
  const double turn = std::abs(wrap(yaw1 - yaw0));
  // Backward steps are shorter than forward ones (and longer ones over-stretch the front leg).
  const double step_length = o.backwards ? 0.7 * o.step_length : o.step_length;
  // Turning on the spot takes a step per 40 degrees or so: hips rotate about 45 degrees.
  const int turn_strides = turn > 0.05 ? std::max(2, static_cast<int>(std::ceil(turn / 0.7))) : 0;
  const int strides = std::max(travels ? 1 : turn_strides,
                               static_cast<int>(std::ceil(2 * distance / step_length)));
  const double step_time = std::max(0.35, (distance / std::max(strides, 1)) / o.speed);

  // The pelvis moves at constant speed between a one-step start and a one-step stop
  // (trapezoidal speed), arriving with the last stride. Constant speed matters: a foot is
  // planted where the pelvis will be at mid-stance, and an eased pelvis would run ahead of its
  // feet mid-walk and over-stretch the stance leg.
  const double total = strides > 0 ? (strides + 1) * step_time : 0.0;
  const double moving = std::max(total - step_time, step_time);
  const double ramp = std::min(step_time, moving / 2);
  const double v_max = 1.0 / (moving - ramp);
  auto pelvis_fraction = [&](double t) {
    t = std::clamp(t, 0.0, moving);
    if (t < ramp) return 0.5 * v_max * t * t / ramp;
    if (t > moving - ramp) return 1.0 - 0.5 * v_max * (moving - t) * (moving - t) / ramp;
    return v_max * (t - ramp / 2);
  };
  // Footsteps: strides alternate feet (right first); a last step brings the other foot alongside.
  // The foot landing at k*T_step stands until its next swing starts at (k+1)*T_step: it is put
  // under the pelvis's position at mid-stance, so it lands ahead of the pelvis and leaves behind.
  std::vector<Step> steps;
  Vec3 plant[2] = {footprint(rig, 0, x0, z0, yaw0), footprint(rig, 1, x0, z0, yaw0)};
  double plant_yaw[2] = {yaw0, yaw0};
  for (int k = 1; k <= strides + (strides > 0 ? 1 : 0); ++k) {
    const int side = k % 2 == 1 ? 1 : 0;
    const double f = k >= strides ? 1.0 : pelvis_fraction((k + 0.5) * step_time);
    const double yaw = k >= strides ? yaw1 : heading(f);
    const Vec3 to = footprint(rig, side, x0 + dx * f, z0 + dz * f, yaw);
    steps.push_back({side, plant[side], to, plant_yaw[side], yaw, (k - 1) * step_time, k * step_time});
    plant[side] = to;
    plant_yaw[side] = yaw;
  }
  const int64_t frames = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(total * fps)) + 1);
  const double ankle_height = rig.rest(kAnkle[0]).y - lowest_foot_y(rig);
  // Knees stay bent while walking so that, with flat feet, stance legs never reach the soft
  // zone of the IK at lift-off and touch-down, where a planted ankle would drift (see gait.h).
  const double pelvis_height = standing_height(rig) - (strides > 0 ? 0.045 + o.pelvis_bob : 0.0);

  std::vector<Pose> out;
  out.reserve(static_cast<size_t>(frames));
  for (int64_t i = 0; i < frames; ++i) {
    const double t = std::min(static_cast<double>(i) / fps, total);
    const double f = pelvis_fraction(t);
    const double yaw = heading(f);
    Pose pose;
    const double bob = strides > 0 && t < total ? o.pelvis_bob * std::cos(2 * kPi * t / step_time) : 0.0;
    pose.trans = {x0 + dx * f - rig.rest(0).x, pelvis_height + bob, z0 + dz * f - rig.rest(0).z};
    pose.local[0] = yaw_rotation(yaw);
    // Each foot: planted where its last finished step put it, or swinging in its current step.
    Vec3 foot[2] = {footprint(rig, 0, x0, z0, yaw0), footprint(rig, 1, x0, z0, yaw0)};
    double foot_yaw[2] = {yaw0, yaw0};
    double lift[2] = {0, 0};
    for (const Step& s : steps) {
      if (t >= s.end) {
        foot[s.side] = s.to;
        foot_yaw[s.side] = s.to_yaw;
      } else if (t > s.start) {
        // The foot lifts before it travels and is over its footprint before it lands: horizontal
        // progress runs over the middle 70% of the swing; the lift is sin^2, so the foot leaves and
        // meets the floor with zero vertical speed.
        const double u = (t - s.start) / (s.end - s.start), e = smoothstep((u - 0.15) / 0.7);
        foot[s.side] = s.from + (s.to - s.from) * e;
        foot_yaw[s.side] = lerp_angle(s.from_yaw, s.to_yaw, e);
        lift[s.side] = o.foot_lift * std::sin(kPi * u) * std::sin(kPi * u);
      }
    }
    const double swing_phase = std::sin(kPi * t / step_time);
    relax_arms(pose, strides > 0 && t < total ? o.arm_swing * swing_phase * (o.backwards ? -1 : 1) : 0.0);
    for (int side = 0; side < 2; ++side) {
      // Flat foot, turned with its footprint: the ankle's world rotation is the foot's heading.
      solve_leg(rig, pose, side == 0 ? Side::kLeft : Side::kRight, {foot[side].x, ankle_height + lift[side], foot[side].z},
                yaw_rotation(foot_yaw[side]));
    }
    out.push_back(pose);
  }
  return out;
}

}  // namespace interact2ar::synth
