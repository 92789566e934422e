// text_encoder.glove_transformer: frozen GloVe word vectors (text/glove.h), a learned
// projection, sinusoidal positions and a small trainable transformer; per-token features and a
// pooled sentence vector (masked mean or learned attention weights, then a linear map; optionally plus
// a linear map of the mean word vector). The text encoder the denoisers
// condition on; it lives with them (plugins/denoisers/) since the plugin families are fixed.
#pragma once

#include <memory>
#include <string>

#include "interact2ar/options.h"
#include "interact2ar/text_encoder.h"

namespace interact2ar::plugins {

class GloveTransformerEncoder : public TextEncoder {
 public:
  struct Options {
    std::string cache;          // "" = text::default_glove_cache()
    int64_t width = 256;        // token feature width
    int64_t layers = 2;
    int64_t heads = 4;
    int64_t ff = 512;
    double dropout = 0.1;
    int64_t max_tokens = 48;
    int64_t pooled_dims = 256;  // the denoiser's condition_dims
    // How the pooled vector weighs the tokens: "mean" (every real token alike) or "attention"
    // (a learned score per token, softmax over the real ones; zero-initialised, so it starts
    // as the mean). A plain mean is dominated by the words every description shares ("the
    // first person and the second person ...") and by the positions.
    std::string pooling = "mean";
    // Adds a linear map of the mean frozen GloVe vector to the pooled vector: a bag-of-words
    // path that tells descriptions apart from the first step, whatever the transformer does.
    bool lexical_skip = false;
    static Options read(OptionReader& reader);
  };
  explicit GloveTransformerEncoder(const Options& options);
  ~GloveTransformerEncoder() override;

  TextFeatures encode(const std::vector<std::string>& texts) override;
  torch::nn::Module& module() override;
  int64_t token_dims() const override { return options_.width; }
  int64_t pooled_dims() const override { return options_.pooled_dims; }

 private:
  struct Network;
  Options options_;
  std::unique_ptr<Network> network_;
};

}  // namespace interact2ar::plugins
