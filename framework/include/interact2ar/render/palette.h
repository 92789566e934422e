// The colour each person is drawn in, everywhere: stick figures, the browser viewer, glTF
// materials. Header-only so that the exporters (data library) share it without linking render.
#pragma once

#include <array>
#include <cstdint>

namespace interact2ar::render {

inline constexpr int64_t kPersonColors = 6;

// The colour of person p (RGB in [0, 1]); the palette repeats after kPersonColors people.
inline std::array<double, 3> person_color(int64_t person) {
  constexpr std::array<std::array<double, 3>, kPersonColors> colors = {{
      {0.12, 0.40, 0.75}, {0.90, 0.42, 0.08}, {0.15, 0.60, 0.25}, {0.60, 0.25, 0.65}, {0.75, 0.15, 0.20}, {0.35, 0.35, 0.35}}};
  return colors[static_cast<size_t>(person % kPersonColors)];
}

}  // namespace interact2ar::render
