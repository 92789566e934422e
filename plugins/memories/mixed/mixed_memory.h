// memory.mixed: short-term plus strided long-term memory (paper, equations 5 and 6).
//
// For a window starting at frame kn, with m_s = short_frames, m_l = long_frames, delta = stride:
//   long part  { kn - m_s - m_l + i*delta | i = 0 .. m_l/delta - 1 }
//   short part { kn - m_s, ..., kn - 1 }
// in time order: M = m_s + m_l/delta frames reaching m_s + m_l frames back. The long part covers
// the m_l frames *before* the short part. (Equation 5 read literally would let it end at kn and
// overlap the short part; the paper's totals — m_s=15, m_l=45, delta=5 is "a 60-frame context
// using only 24 frames", and Table 3's 18/24/30/36 — fit only this reading.)
#pragma once

#include "interact2ar/memory_strategy.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class MixedMemory : public MemoryStrategy {
 public:
  struct Options {
    int64_t short_frames = 15;  // m_s
    int64_t long_frames = 45;   // m_l
    int64_t stride = 5;         // delta
    // Validates each option and their relations; ConfigError names the offending key.
    static Options read(OptionReader& reader);
  };
  explicit MixedMemory(const Options& options) : options_(options) {}
  std::vector<int64_t> offsets() const override;

 private:
  Options options_;
};

}  // namespace interact2ar::plugins
