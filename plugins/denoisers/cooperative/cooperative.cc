#include "cooperative.h"

#include <cmath>

#include "interact2ar/errors.h"

namespace interact2ar::plugins::cooperative {

namespace nn = torch::nn;

StackOptions StackOptions::read(OptionReader& r, const std::string& prefix, const StackOptions& d, const std::string& what) {
  StackOptions o;
  o.blocks = r.get<int64_t>(prefix + "blocks", d.blocks, what + ": cooperative blocks", Bounds::in_range(1, 64));
  o.heads = r.get<int64_t>(prefix + "heads", d.heads, what + ": attention heads", Bounds::in_range(1, 64));
  o.latent = r.get<int64_t>(prefix + "latent", d.latent, what + ": latent width (a multiple of heads)", Bounds::in_range(8, 8192));
  o.ff = r.get<int64_t>(prefix + "ff", d.ff, what + ": feed-forward width", Bounds::in_range(8, 32768));
  if (o.latent % o.heads != 0) {
    r.fail(prefix + "latent", what + ": latent " + std::to_string(o.latent) + " is not a multiple of heads " + std::to_string(o.heads));
  }
  return o;
}

MemoryConditioning read_memory_conditioning(OptionReader& r) {
  const std::string c = r.choice("memory_conditioning", "per_step", {"per_step", "step_free"},
                                 "memory tokens: per_step (they see the step, the text and the window) or step_free (memory only, "
                                 "computed once per window)");
  return c == "step_free" ? MemoryConditioning::kStepFree : MemoryConditioning::kPerStep;
}

bool read_input_skip(OptionReader& r) {
  return r.get<bool>("input_skip", false, "each head adds its part of x_t times a gain it learns per feature from the step and text");
}

torch::Tensor sinusoid(const torch::Tensor& positions, int64_t dim) {
  const int64_t half = dim / 2;
  const torch::Tensor freq = torch::exp(-std::log(10000.0) * torch::arange(half, torch::kFloat) / static_cast<double>(half));
  const torch::Tensor angle = positions.to(torch::kFloat).unsqueeze(-1) * freq;
  torch::Tensor out = torch::cat({torch::sin(angle), torch::cos(angle)}, -1);
  if (dim % 2 == 1) out = torch::cat({out, torch::zeros_like(out.narrow(-1, 0, 1))}, -1);
  return out;
}

AdaLayerNormImpl::AdaLayerNormImpl(int64_t d, int64_t embedding) : dim(d) {
  modulation = register_module("modulation", nn::Linear(embedding, 2 * d));
  nn::init::zeros_(modulation->weight);
  nn::init::zeros_(modulation->bias);
}

torch::Tensor AdaLayerNormImpl::forward(const torch::Tensor& x, const torch::Tensor& embedding) {
  const torch::Tensor normed = torch::layer_norm(x, {dim});
  const auto shift_scale = linear(modulation, torch::silu(embedding)).unsqueeze(1).chunk(2, -1);
  return normed * (1 + shift_scale[1]) + shift_scale[0];
}

AttentionImpl::AttentionImpl(int64_t dim, int64_t h, double dropout) : heads(h) {
  q = register_module("q", nn::Linear(dim, dim));
  k = register_module("k", nn::Linear(dim, dim));
  v = register_module("v", nn::Linear(dim, dim));
  out = register_module("out", nn::Linear(dim, dim));
  drop = register_module("drop", nn::Dropout(dropout));
}

KeysValues concatenated(const KeysValues& prefix, const KeysValues& rest) {
  return {torch::cat({prefix.k, rest.k}, 3), torch::cat({prefix.v, rest.v}, 3)};
}

KeysValues AttentionImpl::keys_values(const torch::Tensor& source) {
  const int64_t Ns = source.size(0), Lk = source.size(1), dh = source.size(2) / heads;
  return {linear(k, source).view({Ns, 1, Lk, heads, dh}).permute({0, 1, 3, 2, 4}), linear(v, source).view({Ns, 1, Lk, heads, dh}).permute({0, 1, 3, 2, 4})};
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& source, const torch::Tensor& allowed) {
  return attend(query, keys_values(source), allowed);
}

torch::Tensor AttentionImpl::attend(const torch::Tensor& query, const KeysValues& source, const torch::Tensor& allowed) {
  // `source` may hold one sequence per group of G consecutive queries (N = N' G): keys and values
  // are projected once per group and broadcast, not copied G times.
  const torch::Tensor& K = source.k;  // [N', 1, H, Lk, dh]
  const torch::Tensor& V = source.v;
  const int64_t N = query.size(0), Ns = K.size(0), G = N / Ns;
  const int64_t Lq = query.size(1), Lk = K.size(3), d = query.size(2), dh = d / heads;
  const torch::Tensor Q = linear(q, query).view({Ns, G, Lq, heads, dh}).permute({0, 1, 3, 2, 4});  // [N', G, H, Lq, dh]
  torch::Tensor scores = torch::matmul(Q, K.transpose(-2, -1)) / std::sqrt(static_cast<double>(dh));  // [N', G, H, Lq, Lk]
  torch::Tensor weights;
  if (allowed.all().item<bool>()) {  // nothing masked (most windows): no full-size mask to apply
    weights = torch::softmax(scores, -1);
  } else {
    const torch::Tensor mask = allowed.view({Ns, G, 1, allowed.size(1), Lk});
    weights = torch::softmax(scores.masked_fill(mask.logical_not(), -1e9), -1);
    // Rows with nothing to attend to would spread evenly over masked keys: zero them instead.
    weights = weights * mask.any(-1, true).to(weights.scalar_type());
  }
  const torch::Tensor mixed = torch::matmul(drop(weights), V).permute({0, 1, 3, 2, 4}).reshape({N, Lq, d});
  return linear(out, mixed);
}

torch::Tensor others_of(const torch::Tensor& t, int64_t P, int64_t dim) {
  std::vector<int64_t> index;
  for (int64_t p = 0; p < P; ++p)
    for (int64_t o = 0; o < P; ++o)
      if (o != p) index.push_back(o);
  std::vector<int64_t> grouped{t.size(0) / P, P};
  for (int64_t i = 1; i < t.dim(); ++i) grouped.push_back(t.size(i));
  const torch::Tensor gathered = t.view(grouped).index_select(1, torch::tensor(index, torch::kLong));  // [B, P (P-1), ...]
  grouped[1] = P - 1;
  grouped.insert(grouped.begin() + 1, P);  // [B, P, P-1, ...]
  std::vector<int64_t> shape = t.sizes().vec();
  shape[static_cast<size_t>(dim)] *= P - 1;
  return gathered.view(grouped).movedim(2, dim + 1).reshape(shape);
}

CooperativeBlockImpl::CooperativeBlockImpl(int64_t dim, int64_t heads, int64_t ff, int64_t embedding, double dropout) {
  norm_self = register_module("norm_self", AdaLayerNorm(dim, embedding));
  norm_cross = register_module("norm_cross", AdaLayerNorm(dim, embedding));
  norm_ff = register_module("norm_ff", AdaLayerNorm(dim, embedding));
  self_attention = register_module("self_attention", Attention(dim, heads, dropout));
  cross_attention = register_module("cross_attention", Attention(dim, heads, dropout));
  ff_in = register_module("ff_in", nn::Linear(dim, ff));
  ff_out = register_module("ff_out", nn::Linear(ff, dim));
  drop = register_module("drop", nn::Dropout(dropout));
}

torch::Tensor CooperativeBlockImpl::forward(const torch::Tensor& h, const torch::Tensor& embedding, const torch::Tensor& valid,
                                            const MemoryPrefix* prefix, MemoryKeys* keys_out) {
  const int64_t B = h.size(0), P = h.size(1), L = h.size(2), d = h.size(3);
  const torch::Tensor emb = embedding.repeat_interleave(P, 0);  // [B*P, e], person-major within a sample
  const torch::Tensor flat = h.reshape({B * P, L, d});
  // Self-attention within each person's own tokens (and memory, after the prefix's keys).
  const torch::Tensor a = norm_self(flat, emb);
  KeysValues self_kv = self_attention->keys_values(a);
  KeysValues cross_kv = cross_attention->keys_values(norm_cross(flat, emb));
  torch::Tensor own_valid = valid.reshape({B * P, 1, L});
  if (keys_out != nullptr) *keys_out = {self_kv, cross_kv};
  if (prefix != nullptr) {
    const int64_t M = prefix->valid.size(2);
    self_kv = concatenated(prefix->keys.self, self_kv);
    cross_kv = concatenated(prefix->keys.cross, cross_kv);
    own_valid = torch::cat({prefix->valid.reshape({B * P, 1, M}), own_valid}, 2);
  }
  torch::Tensor x = flat + drop(self_attention->attend(a, self_kv, own_valid));
  // Cross-attention: each person's queries to every other person's tokens (and memory) of this
  // block's input, gathered per person, so that no key of their own is scored and masked.
  const KeysValues others{others_of(cross_kv.k, P, 3), others_of(cross_kv.v, P, 3)};
  x = x + drop(cross_attention->attend(norm_cross(x, emb), others, others_of(own_valid, P, 2)));
  x = x + drop(linear(ff_out, drop(torch::gelu(linear(ff_in, norm_ff(x, emb))))));
  return x.view({B, P, L, d});
}

CooperativeStackImpl::CooperativeStackImpl(const StackOptions& o, int64_t embedding, double dropout) {
  blocks = register_module("blocks", nn::ModuleList());
  for (int64_t i = 0; i < o.blocks; ++i) blocks->push_back(CooperativeBlock(o.latent, o.heads, o.ff, embedding, dropout));
}

// The residual stream stays fp32: under bf16 autocast a head's input projection comes back in
// bf16, and ATen's bf16 layer norm and elementwise kernels are lossy and many times slower.
namespace {
torch::Tensor residual(const torch::Tensor& h) { return h.to(torch::kFloat); }
}  // namespace

torch::Tensor CooperativeStackImpl::forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid) {
  h = residual(h);
  for (const auto& block : *blocks) h = block->as<CooperativeBlockImpl>()->forward(h, embedding, valid);
  return h;
}

torch::Tensor CooperativeStackImpl::memory_forward(torch::Tensor h, const torch::Tensor& memory_embedding, const torch::Tensor& valid,
                                                   std::vector<MemoryKeys>& keys) {
  h = residual(h);
  for (const auto& block : *blocks) {
    keys.emplace_back();
    h = block->as<CooperativeBlockImpl>()->forward(h, memory_embedding, valid, nullptr, &keys.back());
  }
  return h;
}

torch::Tensor CooperativeStackImpl::window_forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid,
                                                   const std::vector<MemoryKeys>& keys, const torch::Tensor& memory_valid) {
  if (keys.size() != blocks->size()) throw std::logic_error("window_forward: memory keys of another stack");
  h = residual(h);
  for (size_t i = 0; i < blocks->size(); ++i) {
    const MemoryPrefix prefix{keys[i], memory_valid};
    h = blocks[i]->as<CooperativeBlockImpl>()->forward(h, embedding, valid, &prefix);
  }
  return h;
}

TokenizerImpl::TokenizerImpl(int64_t features, int64_t l, int64_t condition_dims, MemoryConditioning conditioning)
    : latent(l), memory_conditioning(conditioning) {
  input = register_module("input", nn::Linear(features, latent));
  condition = register_module("condition", nn::Linear(condition_dims, latent));
  time_in = register_module("time_in", nn::Linear(latent, latent));
  time_out = register_module("time_out", nn::Linear(latent, latent));
  null_condition = register_parameter("null_condition", torch::zeros({condition_dims}));
  memory_marker = register_parameter("memory_marker", torch::zeros({latent}));
  // Zero: the memory's norms start as the identity, like every other norm.
  if (conditioning == MemoryConditioning::kStepFree) memory_embedding = register_parameter("memory_embedding", torch::zeros({latent}));
}

TokenizerImpl::Tokens TokenizerImpl::window_tokens(const DenoiserInput& in) {
  const int64_t B = in.x_t.size(0), T = in.x_t.size(1), P = in.x_t.size(2);
  // Window tokens at times 0..T-1, [B, P, T, latent].
  const torch::Tensor window_time = sinusoid(torch::arange(T, torch::kFloat), latent);  // [T, latent]
  const torch::Tensor valid = in.frame_valid.defined() ? in.frame_valid.unsqueeze(1).expand({B, P, T}) : torch::ones({B, P, T}, torch::kBool);
  return {linear(input, in.x_t.permute({0, 2, 1, 3})) + window_time, valid.contiguous()};
}

TokenizerImpl::Tokens TokenizerImpl::memory_tokens(const DenoiserInput& in) {
  const int64_t B = in.memory.size(0), M = in.memory.size(1), P = in.memory.size(2);
  const torch::Tensor memory_time = sinusoid(in.memory_offsets, latent).unsqueeze(1);  // [B, 1, M, latent]
  return {linear(input, in.memory.permute({0, 2, 1, 3})) + memory_time + memory_marker, in.memory_valid.unsqueeze(1).expand({B, P, M}).contiguous()};
}

TokenizerImpl::Tokens TokenizerImpl::forward(const DenoiserInput& in) {
  Tokens window = window_tokens(in);
  if (!in.memory.defined() || in.memory.size(1) == 0) return window;
  const Tokens memory = memory_tokens(in);
  return {torch::cat({memory.h, window.h}, 2), torch::cat({memory.valid, window.valid}, 2)};
}

torch::Tensor TokenizerImpl::embedding(const DenoiserInput& in) {
  // Step and condition embedding; a dropped condition is the learned null condition.
  torch::Tensor c = in.condition;
  if (in.keep_condition.defined()) c = torch::where(in.keep_condition.unsqueeze(1), c, null_condition.unsqueeze(0).expand_as(c));
  return linear(time_out, torch::silu(linear(time_in, sinusoid(in.timesteps, latent)))) + linear(condition, c);
}

torch::Tensor TokenizerImpl::memory_embedding_for(int64_t batch) {
  if (!memory_embedding.defined()) throw std::logic_error("memory_embedding_for: the memory is conditioned per step");
  return memory_embedding.unsqueeze(0).expand({batch, latent});
}

namespace {
// The skip's gain is this times its linear layer: Adam moves a weight by about the learning rate
// per step, so an unscaled gain would take a thousand steps to reach 1.
constexpr double kInputSkipScale = 10.0;
}  // namespace

OutputHeadImpl::OutputHeadImpl(int64_t latent, int64_t embedding, int64_t out, bool input_skip) {
  norm = register_module("norm", AdaLayerNorm(latent, embedding));
  proj = register_module("proj", nn::Linear(latent, out));
  nn::init::zeros_(proj->weight);
  nn::init::zeros_(proj->bias);
  if (input_skip) {
    skip = register_module("skip", nn::Linear(embedding, out));
    nn::init::zeros_(skip->weight);
    nn::init::zeros_(skip->bias);
  }
}

torch::Tensor OutputHeadImpl::forward(const torch::Tensor& h, const torch::Tensor& embedding, int64_t window, const torch::Tensor& x_t_part) {
  const int64_t B = h.size(0), P = h.size(1), L = h.size(2), d = h.size(3);
  const torch::Tensor last = h.narrow(2, L - window, window).reshape({B * P, window, d});
  const torch::Tensor emb = embedding.repeat_interleave(P, 0);
  torch::Tensor y = linear(proj, norm(last, emb));  // [B*P, T, out]
  if (skip) {
    if (!x_t_part.defined()) throw std::logic_error("OutputHead: the input skip needs x_t");
    const torch::Tensor gain = kInputSkipScale * linear(skip, torch::silu(emb)).unsqueeze(1);  // [B*P, 1, out]
    y = y + gain * x_t_part.permute({0, 2, 1, 3}).reshape({B * P, window, -1}).to(y.scalar_type());
  }
  return y.view({B, P, window, -1}).permute({0, 2, 1, 3});
}

StepFreeMemory::StepFreeMemory(const DenoiserInput& in)
    : memory(in.memory),
      offsets(in.memory_offsets),
      memory_valid(in.memory_valid),
      memory_version(in.memory._version()),
      offsets_version(in.memory_offsets._version()),
      valid_version(in.memory_valid._version()) {}

bool StepFreeMemory::made_from(const DenoiserInput& in) const {
  // Holding the tensors keeps them alive, so the same object cannot be another memory in
  // disguise; the version counters catch an in-place change since.
  return in.memory.is_same(memory) && in.memory._version() == memory_version && in.memory_offsets.is_same(offsets) &&
         in.memory_offsets._version() == offsets_version && in.memory_valid.is_same(memory_valid) && in.memory_valid._version() == valid_version;
}

std::shared_ptr<const StepFreeMemory> StepFreeMemory::handed_in(const DenoiserInput& in) {
  auto cache = std::dynamic_pointer_cast<const StepFreeMemory>(in.memory_cache);
  if (cache == nullptr) throw DataError("denoiser input: memory_cache was made by another denoiser (not a cooperative step-free memory)");
  if (!cache->made_from(in)) {
    throw DataError("denoiser input: memory_cache was made from other memory tensors than this input's (or they changed since)");
  }
  return cache;
}

StepFreeStart start_step_free_memory(TokenizerImpl& tokenizer, const DenoiserInput& in, size_t stacks) {
  StepFreeStart start{std::make_shared<StepFreeMemory>(in), {}, tokenizer.memory_embedding_for(in.memory.size(0))};
  const TokenizerImpl::Tokens tokens = tokenizer.memory_tokens(in);
  start.h = tokens.h;
  start.memory->valid = tokens.valid;
  start.memory->stacks.resize(stacks);
  return start;
}

bool uses_step_free_memory(MemoryConditioning conditioning, const DenoiserInput& in) {
  return conditioning == MemoryConditioning::kStepFree && in.memory.defined() && in.memory.size(1) > 0;
}

}  // namespace interact2ar::plugins::cooperative
