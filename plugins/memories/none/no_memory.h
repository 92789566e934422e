// memory.none: the denoiser sees no past frames (the paper's non-autoregressive Interact2Ar*
// when used for whole-sequence generation; a baseline for memory ablations).
#pragma once

#include "interact2ar/memory_strategy.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class NoMemory : public MemoryStrategy {
 public:
  struct Options {
    static Options read(OptionReader&) { return {}; }  // takes no options
  };
  explicit NoMemory(const Options&) {}
  std::vector<int64_t> offsets() const override { return {}; }
};

}  // namespace interact2ar::plugins
