// The network of every evaluator plugin, in the style of Guo et al. 2022's text-motion feature
// extractors (the evaluator Inter-X and InterMask use):
//   motion  per-frame input features (what the variant looks at: EvaluatorInput) and, with
//           `velocities`, their frame-to-frame differences, normalised with fitted statistics -> a 1-D convolutional movement encoder (two stride-2
//           convolutions: time downsampled by 4) -> a bidirectional GRU over the valid
//           downsampled frames -> both final states -> a linear map to `embedding` (512);
//   text    frozen GloVe word vectors -> a linear map -> a bidirectional GRU over the tokens ->
//           both final states -> a linear map to `embedding`.
// Both embeddings are scaled to unit length, so distances lie in [0, 2] and the contrastive
// training (jobs/train_evaluator.cc) compares cosines. Guo et al.'s part-of-speech one-hots
// are left out: the synthetic texts do not need them.
#pragma once

#include <memory>
#include <string>

#include "interact2ar/evaluator.h"
#include "interact2ar/options.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar::plugins {

enum class EvaluatorInput {
  kPositionsFull,   // global positions of all 55 joints of every person
  kPositionsBody,   // the 22 body joints (pelvis .. wrists)
  kPositionsHands,  // the 30 finger joints
  kRotations,       // the representation itself: root translation and 6D rotations
};

class ContrastiveEvaluator : public Evaluator {
 public:
  struct Options {
    EvaluatorInput input = EvaluatorInput::kPositionsFull;
    std::string cache;            // GloVe cache ("" = the default)
    int64_t people = 2;
    int64_t movement_channels = 256;
    int64_t motion_hidden = 256;  // GRU width per direction
    int64_t text_hidden = 256;
    int64_t embedding = 512;
    double dropout = 0.1;
    int64_t max_tokens = 48;
    // Frame-to-frame differences beside the features: normalised by their own (small) spread,
    // jitter then stands out instead of vanishing under the spread of where joints are.
    bool velocities = true;
    static Options read(OptionReader& reader, EvaluatorInput input);
  };
  explicit ContrastiveEvaluator(const Options& options);
  ~ContrastiveEvaluator() override;

  at::Tensor embed_motion(const at::Tensor& motion, const at::Tensor& frame_valid) override;
  at::Tensor embed_text(const std::vector<std::string>& texts) override;
  void fit_normalisation(const at::Tensor& motion, const at::Tensor& frame_valid) override;
  torch::nn::Module& module() override;
  int64_t embedding_dims() const override { return options_.embedding; }
  std::string input_name() const override;

  // Per-frame input features [B, T, F] of motions [B, T, P, 315] (the differences last; frame 0's
  // are 0).
  at::Tensor input_features(const at::Tensor& motion) const;

 private:
  struct Network;
  Options options_;
  std::unique_ptr<Network> network_;
};

// The plugin spec of one variant (each variant's register.cc calls this).
PluginSpec contrastive_evaluator_spec(std::string id, EvaluatorInput input, std::string description);

}  // namespace interact2ar::plugins
