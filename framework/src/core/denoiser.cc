#include "interact2ar/denoiser.h"
#include "interact2ar/text_encoder.h"

#include <ATen/ATen.h>

#include "interact2ar/errors.h"

namespace interact2ar {

Denoiser::~Denoiser() = default;
MemoryCache::~MemoryCache() = default;
std::shared_ptr<const MemoryCache> Denoiser::cache_memory(const DenoiserInput&) { return nullptr; }
TextEncoder::~TextEncoder() = default;

namespace {
std::string shape_of(const at::Tensor& t) {
  std::string s = "(";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? ", " : "") + std::to_string(t.size(i));
  return s + ")";
}
void expect(bool ok, const std::string& what, const at::Tensor& t, const std::string& wanted) {
  if (!ok) throw DataError("denoiser input: " + what + " has shape " + (t.defined() ? shape_of(t) + " " + std::string(t.dtype().name()) : std::string("(undefined)")) + ", expected " + wanted);
}
}  // namespace

void check_denoiser_input(const DenoiserInput& in, int64_t D, int64_t C) {
  const at::Tensor& x = in.x_t;
  expect(x.defined() && x.dim() == 4 && x.size(3) == D && x.size(2) >= 2 && x.is_floating_point(), "x_t", x,
         "[B, T, P >= 2, " + std::to_string(D) + "] float");
  const int64_t B = x.size(0), T = x.size(1), P = x.size(2);
  expect(in.timesteps.defined() && in.timesteps.dim() == 1 && in.timesteps.size(0) == B && in.timesteps.scalar_type() == at::kLong,
         "timesteps", in.timesteps, "[" + std::to_string(B) + "] int64");
  expect(in.condition.defined() && in.condition.dim() == 2 && in.condition.size(0) == B && in.condition.size(1) == C, "condition",
         in.condition, "[" + std::to_string(B) + ", " + std::to_string(C) + "]");
  if (in.keep_condition.defined()) {
    expect(in.keep_condition.dim() == 1 && in.keep_condition.size(0) == B && in.keep_condition.scalar_type() == at::kBool,
           "keep_condition", in.keep_condition, "[" + std::to_string(B) + "] bool");
  }
  if (in.frame_valid.defined()) {
    expect(in.frame_valid.dim() == 2 && in.frame_valid.size(0) == B && in.frame_valid.size(1) == T && in.frame_valid.scalar_type() == at::kBool,
           "frame_valid", in.frame_valid, "[B, T] bool");
  }
  const bool any_memory = in.memory.defined() || in.memory_offsets.defined() || in.memory_valid.defined();
  if (any_memory) {
    expect(in.memory.defined() && in.memory.dim() == 4 && in.memory.size(0) == B && in.memory.size(2) == P && in.memory.size(3) == D,
           "memory", in.memory, "[B, M, " + std::to_string(P) + ", " + std::to_string(D) + "]");
    const int64_t M = in.memory.size(1);
    expect(in.memory_offsets.defined() && in.memory_offsets.sizes() == at::IntArrayRef({B, M}) && in.memory_offsets.scalar_type() == at::kLong,
           "memory_offsets", in.memory_offsets, "[B, M] int64");
    expect(in.memory_valid.defined() && in.memory_valid.sizes() == at::IntArrayRef({B, M}) && in.memory_valid.scalar_type() == at::kBool,
           "memory_valid", in.memory_valid, "[B, M] bool");
  }
}

at::Tensor denoise_with_condition(Denoiser& denoiser, const at::Tensor& x_t, const at::Tensor& timesteps,
                                  const at::Tensor& keep_condition, const at::Tensor& condition) {
  DenoiserInput in;
  in.x_t = x_t;
  in.timesteps = timesteps;
  in.condition = condition.expand({x_t.size(0), condition.size(1)});
  in.keep_condition = keep_condition;
  return denoiser.forward(in).to(at::kFloat);
}

}  // namespace interact2ar
