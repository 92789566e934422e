// Gestures of the synthetic choreographies: an arm reaching for a point, usually on the partner.
//
// A reach moves one hand from where the pose has it to a target over [start, arrive] (eased),
// holds it there (with an optional oscillation: patting, waving, shaking) until `leave`, and
// returns by `end`. The target is a function of time, so it can follow a point of the partner's
// body computed by FK on the partner's own frames (body_point). The elbow bends down and out,
// and the hand's shape blends from `shape_moving` to `shape_contact` while it is there.
#pragma once

#include <functional>
#include <vector>

#include "interact2ar/export.h"
#include "interact2ar/synth/hand_shapes.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

// A person's body axes in the world: forward (+Z of the root), up (+Y), left (+X).
struct INTERACT2AR_API BodyFrame {
  Vec3 forward, up, left;
};
INTERACT2AR_API BodyFrame body_frame(const WorldPose& pose);

// joint's world position plus `offset` given in the person's body axes (x left, y up, z forward).
INTERACT2AR_API Vec3 body_point(const WorldPose& pose, int64_t joint, const Vec3& offset = {});

struct INTERACT2AR_API Reach {
  Side side = Side::kRight;
  double start = 0.0, arrive = 0.5, leave = 1.5, end = 2.0;  // seconds, increasing
  std::function<Vec3(double t)> target;                     // world point at time t
  Vec3 oscillation_axis{0, 1, 0};                            // world direction of the oscillation
  double oscillation_amplitude = 0.0;                        // metres, while holding
  double oscillation_hz = 2.0;
  // Where the elbow bends towards, from the shoulder in the body's axes (x towards the reaching
  // side, y up, z forward): down, out and back by default; out and up to reach around a body.
  Vec3 pole{0.5, -0.6, -0.2};
  HandShape shape_moving = hand_shape("relaxed");
  HandShape shape_contact = hand_shape("open");
  // When set, the contact shape at time t (a gesture whose hand shape changes while held).
  std::function<HandShape(double t)> shape_path;
};

// Applies `reach` to frames [0, poses.size()) sampled at `fps`; frames outside [start, end] are
// left as they are. Returns the largest distance by which the hand missed its target while
// holding (0 when every target was within reach).
INTERACT2AR_API double apply_reach(const Rig& rig, std::vector<Pose>& poses, const Reach& reach, double fps);

}  // namespace interact2ar::synth
