// InterMask's motion VQ-VAE (Javed et al., ICLR 2025), shared by the two people: one person's
// motion as a 2-D map (the 315 values as 53 rows of 6 — the translation, the root and the 51
// joints' 6D rotations — over time), encoded by 2-D convolutions that downsample time by 4 and
// the 53 rows to 5 body-part rows, quantised against one codebook into a token map (time / 4 x
// 5 parts), and decoded back. The codebook follows its assignments' running averages, and a code
// no encoding used lately is re-seeded from a random encoding (as the method's quantiser does).
#pragma once

#include <torch/torch.h>

namespace interact2ar::plugins::intermask {

// Rows of the 2-D motion map and body-part rows of the token map.
inline constexpr int64_t kMapRows = 53, kMapChannels = 6, kPartRows = 5;
// Frames per token: two stride-2 convolutions.
inline constexpr int64_t kFramesPerToken = 4;

struct VqOptions {
  int64_t codebook = 256, code_dim = 64, width = 64, depth = 2, dilation_growth = 3;
  double dropout = 0.2;             // in the residual blocks
  double codebook_decay = 0.99;     // running averages of the codebook's assignments
};

// [N, T, 315] -> [N, 6, 53, T] and back.
torch::Tensor to_map(const torch::Tensor& motion);
torch::Tensor from_map(const torch::Tensor& map);

struct ResidualStackImpl : torch::nn::Module {
  ResidualStackImpl(int64_t width, int64_t depth, int64_t dilation_growth, double dropout, bool reverse);
  torch::Tensor forward(torch::Tensor x);
  std::vector<std::pair<torch::nn::Conv2d, torch::nn::Conv2d>> blocks;
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(ResidualStack);

struct Quantised {
  torch::Tensor codes;      // [N, code_dim, 5, T/4] the straight-through quantised encodings
  torch::Tensor ids;        // [N, 5, T/4] int64
  torch::Tensor commitment; // scalar: mean squared distance of the encodings to their codes
  double perplexity = 0;    // of the code usage in this batch
};

struct VqVaeImpl : torch::nn::Module {
  explicit VqVaeImpl(const VqOptions& options);
  torch::Tensor encode(const torch::Tensor& motion);  // [N, T, 315] -> [N, code_dim, 5, T/4]
  // Nearest codes; in training mode (with `generator` for re-seeding) also updates the codebook.
  Quantised quantise(const torch::Tensor& encoded, at::Generator* generator);
  torch::Tensor decode(const torch::Tensor& codes, int64_t frames);  // [N, code_dim, 5, T/4] -> [N, frames, 315]
  torch::Tensor ids_of(const torch::Tensor& motion);  // [N, T, 315] -> [N, 5, T/4] (T a multiple of 4)
  torch::Tensor codes_of(const torch::Tensor& ids);   // [N, 5, T'] -> [N, code_dim, 5, T']

  VqOptions options;
  torch::nn::Sequential encoder_in{nullptr}, encoder_out{nullptr};
  std::vector<std::pair<torch::nn::Conv2d, ResidualStack>> down;
  torch::nn::Sequential decoder_in{nullptr}, decoder_out{nullptr};
  std::vector<std::pair<ResidualStack, torch::nn::Conv2d>> up;
  torch::Tensor codebook, code_sum, code_count, initialised;  // buffers

 private:
  void update_codebook(const torch::Tensor& flat, const torch::Tensor& ids, at::Generator* generator);
};
TORCH_MODULE(VqVae);

}  // namespace interact2ar::plugins::intermask
