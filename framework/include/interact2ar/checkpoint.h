// Trained models on disk: the checkpoints the "train" job writes, read back for generation.
//
// A checkpoint (checkpoint.pt, a torch archive) holds the text encoder's and the denoiser's
// parameters, their exponential moving averages, the optimizer state, the step, the random
// generators' states, the dataset's normalisation statistics and frame rate, and the resolved
// experiment configuration (which says which plugins, with which options, to rebuild).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/denoiser.h"
#include "interact2ar/export.h"
#include "interact2ar/text_encoder.h"

namespace interact2ar {

class PluginRegistry;

struct INTERACT2AR_API TrainedModel {
  std::unique_ptr<TextEncoder> text;
  std::unique_ptr<Denoiser> denoiser;
  at::Tensor mean, std;    // [315] normalisation of the representation
  double fps = 30.0;       // the frame rate it was trained at
  // Trained on crops in the ground frame of their first frame, windows in that of the frame
  // before them (motion/ground_frame.h): sampling must feed memory and known frames the same way.
  bool canonical_crops = false;
  int64_t step = 0;
  nlohmann::json config;   // the resolved experiment configuration
};

// Rebuilds the model of `checkpoint` through its plugins and loads its weights: the moving
// averages when `ema` (what generation should use), else the raw weights. Modules are in eval
// mode. IoError naming the file when it is not a readable checkpoint.
INTERACT2AR_API TrainedModel load_trained_model(const std::filesystem::path& checkpoint, const PluginRegistry& registry,
                                                bool ema = true);

}  // namespace interact2ar
