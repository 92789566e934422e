#include "interact2ar/render/line_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cairo_text.h"

namespace interact2ar::render {

namespace {

bool plottable(double v) { return std::isfinite(v) && v > 0; }

std::string short_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

// Steps are whole numbers: 2100, not 2.1e+03.
std::string step_number(double x) {
  char text[32];
  if (x == std::floor(x) && std::abs(x) < 1e15) std::snprintf(text, sizeof text, "%.0f", x);
  else std::snprintf(text, sizeof text, "%.4g", x);
  return text;
}

detail::SurfacePtr draw(const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  detail::SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, o.width, o.height));
  detail::ContextPtr owner(cairo_create(surface.get()));
  cairo_t* cr = owner.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  // Plot area; the legend takes the right-hand column.
  const double L = 60, R = 200, T = 30, B = 40;
  const double x_left = L, x_right = o.width - R, y_top = T, y_bottom = o.height - B;

  double lo = HUGE_VAL, hi = -HUGE_VAL, x0 = HUGE_VAL, x1 = -HUGE_VAL;
  for (const PlotSeries& s : series) {
    for (const auto& [x, v] : s.points) {
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      if (!plottable(v)) continue;
      lo = std::min(lo, std::log10(v));
      hi = std::max(hi, std::log10(v));
    }
  }
  const bool any_value = lo <= hi;
  if (!any_value) lo = 0, hi = 1;
  if (hi - lo < 1e-6) lo -= 0.5, hi += 0.5;  // a flat curve sits in the middle
  if (!(x1 > x0)) x1 = x0 + 1;
  auto px = [&](double x) { return x_left + (x_right - x_left) * (x - x0) / (x1 - x0); };
  auto py = [&](double v) { return y_bottom - (y_bottom - y_top) * (std::log10(v) - lo) / (hi - lo); };

  // Decade grid lines where the range spans one, so values can be read off.
  cairo_set_line_width(cr, 1);
  cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
  for (double d = std::ceil(lo); d <= std::floor(hi); d += 1) {
    cairo_move_to(cr, x_left, py(std::pow(10.0, d)));
    cairo_line_to(cr, x_right, py(std::pow(10.0, d)));
  }
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
  cairo_rectangle(cr, x_left, y_top, x_right - x_left, y_bottom - y_top);
  cairo_stroke(cr);

  // Later series first, so the headline lies on top.
  for (size_t k = series.size(); k-- > 0;) {
    const auto c = series_color(k);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_set_line_width(cr, k == 0 ? 2.0 : 1.2);
    bool open = false;
    for (const auto& [x, v] : series[k].points) {
      if (!plottable(v)) {
        open = false;
        continue;
      }
      if (open) cairo_line_to(cr, px(x), py(v));
      else cairo_move_to(cr, px(x), py(v));
      open = true;
    }
    cairo_stroke(cr);
  }

  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  std::string title = o.title + " (log scale)";
  if (!series.empty() && !series.front().points.empty()) {
    const auto& last = series.front().points.back();
    title += ": " + series.front().name + " " + short_number(last.second) + " at step " + step_number(last.first);
  }
  detail::draw_text(cr, L, 20, title, 13);
  detail::draw_text(cr, L, o.height - 12, "step " + step_number(x0) + " .. " + step_number(x1), 12);
  if (any_value) {
    // Each decade line labelled; the ends of the axis too when fewer than two decades show.
    const double first = std::ceil(lo), last = std::floor(hi);
    for (double d = first; d <= last; d += 1) detail::draw_text(cr, L - 6, py(std::pow(10.0, d)) + 4, short_number(std::pow(10.0, d)), 11, true);
    if (last - first < 1) {
      detail::draw_text(cr, L - 6, y_top + 10, short_number(std::pow(10.0, hi)), 11, true);
      detail::draw_text(cr, L - 6, y_bottom, short_number(std::pow(10.0, lo)), 11, true);
    }
  }
  // Legend: colour, name, last value.
  for (size_t k = 0; k < series.size(); ++k) {
    const double y = y_top + 14 + 18 * static_cast<double>(k);
    const auto c = series_color(k);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_rectangle(cr, x_right + 12, y - 8, 14, k == 0 ? 4 : 2.5);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    std::string label = series[k].name;
    const auto last = std::find_if(series[k].points.rbegin(), series[k].points.rend(), [](const auto& p) { return plottable(p.second); });
    label += last == series[k].points.rend() ? "  no positive value" : "  " + short_number(last->second);
    detail::draw_text(cr, x_right + 32, y - 2, label, 11);
  }
  owner.reset();
  cairo_surface_flush(surface.get());
  return surface;
}

}  // namespace

std::array<double, 3> series_color(size_t k) {
  // The headline in dark blue, then a qualitative palette (Tableau 10 without its blue).
  static const std::array<std::array<double, 3>, 9> palette = {{{0.12, 0.35, 0.75},
                                                                {1.00, 0.50, 0.05},
                                                                {0.17, 0.63, 0.17},
                                                                {0.84, 0.15, 0.16},
                                                                {0.58, 0.40, 0.74},
                                                                {0.55, 0.34, 0.29},
                                                                {0.89, 0.47, 0.76},
                                                                {0.50, 0.50, 0.50},
                                                                {0.74, 0.74, 0.13}}};
  return palette[k % palette.size()];
}

std::vector<uint8_t> plot_log_lines_rgb(const std::vector<PlotSeries>& series, const LinePlotOptions& options) {
  return detail::surface_rgb(draw(series, options).get());
}

void write_log_line_plot(const std::vector<PlotSeries>& series, const LinePlotOptions& options, const std::filesystem::path& png) {
  const bool curve = std::any_of(series.begin(), series.end(), [](const PlotSeries& s) { return s.points.size() >= 2; });
  if (!curve) return;
  detail::write_png_atomically(draw(series, options).get(), png);
}

}  // namespace interact2ar::render
