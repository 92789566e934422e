// denoiser.intergen: InterGen's cooperative denoiser (Liang et al. 2024) — one weight-sharing
// stream per person, each block adaptive-LayerNorm self-attention, cross-attention to the other
// people, feed-forward; step and text through the adaptive norms; zero-initialised output.
// Paper size: 8 blocks, 8 heads, latent 512, feed-forward 1024 ("preset": "paper").
#pragma once

#include <memory>

#include "interact2ar/denoiser.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class InterGenDenoiser : public Denoiser {
 public:
  struct Options {
    std::string preset = "small";
    int64_t blocks = 2, heads = 4, latent = 128, ff = 256;
    double dropout = 0.1;
    int64_t condition_dims = 256;
    bool step_free_memory = false;  // "memory_conditioning" (cooperative.h)
    bool input_skip = false;        // "input_skip" (cooperative.h)
    static Options read(OptionReader& reader);
  };
  explicit InterGenDenoiser(const Options& options);
  ~InterGenDenoiser() override;

  at::Tensor forward(const DenoiserInput& input) override;
  torch::nn::Module& module() override;
  int64_t features() const override;
  int64_t condition_dims() const override { return options_.condition_dims; }
  std::shared_ptr<const MemoryCache> cache_memory(const DenoiserInput& input) override;

 private:
  struct Network;
  Options options_;
  std::unique_ptr<Network> network_;
};

}  // namespace interact2ar::plugins
