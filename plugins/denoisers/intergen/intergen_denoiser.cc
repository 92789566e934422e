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
  o.step_free_memory = read_memory_conditioning(r) == MemoryConditioning::kStepFree;
  o.input_skip = read_input_skip(r);
  return o;
}

struct InterGenDenoiser::Network : torch::nn::Module {
  explicit Network(const Options& o) : memory_conditioning(o.step_free_memory ? MemoryConditioning::kStepFree : MemoryConditioning::kPerStep) {
    const StackOptions s{o.blocks, o.heads, o.latent, o.ff};
    tokenizer = register_module("tokenizer", Tokenizer(motion::kFeatures, o.latent, o.condition_dims, memory_conditioning));
    stack = register_module("stack", CooperativeStack(s, o.latent, o.dropout));
    output = register_module("output", OutputHead(o.latent, o.latent, motion::kFeatures, o.input_skip));
  }
  std::shared_ptr<const StepFreeMemory> memory_of(const DenoiserInput& in) {
    const StepFreeStart s = start_step_free_memory(*tokenizer, in, 1);
    stack->memory_forward(s.h, s.embedding, s.memory->valid, s.memory->stacks[0]);
    return s.memory;
  }
  MemoryConditioning memory_conditioning;
  Tokenizer tokenizer{nullptr};
  CooperativeStack stack{nullptr};
  OutputHead output{nullptr};
};

InterGenDenoiser::InterGenDenoiser(const Options& o) : options_(o), network_(std::make_unique<Network>(o)) {}
InterGenDenoiser::~InterGenDenoiser() = default;

at::Tensor InterGenDenoiser::forward(const DenoiserInput& in) {
  check_denoiser_input(in, motion::kFeatures, options_.condition_dims);
  Network& n = *network_;
  const torch::Tensor embedding = n.tokenizer->embedding(in);
  torch::Tensor h;
  if (uses_step_free_memory(n.memory_conditioning, in)) {
    const auto memory = in.memory_cache ? StepFreeMemory::handed_in(in) : n.memory_of(in);
    const TokenizerImpl::Tokens tokens = n.tokenizer->window_tokens(in);
    h = n.stack->window_forward(tokens.h, embedding, tokens.valid, memory->stacks[0], memory->valid);
  } else {
    const TokenizerImpl::Tokens tokens = n.tokenizer->forward(in);
    h = n.stack->forward(tokens.h, embedding, tokens.valid);
  }
  return n.output->forward(h, embedding, in.x_t.size(1), in.x_t);
}

std::shared_ptr<const MemoryCache> InterGenDenoiser::cache_memory(const DenoiserInput& in) {
  check_denoiser_input(in, motion::kFeatures, options_.condition_dims);
  if (!uses_step_free_memory(network_->memory_conditioning, in)) return nullptr;
  return network_->memory_of(in);
}

torch::nn::Module& InterGenDenoiser::module() { return *network_; }
int64_t InterGenDenoiser::features() const { return motion::kFeatures; }

}  // namespace interact2ar::plugins
