// The animator's toolbox the 40 synthetic actions are written with.
//
// A choreography is built in two passes, like keyframed animation over a blocking pass:
//   1. Blocking: each person's Track is extended in time with locomotion (hold, walk_to, turn_to),
//      so that both people's timelines are known and synchronised (hold_until).
//   2. Layers over time windows (Envelope): leaning, pelvis shifts with the feet kept planted
//      (crouch, sit, recoil, sway), head aims, leg reaches (kick, step on foot), arm reaches
//      (synth/gesture.h) whose targets are points of the partner's body evaluated per frame.
// Layers read the current frames, so their order matters: the body first (lean, pelvis), then
// the limbs that reach from it, and a partner's reaction before the gesture that follows it.
#pragma once

#include <functional>
#include <vector>

#include "interact2ar/export.h"
#include "interact2ar/synth/gait.h"
#include "interact2ar/synth/gesture.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

// SMPL-X joint indices used by the choreographies (skeleton.h has the full list).
namespace joint {
constexpr int64_t kPelvis = 0, kLeftHip = 1, kRightHip = 2, kSpine1 = 3, kLeftKnee = 4, kRightKnee = 5,
                  kSpine2 = 6, kLeftAnkle = 7, kRightAnkle = 8, kSpine3 = 9, kLeftFoot = 10, kRightFoot = 11,
                  kNeck = 12, kLeftCollar = 13, kRightCollar = 14, kHead = 15, kLeftShoulder = 16,
                  kRightShoulder = 17, kLeftElbow = 18, kRightElbow = 19, kLeftWrist = 20, kRightWrist = 21;
inline int64_t wrist(Side s) { return s == Side::kLeft ? kLeftWrist : kRightWrist; }
inline int64_t elbow(Side s) { return s == Side::kLeft ? kLeftElbow : kRightElbow; }
inline int64_t shoulder(Side s) { return s == Side::kLeft ? kLeftShoulder : kRightShoulder; }
inline int64_t hip(Side s) { return s == Side::kLeft ? kLeftHip : kRightHip; }
inline int64_t knee(Side s) { return s == Side::kLeft ? kLeftKnee : kRightKnee; }
inline int64_t ankle(Side s) { return s == Side::kLeft ? kLeftAnkle : kRightAnkle; }
inline int64_t foot(Side s) { return s == Side::kLeft ? kLeftFoot : kRightFoot; }
}  // namespace joint

inline Side other(Side s) { return s == Side::kLeft ? Side::kRight : Side::kLeft; }
// +1 for the left side, -1 for the right: the sign of the body's x (left) axis on that side.
inline double side_sign(Side s) { return s == Side::kLeft ? 1.0 : -1.0; }

// Weight of a layer over time: 0 before start, eased up to 1 at arrive, 1 until leave, eased
// down to 0 at end (smoothstep, so the layer starts and stops with zero velocity).
struct INTERACT2AR_API Envelope {
  double start = 0, arrive = 0, leave = 0, end = 0;  // seconds, non-decreasing
  double weight(double t) const;
  bool active(double t) const { return t >= start && t <= end; }
  // An envelope that rises over `ease` seconds from `from` and falls over `ease` before `to`.
  static Envelope span(double from, double to, double ease);
};

INTERACT2AR_API double smoothstep(double u);
INTERACT2AR_API double wrap_angle(double a);  // to (-pi, pi]
// Heading (yaw about +Y, 0 = +Z) that faces from (x0, z0) towards (x1, z1).
INTERACT2AR_API double heading_towards(double x0, double z0, double x1, double z1);

// One person's frames at a fixed rate, built forward in time.
class INTERACT2AR_API Track {
 public:
  Track(const Rig& rig, double fps, double x, double z, double yaw);

  double fps() const { return fps_; }
  double duration() const { return static_cast<double>(frames_.size() - 1) / fps_; }
  size_t size() const { return frames_.size(); }
  std::vector<Pose>& frames() { return frames_; }
  const std::vector<Pose>& frames() const { return frames_; }
  // Ground position and heading of the last frame.
  double x() const;
  double z() const;
  double yaw() const;

  // Stands still for `seconds` (rising back to full height first when the track ends in a walk,
  // which keeps the knees bent).
  void hold(double seconds);
  void hold_until(double seconds);  // no-op when already that long
  // Walks to (x, z) and ends facing `end_yaw` (the walk's own ease, planted feet).
  void walk_to(double x, double z, double end_yaw, const GaitOptions& gait);
  void turn_to(double yaw, const GaitOptions& gait);

 private:
  void append(Pose pose);  // with relaxed hands: the rest pose's are flat
  void walk_once(double x, double z, double end_yaw, const GaitOptions& gait);

  const Rig* rig_;
  double fps_;
  std::vector<Pose> frames_;
  bool ends_in_walk_ = false;
};

// World poses of every frame (for targets on a partner's body).
INTERACT2AR_API std::vector<WorldPose> world_poses(const Rig& rig, const std::vector<Pose>& poses);
// The world pose of `world` at time t (nearest frame, clamped).
INTERACT2AR_API const WorldPose& at_time(const std::vector<WorldPose>& world, double t, double fps);

// Bends the spine (split evenly over spine1-3) by `forward` (rad, + bows forward), `side`
// (+ towards the left) and `twist` (+ turns the chest to the left), weighted by the envelope.
INTERACT2AR_API void lean(std::vector<Pose>& poses, double fps, const Envelope& env, double forward, double side = 0,
                          double twist = 0);

// Moves the pelvis by `offset(t)` (metres, in the body's axes: x left, y up, z forward) and tilts
// it by `pitch` (+ forward), weighted by the envelope, and re-solves both legs so the ankles stay
// where they were (feet flat): crouching, sitting, recoiling, swaying over planted feet.
INTERACT2AR_API void shift_pelvis(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                                  const std::function<Vec3(double t)>& offset, double pitch = 0);

// shift_pelvis towards a world point: the pelvis joint moves to target(t) at full weight.
INTERACT2AR_API void shift_pelvis_towards(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                                          const std::function<Vec3(double t)>& target, double pitch = 0);

// Sitting on the floor: the pelvis drops to `height` above the floor behind the feet, which stay
// planted with the knees up; `lean_back` tilts the trunk back (rad).
INTERACT2AR_API void sit_on_floor(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                                  double height = 0.12, double lean_back = 0.25);

// Turns the neck and head (half each) so the face points at target(t), weighted by the envelope.
INTERACT2AR_API void look_at(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env,
                             const std::function<Vec3(double t)>& target);

// Moves one foot's ankle to target(t) by leg IK (knee bending forward), weighted by the envelope;
// the other leg is untouched. For kicks and steps onto something.
INTERACT2AR_API void leg_reach(const Rig& rig, std::vector<Pose>& poses, double fps, const Envelope& env, Side side,
                               const std::function<Vec3(double t)>& target);

// Small idle motion over every frame: breathing, weight shifts of the trunk and head, a few
// degrees at most, from random phases and amplitudes drawn from `seed`.
INTERACT2AR_API void idle_motion(std::vector<Pose>& poses, double fps, uint64_t seed, double amplitude = 1.0);

}  // namespace interact2ar::synth
