// Line plots of training curves: several series of (step, value) points on one log-scale value
// axis, so terms that differ by orders of magnitude (a loss of 0.05 next to one of 1e-4) can be
// read side by side. The first series is the headline (a training's total): drawn boldest and
// named in the title with its last value; a legend on the right names every series with its
// last value and colour.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "interact2ar/export.h"

namespace interact2ar::render {

struct INTERACT2AR_API PlotSeries {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, value), x increasing
};

struct INTERACT2AR_API LinePlotOptions {
  int width = 760;
  int height = 400;
  std::string title = "training loss";  // followed by "(log scale): <last> at step <x>"
};

// The colour of series k (RGB in [0, 1]); series 0, the headline, is dark blue.
INTERACT2AR_API std::array<double, 3> series_color(size_t k);

// The plot as packed RGB bytes (width * height * 3). Values <= 0 or not finite cannot sit on a
// log axis: they leave a gap in their line (a term that is 0 on a step). The value axis spans
// the positive values of all series; a series without one is still listed in the legend, as
// "no positive value".
INTERACT2AR_API std::vector<uint8_t> plot_log_lines_rgb(const std::vector<PlotSeries>& series, const LinePlotOptions& options);

// The same plot written to a PNG (a temporary file, then renamed). Nothing is written when no
// series has two points: there is no curve yet.
INTERACT2AR_API void write_log_line_plot(const std::vector<PlotSeries>& series, const LinePlotOptions& options,
                                         const std::filesystem::path& png);

}  // namespace interact2ar::render
