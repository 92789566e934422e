// Grouped bar charts: one group of bars per category (an action), one bar per series (the data,
// then each method) in the series colours of line_plot.h, on a linear axis from 0, so a
// generated motion's statistic can be read against the data's action by action.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "interact2ar/export.h"

namespace interact2ar::render {

struct INTERACT2AR_API BarSeries {
  std::string name;
  std::vector<double> values;  // one per category; not finite: no bar
};

struct INTERACT2AR_API BarChartOptions {
  int height = 380;
  std::string title;
  std::string unit;  // of the value axis, e.g. "m/s"
};

// The chart's width for `categories` groups of `series` bars.
INTERACT2AR_API int bar_chart_width(size_t categories, size_t series);

// Where bar `series` of group `category` stands and how tall a value draws: what the tests and
// the drawing share.
struct INTERACT2AR_API BarLayout {
  double left, top, bottom, group_width, bar_width, max_value;
  double bar_left(size_t category, size_t series) const;
  double bar_top(double value) const;
};
INTERACT2AR_API BarLayout bar_layout(const std::vector<BarSeries>& series, const BarChartOptions& options);

// The chart as packed RGB bytes (bar_chart_width x options.height x 3). DataError when a series
// has not one value per category.
INTERACT2AR_API std::vector<uint8_t> plot_bars_rgb(const std::vector<std::string>& categories, const std::vector<BarSeries>& series,
                                                   const BarChartOptions& options);

// The same chart written to a PNG (a temporary file, then renamed).
INTERACT2AR_API void write_bar_chart(const std::vector<std::string>& categories, const std::vector<BarSeries>& series, const BarChartOptions& options,
                                     const std::filesystem::path& png);

}  // namespace interact2ar::render
