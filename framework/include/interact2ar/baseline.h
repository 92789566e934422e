// Baselines: methods compared side by side with trained models in `interact2ar evaluate` that are
// not a checkpoint of a denoiser (retrieval, rule-based or imported generators).
//
// A baseline is prepared once with the training split (it may index it, fit statistics, ...)
// and then makes one motion per description. Continuing a motion (the protocol's multi-action
// transitions) is optional: a baseline that cannot continue returns false from
// can_continue() and the evaluation leaves its Peak Jerk / Area Under Jerk empty.
// Motions are [T, P, 315] world units (motion/representation.h), P = 2.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/component.h"
#include "interact2ar/export.h"

namespace interact2ar {

namespace data {
struct MotionSequence;
}

struct INTERACT2AR_API BaselineData {
  const std::vector<data::MotionSequence>* train = nullptr;  // the dataset's train split
  double fps = 30;
};

class INTERACT2AR_API Baseline : public Component {
 public:
  static constexpr PluginKind kind = PluginKind::kBaseline;
  ~Baseline() override;

  virtual void prepare(const BaselineData& data) = 0;
  // [B, frames, 2, 315]: one motion per text. `seed` fixes whatever the baseline draws.
  virtual at::Tensor generate(const std::vector<std::string>& texts, int64_t frames, uint64_t seed) = 0;
  virtual bool can_continue() const { return false; }
  // [B, frames, 2, 315] that continue `previous` [B, H, 2, 315] with texts[b]; only called when
  // can_continue(). The default throws.
  virtual at::Tensor continue_motion(const at::Tensor& previous, const std::vector<std::string>& texts, int64_t frames, uint64_t seed);
};

}  // namespace interact2ar
