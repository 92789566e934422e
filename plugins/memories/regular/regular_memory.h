// memory.regular: the m_s frames right before the window (paper, equation 3):
//   { kn - m_s, ..., kn - 1 }.
#pragma once

#include "interact2ar/memory_strategy.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class RegularMemory : public MemoryStrategy {
 public:
  struct Options {
    int64_t short_frames = 15;  // m_s
    static Options read(OptionReader& reader);
  };
  explicit RegularMemory(const Options& options) : options_(options) {}
  std::vector<int64_t> offsets() const override;

 private:
  Options options_;
};

}  // namespace interact2ar::plugins
