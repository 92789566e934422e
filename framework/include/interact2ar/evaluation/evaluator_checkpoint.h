// Trained evaluators on disk: evaluator.pt, written by the "train_evaluator" job and read by
// "evaluate". It holds the evaluator's state (weights and fitted input normalisation), the
// optimizer, the step, the batch generator's state, the crop length and frame rate it was
// trained on, and the resolved experiment configuration (which evaluator plugin to rebuild).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>

#include <ATen/core/Generator.h>
#include <nlohmann/json.hpp>

#include "interact2ar/evaluator.h"
#include "interact2ar/export.h"

namespace torch::optim {
class Optimizer;
}

namespace interact2ar {

class PluginRegistry;

// A trained evaluator, rebuilt through its plugin.
struct INTERACT2AR_API TrainedEvaluator {
  std::unique_ptr<Evaluator> evaluator;
  double fps = 30;
  int64_t frames = 0;      // the crop length it was trained on (evaluate motions of this length)
  int64_t step = 0;
  nlohmann::json config;   // the resolved experiment configuration it was trained with
};

// IoError naming the file when it is not an evaluator checkpoint; the module is in eval mode.
INTERACT2AR_API TrainedEvaluator load_trained_evaluator(const std::filesystem::path& checkpoint, const PluginRegistry& registry);

// What the training writes besides the evaluator itself.
struct INTERACT2AR_API EvaluatorTrainingState {
  torch::optim::Optimizer* optimizer = nullptr;
  at::Generator* generator = nullptr;
  int64_t step = 0;
  nlohmann::json config;
  double fps = 30;
  int64_t frames = 0;
};

// Written to a temporary file and renamed over `file` (never half-written). IoError naming it.
INTERACT2AR_API void save_evaluator_checkpoint(const std::filesystem::path& file, Evaluator& evaluator, const EvaluatorTrainingState& state);

// Restores the evaluator, the optimizer and the generator; returns the step.
INTERACT2AR_API int64_t load_evaluator_training_state(const std::filesystem::path& file, Evaluator& evaluator,
                                                      torch::optim::Optimizer& optimizer, at::Generator& generator);

}  // namespace interact2ar
