// Synthetic Inter-X: writes a whole procedural dataset in the Inter-X on-disk layout.
//
//   <out>/motions/<id>/P1.npz, P2.npz   SMPL-X axis-angle parameters at 120 fps (the layout
//                                       data/interx.h reads; choreographed at 30 fps and
//                                       interpolated, so the reader's 30 fps frames are the keys)
//   <out>/texts/<id>.txt                three descriptions
//   <out>/splits/{train,val,test}.txt   split by group (performer pair), about 80 / 5 / 15
//   <out>/synth.json                    the resolved options, counts and plausibility summary
// Ids are GgggTtttAaaaRrrr: group, take, action, repetition. Actions are dealt round-robin, so
// every action has the same count (+-1); sequences are dealt to groups at random (balanced), so
// every split holds every action once the dataset has a few sequences per action. Every sequence passes the
// plausibility checks (synth/plausibility.h) or is choreographed again from a derived seed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/options.h"
#include "interact2ar/synth/plausibility.h"

namespace interact2ar::synth {

// Recorded in synth.json: the same options make the same data only with the same generator.
// Bumped whenever a change to the choreographies or texts changes what they make (2: symmetric
// subjects sometimes written "two people").
inline constexpr int kSynthGeneratorVersion = 2;

struct INTERACT2AR_API SynthDatasetOptions {
  std::filesystem::path out;
  std::string preset = "quickstart";  // "quickstart" (1,500 sequences) | "interx" (11,388) | "custom"
  int64_t sequences = 0;              // 0: the preset's count (required for "custom")
  uint64_t seed = 0;
  bool compress = true;               // deflate the npz files (Inter-X's are compressed)
  int64_t max_attempts = 20;          // choreographies tried per sequence before giving up
  PlausibilityLimits limits;

  // Sequences of a preset; ConfigError for an unknown preset name.
  static int64_t preset_sequences(const std::string& preset);
  int64_t resolved_sequences() const;
  nlohmann::json to_json() const;
};

struct INTERACT2AR_API SynthDatasetReport {
  int64_t sequences = 0;
  int64_t groups = 0;
  std::map<std::string, int64_t> split_sequences;
  int64_t retries = 0;            // choreographies rejected by the plausibility checks
  double seconds = 0;
  PlausibilityReport worst;       // the worst figure of each kind over the dataset
  nlohmann::json to_json() const;
};

// GgggTtttAaaaRrrr for a group (from 1), take (from 0) and action.
INTERACT2AR_API std::string synth_sequence_id(int64_t group, int64_t take, int64_t action);
INTERACT2AR_API int64_t synth_group_count(int64_t sequences);
// The ids of a dataset of `sequences` sequences (index i has action i % 40), and the seed of a
// sequence's attempt (0: first choreography; later ones after plausibility rejections).
INTERACT2AR_API std::vector<std::string> synth_sequence_ids(int64_t sequences, uint64_t seed);
INTERACT2AR_API uint64_t synth_sequence_seed(uint64_t seed, const std::string& id, int64_t attempt);
// The group (1..groups) of each sequence: balanced, shuffled by `seed`.
INTERACT2AR_API std::vector<int64_t> synth_sequence_groups(int64_t sequences, int64_t groups, uint64_t seed);
// Groups of the val and test splits (the rest is train), drawn from `seed`.
INTERACT2AR_API std::map<int64_t, std::string> synth_group_splits(int64_t groups, uint64_t seed);

// Writes the dataset (TBB-parallel, progress on stderr). Refuses an `out` folder that holds
// anything but an earlier synthetic dataset. IoError / DataError on failure.
INTERACT2AR_API SynthDatasetReport write_synthetic_interx(const SynthDatasetOptions& options);

}  // namespace interact2ar::synth
