// Finger poses for the synthetic data: named hand shapes as per-finger curl amounts, blendable.
//
// A curl of 0 is the flat hand of the rest pose, 1 a full fist for that finger. Curls turn each
// finger joint about its flexion axis (bone direction x palm normal, so fingers close towards the
// palm for both hands); the thumb folds across the palm. Shapes: open, fist, point, thumb_up,
// grasp, rock (= fist), paper (= open, fingers together), scissors, wave (open, spread),
// relaxed (slightly curled, the idle hand).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "interact2ar/export.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

// Curl of thumb, index, middle, ring, pinky.
struct INTERACT2AR_API HandShape {
  std::array<double, 5> curl{};
  double spread = 0.0;  // fingers fanned out (radians at the first joints), for wave
};

INTERACT2AR_API const std::vector<std::string>& hand_shape_names();
// DataError for an unknown name (with the nearest names).
INTERACT2AR_API HandShape hand_shape(const std::string& name);
INTERACT2AR_API HandShape blend(const HandShape& a, const HandShape& b, double t);

enum class Side { kLeft, kRight };

// Writes the 15 finger joints of one hand into `pose` (wrist and arm untouched).
INTERACT2AR_API void apply_hand_shape(const Rig& rig, Pose& pose, Side side, const HandShape& shape);

}  // namespace interact2ar::synth
