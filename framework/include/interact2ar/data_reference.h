// The data's motion next to a sample's: a generated "two people shake hands" is judged against
// the training data's handshakes, not against a number remembered from elsewhere.
//
// A prompt is matched to the action whose training descriptions share the most telling words
// with it (each shared word weighted by the inverse of how many actions use it); the reference is the mean
// motion statistics (motion/statistics.h) of one seeded crop, as long as the sample, of every
// training sequence of that action. generate writes it beside each sample's own statistics in
// generate.json, and the quickstart checks motion energy against it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "interact2ar/data/interx.h"
#include "interact2ar/export.h"
#include "interact2ar/motion/statistics.h"

namespace interact2ar {

struct INTERACT2AR_API DataReference {
  std::string action;            // the matched action's name
  int64_t sequences = 0;         // training sequences of it that were cropped
  int64_t frames = 0;            // frames per crop (shorter sequences: whole)
  motion::MotionStatistics statistics;

  nlohmann::json to_json() const;
};

// The action of `split` whose descriptions share the most telling words with `prompt` (ties:
// the lowest action index); -1 when none shares a word that not every action uses.
INTERACT2AR_API int64_t nearest_action(const data::DatasetSplit& split, const std::string& prompt);

// The reference for `prompt` from `split` (crops of `frames` frames, seeded); none when no action matches.
INTERACT2AR_API std::optional<DataReference> data_reference(const data::DatasetSplit& split, const std::string& prompt, int64_t frames,
                                                            double fps, uint64_t seed);

// The split `split` ("train", "val", "test") of the data a checkpoint was trained on (its
// resolved configuration's "data": the same actions and preprocessing), or none when that folder
// is not readable here (a checkpoint from another machine).
INTERACT2AR_API std::optional<data::DatasetSplit> dataset_split_of(const nlohmann::json& checkpoint_config, const std::string& split);
inline std::optional<data::DatasetSplit> training_split_of(const nlohmann::json& checkpoint_config) {
  return dataset_split_of(checkpoint_config, "train");
}

}  // namespace interact2ar
