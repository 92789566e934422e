// Physical plausibility of two-person motion: the figures the synthetic generator enforces on
// every sequence and `data stats` reports for any dataset in the Inter-X layout.
//
// Measured on global joint positions at the dataset rate (30 fps) with the floor at y = 0:
//   floor          lowest foot joint (ankles, toes) over all frames; penetration is -min
//   foot contact   a frame where an ankle is within `contact_height` of its standing height
//                  (rest ankle height above the lowest rest foot joint), on this frame and the
//                  previous one; foot speed = horizontal ankle speed on those frames
//   interpenetration  horizontal pelvis-to-pelvis distance, minimum over frames
//   joint limits   the angle of every local joint rotation against a per-joint maximum, and the
//                  knees never bending backwards (hyperextension beyond 0.1 rad)
//   smoothness     largest joint speed and acceleration (finite differences); finger joints
//                  are allowed 1.5x the body's limits and reported divided by 1.5
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

struct INTERACT2AR_API PlausibilityLimits {
  double floor_penetration = 0.01;  // m, deepest a foot joint may go below the floor
  double contact_height = 0.01;     // m above the standing ankle height
  double contact_speed_mean = 0.02; // m/s, mean ankle slide over contact frames
  double contact_speed_max = 0.25;  // m/s, worst single contact frame
  double max_joint_speed = 8.0;     // m/s
  double max_joint_acceleration = 200.0;  // m/s^2 (a jump between frames shows here first)
  double joint_limit_tolerance = 0.0;     // rad allowed beyond the per-joint maxima
};

struct INTERACT2AR_API PlausibilityReport {
  int64_t frames = 0;
  double min_foot_height = 0;        // m (negative: below the floor)
  int64_t contact_frames = 0;        // ankle-frames in contact
  double contact_speed_mean = 0;     // m/s
  double contact_speed_max = 0;      // m/s
  double min_pelvis_distance = 0;    // m (two or more people)
  double max_joint_speed = 0;        // m/s
  double max_joint_acceleration = 0; // m/s^2
  double joint_limit_excess = 0;     // rad beyond the limit, worst joint (0: all within)
  std::string joint_limit_joint;     // name of that joint
  // Violations of `limits`, one line each ("" when plausible).
  std::vector<std::string> violations(const PlausibilityLimits& limits, double min_pelvis_distance) const;
  nlohmann::json to_json() const;
};

// Per-joint maximum rotation angles (rad) used by the joint-limit check.
INTERACT2AR_API const std::vector<double>& joint_angle_limits();

// From rig poses (the generator): people[p][t].
INTERACT2AR_API PlausibilityReport measure_plausibility(const Rig& rig, const std::vector<std::vector<Pose>>& people,
                                                        double fps);
// From a representation [T, P, 315] in world coordinates with the floor at y = 0.
INTERACT2AR_API PlausibilityReport measure_plausibility(const at::Tensor& motion, double fps);

}  // namespace interact2ar::synth
