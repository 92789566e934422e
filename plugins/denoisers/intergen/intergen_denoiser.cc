#include "intergen_denoiser.h"

#include "../cooperative/cooperative.h"
#include "interact2ar/motion/representation.h"

namespace interact2ar::plugins {

using namespace cooperative;

InterGenDenoiser::Options InterGenDenoiser::Options::read(OptionReader& r) {
  Options o;
  o.preset = r.choice("preset", o.preset, {"small", "paper"}, "sizes to start from: small (trains on 2 cores) or paper (8 blocks, 8 heads, 512/1024)");
  const StackOptions defaults = o.preset == "paper" ? StackOptions{8, 8, 512, 1024} : StackOptions{2, 4, 128, 256};
  const StackOptions s = StackOptions::read(r, "", defaults, "denoiser");
  o.blocks = s.blocks;
  o.heads = s.heads;
  o.latent = s.latent;
  o.ff = s.ff;
  o.dropout = r.get<double>("dropout", o.dropout, "dropout in attention and feed-forward layers", Bounds::in_range(0.0, 0.9));
  o.condition_dims = r.get<int64_t>("condition_dims", o.condition_dims, "width of the text condition vector (the text encoder's output)", Bounds::in_range(1, 8192));
  return o;
}

struct InterGenDenoiser::Network : torch::nn::Module {
  explicit Network(const Options& o) {
    const StackOptions s{o.blocks, o.heads, o.latent, o.ff};
    tokenizer = register_module("tokenizer", Tokenizer(motion::kFeatures, o.latent, o.condition_dims));
    stack = register_module("stack", CooperativeStack(s, o.latent, o.dropout));
    output = register_module("output", OutputHead(o.latent, o.latent, motion::kFeatures));
  }
  Tokenizer tokenizer{nullptr};
  CooperativeStack stack{nullptr};
  OutputHead output{nullptr};
};

InterGenDenoiser::InterGenDenoiser(const Options& o) : options_(o), network_(std::make_unique<Network>(o)) {}
InterGenDenoiser::~InterGenDenoiser() = default;

at::Tensor InterGenDenoiser::forward(const DenoiserInput& in) {
  check_denoiser_input(in, motion::kFeatures, options_.condition_dims);
  const TokenizerImpl::Tokens tokens = network_->tokenizer->forward(in);
  const torch::Tensor h = network_->stack->forward(tokens.h, tokens.embedding, tokens.valid);
  return network_->output->forward(h, tokens.embedding, in.x_t.size(1));
}

torch::nn::Module& InterGenDenoiser::module() { return *network_; }
int64_t InterGenDenoiser::features() const { return motion::kFeatures; }

}  // namespace interact2ar::plugins
