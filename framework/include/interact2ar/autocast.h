// bf16 mixed precision on the CPU: matmuls and linear layers in bf16 through oneDNN, norms,
// softmax and reductions in fp32, the weights and their gradients in fp32.
//
// The autocast switch is per thread (like grad mode): a guard set on one thread does nothing for
// work another thread runs, so each worker that should compute in bf16 opens its own.
#pragma once

#include "interact2ar/export.h"

namespace interact2ar {

// While alive, CPU autocast to bf16 is on for this thread (when `enabled`); the previous state
// comes back, and autocast's cast cache is cleared, when it goes out of scope.
class INTERACT2AR_API ScopedBf16Autocast {
 public:
  explicit ScopedBf16Autocast(bool enabled = true);
  ~ScopedBf16Autocast();
  ScopedBf16Autocast(const ScopedBf16Autocast&) = delete;
  ScopedBf16Autocast& operator=(const ScopedBf16Autocast&) = delete;

 private:
  bool enabled_, previous_;
};

}  // namespace interact2ar
