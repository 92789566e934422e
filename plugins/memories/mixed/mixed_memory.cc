#include "mixed_memory.h"

#include <string>

namespace interact2ar::plugins {

MixedMemory::Options MixedMemory::Options::read(OptionReader& reader) {
  Options o;
  o.short_frames = reader.get<int64_t>("short_frames", o.short_frames,
                                       "m_s: every frame of this many right before the window",
                                       Bounds::at_least(0));
  o.long_frames = reader.get<int64_t>("long_frames", o.long_frames,
                                      "m_l: frames covered by the long part, before the short part",
                                      Bounds::at_least(1));
  o.stride = reader.get<int64_t>("stride", o.stride,
                                 "delta: the long part keeps every stride-th frame; divides long_frames",
                                 Bounds::at_least(1));
  if (o.stride > o.long_frames) {
    reader.fail("stride", "stride " + std::to_string(o.stride) + " is larger than long_frames " +
                              std::to_string(o.long_frames) + ": the long part would be empty");
  }
  if (o.long_frames % o.stride != 0) {
    reader.fail("stride", "stride " + std::to_string(o.stride) + " does not divide long_frames " +
                              std::to_string(o.long_frames) + " (the long part has m_l/delta frames)");
  }
  return o;
}

std::vector<int64_t> MixedMemory::offsets() const {
  const int64_t ms = options_.short_frames, ml = options_.long_frames, d = options_.stride;
  std::vector<int64_t> out;
  out.reserve(static_cast<size_t>(ms + ml / d));
  for (int64_t i = 0; i < ml / d; ++i) out.push_back(-ms - ml + i * d);
  for (int64_t o = -ms; o < 0; ++o) out.push_back(o);
  return out;
}

}  // namespace interact2ar::plugins
