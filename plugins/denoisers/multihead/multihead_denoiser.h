// denoiser.multihead: Interact2Ar's denoiser. A cooperative encoder (as denoiser.intergen) maps
// the noised motion to a latent that feeds three cooperative heads in parallel, each predicting
// its part of the representation: trajectory (r + root 6D, 9 values), body (21 x 6D) and hands
// (30 x 6D); their outputs are concatenated back into the 315 values.
// Paper sizes ("preset": "paper", the paper's implementation details): trajectory 4 blocks,
// 4 heads, 256/512; the encoder, body and hands 8 blocks, 8 heads, 512/1024.
#pragma once

#include <memory>

#include "interact2ar/denoiser.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class MultiHeadDenoiser : public Denoiser {
 public:
  struct Stack {
    int64_t blocks, heads, latent, ff;
  };
  struct Options {
    std::string preset = "small";
    Stack encoder{2, 4, 128, 256}, trajectory{1, 2, 64, 128}, body{1, 4, 128, 256}, hands{1, 4, 128, 256};
    double dropout = 0.1;
    int64_t condition_dims = 256;
    bool step_free_memory = false;  // "memory_conditioning" (cooperative.h)
    bool input_skip = false;        // "input_skip" (cooperative.h)
    static Options read(OptionReader& reader);
  };
  explicit MultiHeadDenoiser(const Options& options);
  ~MultiHeadDenoiser() override;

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
