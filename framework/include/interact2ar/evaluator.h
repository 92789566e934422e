// Evaluators: contrastive text-motion feature extractors, the instruments of every metric
// (evaluation/metrics.h). A trained evaluator maps a motion and a description to two vectors in
// one embedding space, close when they match.
//
// An evaluator sees motions in world units ([B, T, P, D], the representation de-normalised,
// people in one shared world frame so that where they stand relative to each other counts) with
// a padding mask, and raw description strings; what it looks at (global joint positions of some
// joints, or the rotations themselves) is the plugin's business. It normalises its own input
// features with statistics fitted once on training motions (fit_normalisation), which are part
// of its saved state.
//
// Contract: embed_motion() and embed_text() are called from one thread at a time; grad and
// train/eval mode are the caller's (training calls them in train mode with gradients, evaluation
// in eval mode under NoGradGuard). module() holds everything a checkpoint must restore: weights
// and the fitted normalisation (as buffers), in one order for the same options.
//
// Like denoiser.h this header keeps torch out; the network is reached through module().
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/component.h"
#include "interact2ar/export.h"

namespace torch::nn {
class Module;
}

namespace interact2ar {

class PluginRegistry;

class INTERACT2AR_API Evaluator : public Component {
 public:
  static constexpr PluginKind kind = PluginKind::kEvaluator;
  ~Evaluator() override;

  // [B, E] embeddings of motions [B, T, P, D] (world units); frame_valid [B, T] bool marks the
  // real frames, a prefix of each row (undefined: all). DataError for other shapes.
  virtual at::Tensor embed_motion(const at::Tensor& motion, const at::Tensor& frame_valid) = 0;
  // [B, E] embeddings of descriptions.
  virtual at::Tensor embed_text(const std::vector<std::string>& texts) = 0;
  // Sets the input normalisation from training motions (same shapes as embed_motion).
  virtual void fit_normalisation(const at::Tensor& motion, const at::Tensor& frame_valid) = 0;
  virtual torch::nn::Module& module() = 0;
  virtual int64_t embedding_dims() const = 0;
  // What it looks at, as a short name for tables and logs (e.g. which joints or features).
  virtual std::string input_name() const = 0;
};

}  // namespace interact2ar
