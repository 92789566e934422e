// Memory strategies: which previously generated frames the denoiser sees before it generates the
// next window.
//
// Autoregressive generation produces a motion window by window; window k covers frames
// kn .. kn+n-1. Before it is denoised, a memory strategy picks frames of the history (frames
// < kn) to condition on. All built-in strategies pick frames at fixed offsets relative to the
// window start (paper, equations 3, 5 and 6), so a strategy is described by offsets(); select()
// turns offsets into gathered frames, absolute indices and a validity mask, for a whole batch
// whose windows may start at different frames (training picks random windows).
//
// Offsets, indices and the mask have a fixed size M for a strategy, whatever the history length:
// frames before the start of the motion are marked invalid (and zeroed) rather than dropped, so
// batches stay rectangular and the denoiser masks them out of attention.
#pragma once

#include <cstdint>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/component.h"
#include "interact2ar/export.h"

namespace interact2ar {

struct INTERACT2AR_API MemorySelection {
  at::Tensor frames;   // [B, M, P, D] history frames, zero where invalid; dtype of the history
  at::Tensor indices;  // [B, M] int64 absolute frame index (may be < 0 where invalid)
  at::Tensor offsets;  // [B, M] int64 index - window_start (always < 0): positional encoding
  at::Tensor valid;    // [B, M] bool, false where the frame lies outside the history
};

class INTERACT2AR_API MemoryStrategy : public Component {
 public:
  static constexpr PluginKind kind = PluginKind::kMemory;
  ~MemoryStrategy() override;

  // Offsets relative to the window start of the frames selected, strictly increasing, all < 0.
  // Empty for no memory.
  virtual std::vector<int64_t> offsets() const = 0;

  // M, the number of frames selected.
  int64_t size() const { return static_cast<int64_t>(offsets().size()); }
  // How far back the memory reaches (frames): -offsets().front(), 0 without memory.
  int64_t span() const;

  // Absolute indices for a window starting at `window_start`; may include negative indices.
  std::vector<int64_t> frame_indices(int64_t window_start) const;

  // history: [B, H, P, D] frames generated so far (H >= every window start);
  // window_start: [B] int64, where each sample's next window starts (0 <= start <= H).
  // Strategies that choose frames from content rather than fixed offsets override this; the
  // result must keep the MemorySelection shape contract.
  virtual MemorySelection select(const at::Tensor& history, const at::Tensor& window_start) const;
};

}  // namespace interact2ar
