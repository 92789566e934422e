// The 40 Inter-X actions as procedural two-person choreographies, with their descriptions.
//
// Each action is an actor and a reactor: blocking (approach, turn to face, step back, walk
// away), then the action's layers (synth/choreography.h) with contacts computed on the
// partner's body, and the reactor's response. Every sequence draws its own variation from its
// seed: distances and facing, speed and tempo, which hand or leg, repetitions, timing offsets,
// the actor's ending, idle motion; the three descriptions are written from those same draws
// (several paraphrase templates per action), so the text says what the motion shows.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/synth/rig.h"

namespace interact2ar::synth {

struct INTERACT2AR_API SynthSequence {
  int64_t action = -1;
  std::array<std::vector<Pose>, 2> people;  // P1, P2 at `fps`, equal lengths
  double fps = 30;
  std::vector<std::string> texts;           // three different descriptions
  // Pelvis-to-pelvis distance below which the two bodies would interpenetrate in this action
  // (hugging and carrying bring pelvises closer than a handshake).
  double min_pelvis_distance = 0.3;
  nlohmann::json parameters;                 // the variation drawn, for reports and tests
};

inline constexpr int64_t kSynthActions = 40;

// Minimum pelvis-to-pelvis distance of an action: closer means the two bodies interpenetrate.
INTERACT2AR_API double synth_min_pelvis_distance(int64_t action);

// Choreographs one sequence of `action` (0-39, interx_actions() order) from `seed`. Deterministic.
INTERACT2AR_API SynthSequence choreograph(const Rig& rig, int64_t action, uint64_t seed, double fps = 30);

}  // namespace interact2ar::synth
