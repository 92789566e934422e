// A procedural walk with planted feet, for the synthetic data.
//
// The pelvis travels a straight line with eased start and stop; the feet alternate, each
// planted at a fixed point on the floor while in stance (so it does not slide) and swung on a
// smooth arc to its next footprint; legs reach their ankle targets by two-bone IK with the knee
// bending forward, feet stay flat and turned with the body, arms swing against the legs. The
// body turns from its start heading to the walking direction at the start and to `end_yaw`
// at the end. The floor is y = 0 and the lowest rest-pose joint of the feet stands on it.
//
// Known limitation: feet stay flat through the whole stance (no heel-off / toe-off), so the
// pelvis walks 4.5 cm low to keep the trailing and leading legs out of full extension, which
// gives a slightly crouched walk (about 35-40 degrees of stance knee flexion). Rolling the foot
// over the toes at push-off would allow a straighter leg.
#pragma once

#include <vector>

#include "interact2ar/export.h"
#include "interact2ar/synth/hand_shapes.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

struct INTERACT2AR_API GaitOptions {
  double speed = 1.1;         // m/s along the path
  double step_length = 0.6;   // m, the longest stride a foot may make
  double foot_lift = 0.07;    // m at mid-swing
  double pelvis_bob = 0.015;  // m, twice per stride
  double arm_swing = 0.35;    // rad at the shoulders
  bool backwards = false;     // walk facing away from the direction of travel (stepping back),
                              // with steps 0.7 x step_length
};

// Standing height of `trans.y` that puts the feet on the floor, and the heading (yaw about +Y,
// 0 = facing +Z) of a root rotation.
INTERACT2AR_API double standing_height(const Rig& rig);
INTERACT2AR_API Quat yaw_rotation(double yaw);

// A standing pose at ground position (x, z) facing `yaw`, arms relaxed at the sides.
INTERACT2AR_API Pose standing_pose(const Rig& rig, double x, double z, double yaw);

// Puts one leg's ankle at `ankle` with the foot's world rotation `foot` (flat feet: a yaw). The
// leg is first turned from the hip to the foot's heading and then solved by two-bone IK with
// the knee bending that way, so a foot turned against the pelvis (mid-turn) rotates the leg at
// the hip instead of twisting the ankle.
INTERACT2AR_API void solve_leg(const Rig& rig, Pose& pose, Side side, const Vec3& ankle, const Quat& foot);

// Frames (at `fps`) of a walk from (start_x, start_z, start_yaw) to (goal_x, goal_z), ending
// facing `end_yaw`. The last frame stands with both feet planted. At least one frame.
INTERACT2AR_API std::vector<Pose> walk(const Rig& rig, double start_x, double start_z, double start_yaw, double goal_x,
                                       double goal_z, double end_yaw, const GaitOptions& options, double fps);

}  // namespace interact2ar::synth
