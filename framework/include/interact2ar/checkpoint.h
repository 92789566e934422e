// Trained models on disk: the checkpoints the "train" job writes, read back to resume a training
// or to generate.
//
// A checkpoint (checkpoint.pt, a torch archive) holds the text encoder's and the network's (the
// denoiser's, or a learned baseline's: learned_baseline.h) parameters, their exponential moving averages, the optimizer state, the step, the random
// generators' states, the dataset's normalisation statistics and frame rate, and the resolved
// experiment configuration (which says which plugins, with which options, to rebuild). The
// moving averages are stored by index in the order of checkpoint_parameters(): a text encoder or
// denoiser must list its parameters in the same order every time it is built from the same
// options (torch::nn::Module::parameters() does, registration order).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/prediction.h"
#include "interact2ar/export.h"
#include "interact2ar/text_encoder.h"

namespace torch::optim {
class Optimizer;
}
namespace torch::nn {
class Module;
}

namespace interact2ar {

class PluginRegistry;
class LearnedBaseline;

// The archive key of the network a checkpoint holds besides the text encoder.
inline constexpr const char* kDenoiserKey = "denoiser";
inline constexpr const char* kBaselineKey = "baseline";

struct INTERACT2AR_API TrainedModel {
  TrainedModel();
  TrainedModel(TrainedModel&&) noexcept;
  TrainedModel& operator=(TrainedModel&&) noexcept;
  ~TrainedModel();
  std::unique_ptr<TextEncoder> text;
  // Exactly one of the two: a diffusion model's denoiser, or a learned baseline (attached to
  // `text` and the normalisation).
  std::unique_ptr<Denoiser> denoiser;
  std::unique_ptr<LearnedBaseline> baseline;
  at::Tensor mean, std;    // [D] normalisation of the representation
  double fps = 30.0;       // the frame rate it was trained at
  // Trained on crops in the ground frame of their first frame, windows in that of the frame
  // before them (motion/ground_frame.h): sampling must feed memory and known frames the same way.
  bool canonical_crops = false;
  // Trained with this many leading window frames given clean (training.seam_given_frames): seam
  // inpainting then hands the fixed frames to the denoiser clean, as in training. 0: not trained so.
  int64_t seam_given_frames = 0;
  // What its denoiser network outputs (model.prediction); `denoiser` already turns it into x0.
  diffusion::Prediction prediction = diffusion::Prediction::kX0;
  int64_t persons = 2;     // people per motion it was trained on (older checkpoints: Inter-X's two)
  int64_t step = 0;
  nlohmann::json config;   // the resolved experiment configuration
};

// The text encoder's parameters, then the network's: the order of the moving averages.
INTERACT2AR_API std::vector<at::Tensor> checkpoint_parameters(TextEncoder& text, torch::nn::Module& network);
INTERACT2AR_API std::vector<at::Tensor> checkpoint_parameters(TextEncoder& text, Denoiser& denoiser);

// What a training checkpoint holds besides the modules.
struct INTERACT2AR_API TrainingCheckpoint {
  const std::vector<at::Tensor>* averages = nullptr;  // in checkpoint_parameters() order
  torch::optim::Optimizer* optimizer = nullptr;
  at::Generator* generator = nullptr;  // the job's batch generator (the global one is saved too)
  int64_t step = 0;
  nlohmann::json config;               // the resolved experiment configuration
  at::Tensor mean, std;                // [D]
  double fps = 30.0;
  int64_t persons = 2;
};

// Writes the checkpoint to a temporary file and renames it over `file`: a reader (or a crash)
// sees the old checkpoint or the new one, never a partial one. IoError naming the file.
// `network_key`: kDenoiserKey or kBaselineKey.
INTERACT2AR_API void save_training_checkpoint(const std::filesystem::path& file, TextEncoder& text, torch::nn::Module& network,
                                              const char* network_key, const TrainingCheckpoint& state);
INTERACT2AR_API void save_training_checkpoint(const std::filesystem::path& file, TextEncoder& text, Denoiser& denoiser,
                                              const TrainingCheckpoint& state);

// Restores modules, averages, optimizer and both generators from `file`; returns its step.
// IoError naming the file when it does not belong to this experiment.
INTERACT2AR_API int64_t load_training_checkpoint(const std::filesystem::path& file, TextEncoder& text, torch::nn::Module& network,
                                                 const char* network_key, std::vector<at::Tensor>& averages,
                                                 torch::optim::Optimizer& optimizer, at::Generator& generator);
INTERACT2AR_API int64_t load_training_checkpoint(const std::filesystem::path& file, TextEncoder& text, Denoiser& denoiser,
                                                 std::vector<at::Tensor>& averages, torch::optim::Optimizer& optimizer,
                                                 at::Generator& generator);

// The resolved experiment configuration `file` was trained with, without building its model.
// IoError naming the file when it is not a checkpoint.
INTERACT2AR_API nlohmann::json checkpoint_configuration(const std::filesystem::path& file);

// Rebuilds the model of `checkpoint` (its configuration's model.denoiser or model.baseline)
// through its plugins and loads its weights: the moving
// averages when `ema` (what generation should use), else the raw weights. Modules are in eval
// mode. IoError naming the file when it is not a readable checkpoint.
INTERACT2AR_API TrainedModel load_trained_model(const std::filesystem::path& checkpoint, const PluginRegistry& registry,
                                                bool ema = true);

}  // namespace interact2ar
