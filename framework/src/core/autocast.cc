#include "interact2ar/autocast.h"

#include <ATen/autocast_mode.h>

namespace interact2ar {

ScopedBf16Autocast::ScopedBf16Autocast(bool enabled) : enabled_(enabled), previous_(at::autocast::is_cpu_enabled()) {
  if (!enabled_) return;
  at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
  at::autocast::set_cpu_enabled(true);
}

ScopedBf16Autocast::~ScopedBf16Autocast() {
  if (!enabled_) return;
  at::autocast::set_cpu_enabled(previous_);
  // Autocast caches the bf16 copies of the weights it cast; they are stale after an optimizer step.
  if (!previous_) at::autocast::clear_cache();
}

}  // namespace interact2ar
