#include "interact2ar/render/bar_chart.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cairo_text.h"
#include "interact2ar/render/line_plot.h"

namespace interact2ar::render {

namespace {

constexpr double kMarginLeft = 60, kMarginRight = 190, kMarginTop = 34, kMarginBottom = 110;  // rotated category names below, legend right
constexpr double kBarWidth = 7, kGroupGap = 8;

std::string short_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

void check_series(const std::vector<std::string>& categories, const std::vector<BarSeries>& series) {
  for (const BarSeries& s : series) {
    if (s.values.size() != categories.size()) {
      throw DataError("bar chart: series \"" + s.name + "\" has " + std::to_string(s.values.size()) + " values for " +
                      std::to_string(categories.size()) + " categories");
    }
  }
}

void draw_axis(cairo_t* cr, const BarLayout& l, double right, const BarChartOptions& o) {
  cairo_set_line_width(cr, 1);
  for (int k = 1; k <= 4; ++k) {  // quarter lines, labelled
    const double v = l.max_value * k / 4, y = l.bar_top(v);
    cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
    cairo_move_to(cr, l.left, y);
    cairo_line_to(cr, right, y);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    detail::draw_text(cr, l.left - 6, y + 4, short_number(v), 11, true);
  }
  cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
  cairo_rectangle(cr, l.left, l.top, right - l.left, l.bottom - l.top);
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  detail::draw_text(cr, l.left, 20, o.title + (o.unit.empty() ? "" : " (" + o.unit + ")"), 13);
  detail::draw_text(cr, l.left - 6, l.bottom + 4, "0", 11, true);
}

void draw_bars(cairo_t* cr, const std::vector<BarSeries>& series, size_t categories, const BarLayout& l) {
  for (size_t k = 0; k < series.size(); ++k) {
    const auto c = series_color(k);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    for (size_t i = 0; i < categories; ++i) {
      const double v = series[k].values[i];
      if (!std::isfinite(v) || v <= 0) continue;
      const double top = l.bar_top(v);
      cairo_rectangle(cr, l.bar_left(i, k), top, l.bar_width, l.bottom - top);
    }
    cairo_fill(cr);
  }
}

// Category names turned 60 degrees under their groups; the legend in the right column.
void draw_names(cairo_t* cr, const std::vector<std::string>& categories, const std::vector<BarSeries>& series, const BarLayout& l, double right) {
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  for (size_t i = 0; i < categories.size(); ++i) {
    cairo_save(cr);
    cairo_translate(cr, l.bar_left(i, 0) + l.group_width / 2, l.bottom + 8);
    cairo_rotate(cr, M_PI / 3);
    detail::draw_text(cr, 0, 0, categories[i], 10);
    cairo_restore(cr);
  }
  for (size_t k = 0; k < series.size(); ++k) {
    const double y = l.top + 14 + 18 * static_cast<double>(k);
    const auto c = series_color(k);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_rectangle(cr, right + 12, y - 9, 12, 10);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    detail::draw_text(cr, right + 30, y, series[k].name, 11);
  }
}

detail::SurfacePtr draw(const std::vector<std::string>& categories, const std::vector<BarSeries>& series, const BarChartOptions& o) {
  check_series(categories, series);
  const int width = bar_chart_width(categories.size(), series.size());
  detail::SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, o.height));
  detail::ContextPtr owner(cairo_create(surface.get()));
  cairo_t* cr = owner.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const BarLayout l = bar_layout(series, o);
  const double right = width - kMarginRight;
  draw_axis(cr, l, right, o);
  draw_bars(cr, series, categories.size(), l);
  draw_names(cr, categories, series, l, right);
  owner.reset();
  cairo_surface_flush(surface.get());
  return surface;
}

}  // namespace

int bar_chart_width(size_t categories, size_t series) {
  const double groups = static_cast<double>(categories) * (static_cast<double>(series) * kBarWidth + kGroupGap);
  return static_cast<int>(std::max(520.0, kMarginLeft + kMarginRight + groups + kGroupGap));
}

double BarLayout::bar_left(size_t category, size_t series) const {
  return left + kGroupGap + static_cast<double>(category) * (group_width + kGroupGap) + static_cast<double>(series) * bar_width;
}

double BarLayout::bar_top(double value) const { return bottom - (bottom - top) * std::min(value, max_value) / max_value; }

BarLayout bar_layout(const std::vector<BarSeries>& series, const BarChartOptions& o) {
  double max_value = 0;
  for (const BarSeries& s : series)
    for (double v : s.values)
      if (std::isfinite(v)) max_value = std::max(max_value, v);
  return {kMarginLeft, kMarginTop, o.height - kMarginBottom, static_cast<double>(series.size()) * kBarWidth, kBarWidth,
          max_value > 0 ? max_value * 1.05 : 1.0};
}

std::vector<uint8_t> plot_bars_rgb(const std::vector<std::string>& categories, const std::vector<BarSeries>& series, const BarChartOptions& options) {
  return detail::surface_rgb(draw(categories, series, options).get());
}

void write_bar_chart(const std::vector<std::string>& categories, const std::vector<BarSeries>& series, const BarChartOptions& options,
                     const std::filesystem::path& png) {
  std::error_code ec;
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path(), ec);  // a failure shows when the PNG is written
  detail::write_png_atomically(draw(categories, series, options).get(), png);
}

}  // namespace interact2ar::render
