#include "regular_memory.h"

namespace interact2ar::plugins {

RegularMemory::Options RegularMemory::Options::read(OptionReader& reader) {
  Options o;
  o.short_frames = reader.get<int64_t>(
      "short_frames", o.short_frames,
      "m_s: frames right before the window (use memory.none for no memory)", Bounds::at_least(1));
  return o;
}

std::vector<int64_t> RegularMemory::offsets() const {
  std::vector<int64_t> out;
  out.reserve(static_cast<size_t>(options_.short_frames));
  for (int64_t o = -options_.short_frames; o < 0; ++o) out.push_back(o);
  return out;
}

}  // namespace interact2ar::plugins
