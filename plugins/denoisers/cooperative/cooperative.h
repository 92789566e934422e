// The cooperative transformer shared by denoiser.intergen and denoiser.multihead (InterGen's
// design): one stream per person with shared weights; each block is adaptive-LayerNorm
// self-attention over the person's own tokens, cross-attention from this person to every other
// person's tokens of the block's input (their previous-layer features), and a feed-forward layer;
// the diffusion step and the text condition enter through the adaptive norms. Tokens are the
// clean memory frames (if any) followed by the window frames, each with a sinusoidal encoding of
// its time relative to the window start; invalid tokens (padding, memory before the motion)
// are masked out of every attention.
#pragma once

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "interact2ar/denoiser.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins::cooperative {

struct StackOptions {
  int64_t blocks = 2;
  int64_t heads = 4;
  int64_t latent = 128;
  int64_t ff = 256;
  // Reads blocks/heads/latent/ff under `prefix` (e.g. "encoder_"), defaults from `defaults`.
  static StackOptions read(OptionReader& reader, const std::string& prefix, const StackOptions& defaults, const std::string& what);
};

// LayerNorm without affine parameters, then x * (1 + scale) + shift with (shift, scale) a
// zero-initialised linear function of the embedding: the identity when training starts.
struct AdaLayerNormImpl : torch::nn::Module {
  AdaLayerNormImpl(int64_t dim, int64_t embedding);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& embedding);  // x [N, L, d], embedding [N, e]
  int64_t dim;
  torch::nn::Linear modulation{nullptr};
};
TORCH_MODULE(AdaLayerNorm);

struct AttentionImpl : torch::nn::Module {
  AttentionImpl(int64_t dim, int64_t heads, double dropout);
  // query [N, Lq, d], source [N', Lk, d] with N' dividing N (one source per group of N / N'
  // consecutive queries), allowed [N, 1 or Lq, Lk] bool (true = may attend). A query with
  // nothing allowed gets zeros.
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& source, const torch::Tensor& allowed);
  int64_t heads;
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, out{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(Attention);

struct CooperativeBlockImpl : torch::nn::Module {
  CooperativeBlockImpl(int64_t dim, int64_t heads, int64_t ff, int64_t embedding, double dropout);
  // h [B, P, L, d], embedding [B, e], valid [B, P, L] bool.
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& embedding, const torch::Tensor& valid);
  AdaLayerNorm norm_self{nullptr}, norm_cross{nullptr}, norm_ff{nullptr};
  Attention self_attention{nullptr}, cross_attention{nullptr};
  torch::nn::Linear ff_in{nullptr}, ff_out{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(CooperativeBlock);

struct CooperativeStackImpl : torch::nn::Module {
  CooperativeStackImpl(const StackOptions& options, int64_t embedding, double dropout);
  torch::Tensor forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid);
  torch::nn::ModuleList blocks;
};
TORCH_MODULE(CooperativeStack);

// Sinusoidal encoding [..., dim] of real positions (any sign) or diffusion steps.
torch::Tensor sinusoid(const torch::Tensor& positions, int64_t dim);

// What every cooperative denoiser does before its blocks and after: tokens from the input (window
// and memory frames projected to `latent`, plus time encodings and a memory marker), the
// embedding of step and condition (the condition replaced by a learned null where dropped), the
// validity mask, and the zero-initialised output projection of window tokens.
struct TokenizerImpl : torch::nn::Module {
  TokenizerImpl(int64_t features, int64_t latent, int64_t condition_dims);
  struct Tokens {
    torch::Tensor h;          // [B, P, M + T, latent]
    torch::Tensor valid;      // [B, P, M + T] bool
    torch::Tensor embedding;  // [B, latent]
    int64_t memory = 0;       // M: the first M tokens are memory
  };
  Tokens forward(const DenoiserInput& input);
  int64_t latent;
  torch::nn::Linear input{nullptr}, condition{nullptr}, time_in{nullptr}, time_out{nullptr};
  torch::Tensor null_condition, memory_marker;
};
TORCH_MODULE(Tokenizer);

// Final adaptive norm and a zero-initialised linear map of the window tokens to `out` values:
// a new denoiser predicts zeros (the dataset mean in normalised units).
struct OutputHeadImpl : torch::nn::Module {
  OutputHeadImpl(int64_t latent, int64_t embedding, int64_t out);
  // h [B, P, L, d] -> [B, T, P, out] of the last T tokens.
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& embedding, int64_t window);
  AdaLayerNorm norm{nullptr};
  torch::nn::Linear proj{nullptr};
};
TORCH_MODULE(OutputHead);

}  // namespace interact2ar::plugins::cooperative
