#include "cooperative.h"

#include <cmath>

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
  const auto shift_scale = modulation(torch::silu(embedding)).unsqueeze(1).chunk(2, -1);
  return normed * (1 + shift_scale[1]) + shift_scale[0];
}

AttentionImpl::AttentionImpl(int64_t dim, int64_t h, double dropout) : heads(h) {
  q = register_module("q", nn::Linear(dim, dim));
  k = register_module("k", nn::Linear(dim, dim));
  v = register_module("v", nn::Linear(dim, dim));
  out = register_module("out", nn::Linear(dim, dim));
  drop = register_module("drop", nn::Dropout(dropout));
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& source, const torch::Tensor& allowed) {
  // `source` may hold one sequence per group of G consecutive queries (N = N' G): keys and values
  // are projected once per group and broadcast, not copied G times.
  const int64_t N = query.size(0), Ns = source.size(0), G = N / Ns;
  const int64_t Lq = query.size(1), Lk = source.size(1), d = query.size(2), dh = d / heads;
  const torch::Tensor Q = q(query).view({Ns, G, Lq, heads, dh}).permute({0, 1, 3, 2, 4});       // [N', G, H, Lq, dh]
  const torch::Tensor K = k(source).view({Ns, 1, Lk, heads, dh}).permute({0, 1, 3, 2, 4});      // [N', 1, H, Lk, dh]
  const torch::Tensor V = v(source).view({Ns, 1, Lk, heads, dh}).permute({0, 1, 3, 2, 4});
  torch::Tensor scores = torch::matmul(Q, K.transpose(-2, -1)) / std::sqrt(static_cast<double>(dh));  // [N', G, H, Lq, Lk]
  const torch::Tensor mask = allowed.view({Ns, G, 1, allowed.size(1), Lk});
  scores = scores.masked_fill(mask.logical_not(), -1e9);
  torch::Tensor weights = torch::softmax(scores, -1);
  // Rows with nothing to attend to would spread evenly over masked keys: zero them instead.
  weights = weights * mask.any(-1, true).to(weights.scalar_type());
  const torch::Tensor mixed = torch::matmul(drop(weights), V).permute({0, 1, 3, 2, 4}).reshape({N, Lq, d});
  return out(mixed);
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

torch::Tensor CooperativeBlockImpl::forward(const torch::Tensor& h, const torch::Tensor& embedding, const torch::Tensor& valid) {
  const int64_t B = h.size(0), P = h.size(1), L = h.size(2), d = h.size(3);
  const torch::Tensor emb = embedding.repeat_interleave(P, 0);  // [B*P, e], person-major within a sample
  const torch::Tensor flat = h.reshape({B * P, L, d});
  const torch::Tensor own_valid = valid.reshape({B * P, 1, L});
  // Self-attention within each person's own tokens.
  const torch::Tensor a = norm_self(flat, emb);
  torch::Tensor x = flat + drop(self_attention(a, a, own_valid));
  // Cross-attention: each person's queries to every other person's tokens of this block's input.
  const torch::Tensor source = norm_cross(flat, emb).view({B, P * L, d});  // one key sequence per sample
  const torch::Tensor person_of_key = torch::arange(P, torch::kLong).repeat_interleave(L);  // [P*L]
  const torch::Tensor other = person_of_key.unsqueeze(0) != torch::arange(P, torch::kLong).unsqueeze(1);  // [P, P*L]
  const torch::Tensor allowed = (other.unsqueeze(0) & valid.reshape({B, 1, P * L})).reshape({B * P, 1, P * L});
  x = x + drop(cross_attention(norm_cross(x, emb), source, allowed));
  x = x + drop(ff_out(drop(torch::gelu(ff_in(norm_ff(x, emb))))));
  return x.view({B, P, L, d});
}

CooperativeStackImpl::CooperativeStackImpl(const StackOptions& o, int64_t embedding, double dropout) {
  blocks = register_module("blocks", nn::ModuleList());
  for (int64_t i = 0; i < o.blocks; ++i) blocks->push_back(CooperativeBlock(o.latent, o.heads, o.ff, embedding, dropout));
}

torch::Tensor CooperativeStackImpl::forward(torch::Tensor h, const torch::Tensor& embedding, const torch::Tensor& valid) {
  for (const auto& block : *blocks) h = block->as<CooperativeBlockImpl>()->forward(h, embedding, valid);
  return h;
}

TokenizerImpl::TokenizerImpl(int64_t features, int64_t l, int64_t condition_dims) : latent(l) {
  input = register_module("input", nn::Linear(features, latent));
  condition = register_module("condition", nn::Linear(condition_dims, latent));
  time_in = register_module("time_in", nn::Linear(latent, latent));
  time_out = register_module("time_out", nn::Linear(latent, latent));
  null_condition = register_parameter("null_condition", torch::zeros({condition_dims}));
  memory_marker = register_parameter("memory_marker", torch::zeros({latent}));
}

TokenizerImpl::Tokens TokenizerImpl::forward(const DenoiserInput& in) {
  const int64_t B = in.x_t.size(0), T = in.x_t.size(1), P = in.x_t.size(2);
  Tokens out;
  // Window tokens at times 0..T-1, [B, P, T, latent].
  const torch::Tensor window_time = sinusoid(torch::arange(T, torch::kFloat), latent);  // [T, latent]
  torch::Tensor h = input(in.x_t.permute({0, 2, 1, 3})) + window_time;
  torch::Tensor valid = in.frame_valid.defined() ? in.frame_valid.unsqueeze(1).expand({B, P, T}) : torch::ones({B, P, T}, torch::kBool);
  if (in.memory.defined() && in.memory.size(1) > 0) {
    const int64_t M = in.memory.size(1);
    const torch::Tensor memory_time = sinusoid(in.memory_offsets, latent).unsqueeze(1);  // [B, 1, M, latent]
    const torch::Tensor m = input(in.memory.permute({0, 2, 1, 3})) + memory_time + memory_marker;
    h = torch::cat({m, h}, 2);
    valid = torch::cat({in.memory_valid.unsqueeze(1).expand({B, P, M}), valid}, 2);
    out.memory = M;
  }
  out.h = h;
  out.valid = valid.contiguous();
  // Step and condition embedding; a dropped condition is the learned null condition.
  torch::Tensor c = in.condition;
  if (in.keep_condition.defined()) c = torch::where(in.keep_condition.unsqueeze(1), c, null_condition.unsqueeze(0).expand_as(c));
  out.embedding = time_out(torch::silu(time_in(sinusoid(in.timesteps, latent)))) + condition(c);
  return out;
}

OutputHeadImpl::OutputHeadImpl(int64_t latent, int64_t embedding, int64_t out) {
  norm = register_module("norm", AdaLayerNorm(latent, embedding));
  proj = register_module("proj", nn::Linear(latent, out));
  nn::init::zeros_(proj->weight);
  nn::init::zeros_(proj->bias);
}

torch::Tensor OutputHeadImpl::forward(const torch::Tensor& h, const torch::Tensor& embedding, int64_t window) {
  const int64_t B = h.size(0), P = h.size(1), L = h.size(2), d = h.size(3);
  const torch::Tensor last = h.narrow(2, L - window, window).reshape({B * P, window, d});
  const torch::Tensor y = proj(norm(last, embedding.repeat_interleave(P, 0)));  // [B*P, T, out]
  return y.view({B, P, window, -1}).permute({0, 2, 1, 3});
}

}  // namespace interact2ar::plugins::cooperative
