// Physical-quality measures of motion on global joint positions: foot contacts, foot skating,
// floor penetration, jerk, and how far one motion moved from another.
//
// All take global joint positions [T, P, 55, 3] (motion/kinematics.h, metres, Y up, floor at
// y = floor_height) and the frame rate. They are the "before / after" figures of the foot-contact
// refinement (postprocess.h) and the jerk of the evaluation protocol, defined once here so every
// report uses the same numbers.
#pragma once

#include <cstdint>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar::motion {

// The four foot joints, in the order of every [.., 4] contact tensor: left ankle, right ankle,
// left foot (toes), right foot.
inline constexpr int64_t kFootJoints[4] = {7, 8, 10, 11};

struct INTERACT2AR_API ContactOptions {
  // A foot joint comes into contact on frame t when it is lower than floor_height + its height
  // threshold and slower than the speed threshold; it stays in contact until it rises
  // release_margin above that height or moves faster (hysteresis: a skating foot that bobs a
  // centimetre stays one contact). The ankle sits about 6 cm above the toes in the SMPL-X rest
  // pose, hence two heights. The speed threshold is max(speed, relative_speed x the person's
  // horizontal pelvis speed): generated feet skate at 0.1-0.3 m/s, which must still count as
  // contact, while a swing foot moves at about twice the body's speed. Runs shorter than
  // min_frames are dropped (a swing foot passing low).
  double ankle_height = 0.12;    // m above the floor
  double toe_height = 0.06;      // m above the floor
  double release_margin = 0.03;  // m
  double speed = 0.5;            // m/s (central differences)
  double relative_speed = 0.5;   // x the pelvis's horizontal speed
  int64_t min_frames = 3;
  double floor_height = 0.0;     // m, the floor's y

  static ContactOptions read(OptionReader& reader);
};

// [T, P, 4] bool contact flags of the four foot joints (kFootJoints order).
INTERACT2AR_API at::Tensor detect_foot_contacts(const at::Tensor& positions, double fps, const ContactOptions& options);

struct INTERACT2AR_API QualityReport {
  double foot_skating = 0;        // m/s: mean horizontal speed of foot joints over their contact frames
  double contact_fraction = 0;    // fraction of foot-joint frames in contact
  double penetration_mean = 0;    // m: mean depth below the floor over every foot-joint frame (0 above)
  double penetration_max = 0;     // m: deepest foot joint below the floor
  double jerk = 0;                // m/s^3: mean over frames of the largest joint jerk (L1 over xyz)

  nlohmann::json to_json() const;
};

// contacts: [T, P, 4] bool (detect_foot_contacts, or given); skating is measured on them.
INTERACT2AR_API QualityReport measure_quality(const at::Tensor& positions, const at::Tensor& contacts, double fps,
                                              double floor_height = 0.0);

// Per-frame jerk [T-3, P]: third difference of every joint's position times fps^3, L1 over xyz,
// maximum over joints. Empty first dimension when T < 4.
INTERACT2AR_API at::Tensor frame_jerk(const at::Tensor& positions, double fps);

// Mean Euclidean distance between corresponding joints of two [T, P, 55, 3] tensors, metres.
INTERACT2AR_API double mean_joint_displacement(const at::Tensor& a, const at::Tensor& b);

}  // namespace interact2ar::motion
