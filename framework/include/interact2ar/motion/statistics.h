// Motion statistics: the numbers a reader checks before believing an FID. How fast the joints
// move and accelerate, how jerky the motion is, how much the feet skate where they should be
// planted, how far the people sink into the floor and into each other, and how close they come.
//
// Every figure is computed on global joint positions [T, P, 55, 3] (motion/kinematics.h, metres,
// Y up, floor at y = 0) at a frame rate, for one motion; evaluate and generate report them per
// method and per action next to the data's (accumulate_statistics pools several motions).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/motion/quality.h"

namespace interact2ar::motion {

struct INTERACT2AR_API MotionStatistics {
  double mean_speed = 0;          // m/s: |first difference| x fps, mean over frames, people and the 55 joints
  double mean_acceleration = 0;   // m/s^2: |second difference| x fps^2, same mean
  double mean_jerk = 0;           // m/s^3: |third difference| x fps^3, same mean (what measure_seams compares)
  double jerk_median = 0;         // m/s^3: median of the per-frame jerk (frame_jerk: largest joint, L1 over xyz)
  double jerk_p95 = 0;            // m/s^3: its 95th percentile
  double foot_skating = 0;        // m/s: horizontal foot speed on contact frames (detect_foot_contacts)
  double floor_penetration = 0;   // m: mean over frames and people of the lowest joint's depth below the floor (0 above)
  double person_penetration = 0;  // m: mean over frames of the deepest overlap of two people's body capsules (0 apart; one person: 0)
  double closest_approach = 0;    // m: the smallest distance between joints of two different people over the motion (one person: 0)

  nlohmann::json to_json() const;
  static MotionStatistics from_json(const nlohmann::json& j);
};

// The names of the figures, in to_json's keys and in the order tables show them; with each
// figure's value by key (a table column per key, a bar chart per key).
INTERACT2AR_API const std::vector<std::string>& statistics_keys();
INTERACT2AR_API double statistic(const MotionStatistics& s, const std::string& key);

// The statistics of one motion's joint positions [T, P, 55, 3] (T >= 4) at `fps`.
INTERACT2AR_API MotionStatistics motion_statistics(const at::Tensor& positions, double fps,
                                                   const ContactOptions& contacts = ContactOptions());

// Per frame, the smallest distance between joints of two different people ([T, P, 55, 3] -> [T];
// one person: infinity). Its minimum over the frames is closest_approach.
INTERACT2AR_API at::Tensor closest_distance_per_frame(const at::Tensor& positions);

// The body as capsules for person_penetration: one per bone of the 22-joint SMPL body, from the
// parent joint to `joint`, with a radius (m) of a typical adult's limb or trunk there.
struct BodyCapsule {
  int64_t parent, joint;
  double radius;
};
INTERACT2AR_API const std::vector<BodyCapsule>& body_capsules();

// The smallest distance between segments [a0, a1] and [b0, b1] (points as 3 doubles).
INTERACT2AR_API double segment_distance(const double* a0, const double* a1, const double* b0, const double* b1);

// The mean of several motions' statistics (each motion weighs the same), e.g. one action's.
class INTERACT2AR_API StatisticsMean {
 public:
  void add(const MotionStatistics& s);
  int64_t count() const { return count_; }
  MotionStatistics mean() const;

 private:
  MotionStatistics sum_;
  int64_t count_ = 0;
};

}  // namespace interact2ar::motion
