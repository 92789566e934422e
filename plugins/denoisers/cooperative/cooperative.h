// The cooperative transformer shared by denoiser.intergen and denoiser.multihead (InterGen's
// design): one stream per person with shared weights; each block is adaptive-LayerNorm
// self-attention over the person's own tokens, cross-attention from this person to every other
// person's tokens of the block's input (their previous-layer features), and a feed-forward layer;
// the diffusion step and the text condition enter through the adaptive norms. Tokens are the
// clean memory frames (if any) followed by the window frames, each with a sinusoidal encoding of
// its time relative to the window start; invalid tokens (padding, memory before the motion)
// are masked out of every attention.
//
// Memory conditioning ("memory_conditioning"):
//   per_step   memory tokens are tokens like the window's: they attend to the window too and
//              their norms see the step and the text, so every call recomputes them;
//   step_free  memory tokens attend only to memory and their norms see a learned memory
//              embedding (neither step nor text), so their keys and values are the same at every
//              denoising step of a window and in both guidance halves: cache_memory() computes
//              them once per window (StepFreeMemory). The window tokens attend to both.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/autocast.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins::cooperative {

enum class MemoryConditioning { kPerStep, kStepFree };
MemoryConditioning read_memory_conditioning(OptionReader& reader);

// "input_skip": each output head adds its part of x_t times a gain per feature that it learns
// from the step and text embedding (zero at the start), so that copying a clean input costs the
// network nothing where the stacks would otherwise have to learn an identity. Off by default:
// checkpoints made without it keep their layout.
bool read_input_skip(OptionReader& reader);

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

// An attention's projected keys and values, [N', 1, heads, L, d / heads] each.
struct KeysValues {
  torch::Tensor k, v;
};
// `prefix`'s keys before `rest`'s (the same N').
KeysValues concatenated(const KeysValues& prefix, const KeysValues& rest);

// Row (b, p) of `t` ([B P, ...], person-major) replaced by the rows of every other person of
// sample b, in person order, concatenated along `dim` (>= 1): what person p's cross-attention reads.
// For two people, the other one's rows.
torch::Tensor others_of(const torch::Tensor& t, int64_t P, int64_t dim);

struct AttentionImpl : torch::nn::Module {
  AttentionImpl(int64_t dim, int64_t heads, double dropout);
  // query [N, Lq, d], source [N', Lk, d] with N' dividing N (one source per group of N / N'
  // consecutive queries), allowed [N, 1 or Lq, Lk] bool (true = may attend). A query with
  // nothing allowed gets zeros.
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& source, const torch::Tensor& allowed);
  KeysValues keys_values(const torch::Tensor& source);  // source [N', Lk, d]
  torch::Tensor attend(const torch::Tensor& query, const KeysValues& source, const torch::Tensor& allowed);
  int64_t heads;
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, out{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(Attention);

// What a block's (step-free) memory tokens offer the window's: the keys and values of their
// self-attention source and cross-attention source ([B P, 1, H, M, dh] each, person-major).
struct MemoryKeys {
  KeysValues self, cross;
};

// Tokens whose attention also reaches a block's memory keys (step-free memory); valid [B, P, M].
struct MemoryPrefix {
  const MemoryKeys& keys;
  const torch::Tensor& valid;
};

struct CooperativeBlockImpl : torch::nn::Module {
  CooperativeBlockImpl(int64_t dim, int64_t heads, int64_t ff, int64_t embedding, double dropout);
  // h [B, P, L, d], embedding [B, e], valid [B, P, L] bool. With `prefix`, the attention also
  // reaches those memory keys; with `keys_out`, this block's own keys go there.
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& embedding, const torch::Tensor& valid,
                        const MemoryPrefix* prefix = nullptr, MemoryKeys* keys_out = nullptr);
  AdaLayerNorm norm_self{nullptr}, norm_cross{nullptr}, norm_ff{nullptr};
  Attention self_attention{nullptr}, cross_attention{nullptr};
  torch::nn::Linear ff_in{nullptr}, ff_out{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(CooperativeBlock);

struct CooperativeStackImpl : torch::nn::Module {
  CooperativeStackImpl(const StackOptions& options, int64_t embedding, double dropout);
  torch::Tensor forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid);
  // Step-free memory: memory tokens h [B, P, M, d] through every block on their own, each
  // block's keys appended to `keys`; returns the memory's output features.
  torch::Tensor memory_forward(torch::Tensor h, const torch::Tensor& memory_embedding, const torch::Tensor& valid, std::vector<MemoryKeys>& keys);
  // Window tokens whose blocks also attend to the memory keys (one per block) of memory_forward().
  torch::Tensor window_forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid,
                               const std::vector<MemoryKeys>& keys, const torch::Tensor& memory_valid);
  torch::nn::ModuleList blocks;
};
TORCH_MODULE(CooperativeStack);

// Sinusoidal encoding [..., dim] of real positions (any sign) or diffusion steps.
torch::Tensor sinusoid(const torch::Tensor& positions, int64_t dim);

// Every linear layer of these networks runs through this (autocast.h: under bf16 autocast its
// weight is cast once per scope instead of once per call).
inline torch::Tensor linear(const torch::nn::Linear& layer, const torch::Tensor& x) { return autocast_linear(x, layer->weight, layer->bias); }

// What every cooperative denoiser does before its blocks and after: tokens from the input (window
// and memory frames projected to `latent`, plus time encodings and a memory marker), the
// embedding of step and condition (the condition replaced by a learned null where dropped), the
// validity mask, and the zero-initialised output projection of window tokens.
// Step-free memory adds a learned memory embedding, the memory tokens' only conditioning.
struct TokenizerImpl : torch::nn::Module {
  TokenizerImpl(int64_t features, int64_t latent, int64_t condition_dims, MemoryConditioning memory_conditioning);
  struct Tokens {
    torch::Tensor h;          // [B, P, L, latent]
    torch::Tensor valid;      // [B, P, L] bool
  };
  // Per-step memory: the memory tokens (if any) followed by the window's, L = M + T.
  Tokens forward(const DenoiserInput& input);
  Tokens window_tokens(const DenoiserInput& input);  // L = T
  Tokens memory_tokens(const DenoiserInput& input);  // L = M
  torch::Tensor embedding(const DenoiserInput& input);  // [B, latent]: step and condition
  torch::Tensor memory_embedding_for(int64_t batch);    // [B, latent], step-free only
  int64_t latent;
  MemoryConditioning memory_conditioning;
  torch::nn::Linear input{nullptr}, condition{nullptr}, time_in{nullptr}, time_out{nullptr};
  torch::Tensor null_condition, memory_marker, memory_embedding;
};
TORCH_MODULE(Tokenizer);

// Final adaptive norm and a zero-initialised linear map of the window tokens to `out` values:
// a new denoiser predicts zeros (the dataset mean in normalised units).
struct OutputHeadImpl : torch::nn::Module {
  OutputHeadImpl(int64_t latent, int64_t embedding, int64_t out, bool input_skip = false);
  // h [B, P, L, d] -> [B, T, P, out] of the last T tokens; with the input skip, plus the gain
  // times x_t_part [B, T, P, out] (this head's slice of x_t).
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& embedding, int64_t window, const torch::Tensor& x_t_part = {});
  AdaLayerNorm norm{nullptr};
  torch::nn::Linear proj{nullptr};
  torch::nn::Linear skip{nullptr};  // defined with the input skip
};
TORCH_MODULE(OutputHead);

// The step-free memory's keys and values for every block of a network's stacks (in the
// network's order), with the memory tensors they were made from: a forward() on another memory
// is refused, not silently given these keys.
struct StepFreeMemory : MemoryCache {
  explicit StepFreeMemory(const DenoiserInput& input);
  // input.memory_cache as a StepFreeMemory made from input's memory, or a DataError.
  static std::shared_ptr<const StepFreeMemory> handed_in(const DenoiserInput& input);
  bool made_from(const DenoiserInput& input) const;
  torch::Tensor memory, offsets, memory_valid;
  int64_t memory_version, offsets_version, valid_version;
  torch::Tensor valid;  // [B, P, M] bool
  std::vector<std::vector<MemoryKeys>> stacks;
};

// A StepFreeMemory of `input` with its validity and `stacks` empty slots, and the memory tokens
// and memory embedding its stacks start from: the denoiser runs them and fills the slots.
struct StepFreeStart {
  std::shared_ptr<StepFreeMemory> memory;
  torch::Tensor h, embedding;
};
StepFreeStart start_step_free_memory(TokenizerImpl& tokenizer, const DenoiserInput& input, size_t stacks);

// The window's denoising needs the memory as step-free memory (memory present, step_free).
bool uses_step_free_memory(MemoryConditioning conditioning, const DenoiserInput& input);

}  // namespace interact2ar::plugins::cooperative
