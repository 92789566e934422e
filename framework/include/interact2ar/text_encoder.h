// Text encoders: descriptions in, features the denoisers and evaluators condition on out.
//
// An encoder returns per-token features with their mask and one pooled sentence vector per
// text. Like denoiser.h, this header keeps torch out: the network is reached through module().
//
// Contract: encode() may be called from several threads at once (training shards) and must not
// mutate the object; grad, train/eval mode and autocast are the caller's. module().parameters()
// keeps one order for the same options (checkpoint.h stores averages by index).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/component.h"
#include "interact2ar/export.h"

namespace torch::nn {
class Module;
}

namespace interact2ar {

struct INTERACT2AR_API TextFeatures {
  at::Tensor tokens;  // [B, L, width] float
  at::Tensor mask;    // [B, L] bool, true for real tokens
  at::Tensor pooled;  // [B, pooled_dims] float
};

class INTERACT2AR_API TextEncoder : public Component {
 public:
  static constexpr PluginKind kind = PluginKind::kTextEncoder;
  ~TextEncoder() override;

  virtual TextFeatures encode(const std::vector<std::string>& texts) = 0;
  virtual torch::nn::Module& module() = 0;
  virtual int64_t token_dims() const = 0;
  virtual int64_t pooled_dims() const = 0;
};

}  // namespace interact2ar
