#include "interact2ar/memory_strategy.h"

#include <ATen/ATen.h>

#include <string>

#include "interact2ar/errors.h"

namespace interact2ar {

MemoryStrategy::~MemoryStrategy() = default;

int64_t MemoryStrategy::span() const {
  const std::vector<int64_t> o = offsets();
  return o.empty() ? 0 : -o.front();
}

std::vector<int64_t> MemoryStrategy::frame_indices(int64_t window_start) const {
  std::vector<int64_t> indices = offsets();
  for (int64_t& i : indices) i += window_start;
  return indices;
}

MemorySelection MemoryStrategy::select(const at::Tensor& history, const at::Tensor& window_start) const {
  if (history.dim() != 4) {
    throw DataError("memory: history must be [B, H, P, D], got " + std::to_string(history.dim()) +
                    " dimensions");
  }
  const int64_t B = history.size(0), H = history.size(1), P = history.size(2), D = history.size(3);
  if (window_start.dim() != 1 || window_start.size(0) != B) {
    throw DataError("memory: window_start must be [B] = [" + std::to_string(B) + "]");
  }
  const std::vector<int64_t> offs = offsets();
  for (size_t i = 0; i < offs.size(); ++i) {
    if (offs[i] >= 0 || (i > 0 && offs[i] <= offs[i - 1])) {
      throw PluginError("memory strategy returned offsets that are not strictly increasing and "
                        "negative (offset " + std::to_string(offs[i]) + " at position " +
                        std::to_string(i) + ")");
    }
  }
  const int64_t M = static_cast<int64_t>(offs.size());
  const auto long_opts = at::TensorOptions().dtype(at::kLong).device(history.device());
  const at::Tensor starts = window_start.to(long_opts).view({B, 1});
  if (B > 0) {
    const int64_t lo = starts.min().item<int64_t>(), hi = starts.max().item<int64_t>();
    if (lo < 0 || hi > H) {
      throw DataError("memory: window start " + std::to_string(lo < 0 ? lo : hi) +
                      " outside the history of " + std::to_string(H) + " frames");
    }
  }

  MemorySelection s;
  const at::Tensor relative = at::tensor(offs, at::kLong).to(history.device()).view({1, M});
  s.offsets = relative.expand({B, M}).contiguous();
  s.indices = starts + relative;   // [B, M]
  s.valid = s.indices.ge(0);       // indices < start <= H always hold
  if (M == 0 || H == 0) {
    s.frames = at::zeros({B, M, P, D}, history.options());
    return s;
  }
  const at::Tensor gather_index =
      s.indices.clamp(0, H - 1).view({B, M, 1, 1}).expand({B, M, P, D});
  const at::Tensor gathered = history.gather(1, gather_index);
  s.frames = at::where(s.valid.view({B, M, 1, 1}), gathered, at::zeros_like(gathered));
  return s;
}

}  // namespace interact2ar
