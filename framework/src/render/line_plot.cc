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

// Where the plot area lies in the picture and the ranges it shows (log10 of the values).
struct PlotFrame {
  double x_left, x_right, y_top, y_bottom;
  double lo = HUGE_VAL, hi = -HUGE_VAL, x0 = HUGE_VAL, x1 = -HUGE_VAL;
  bool any_value = false;
  double px(double x) const { return x_left + (x_right - x_left) * (x - x0) / (x1 - x0); }
  double py(double v) const { return y_bottom - (y_bottom - y_top) * (std::log10(v) - lo) / (hi - lo); }
};

constexpr double kMarginLeft = 60, kMarginRight = 200, kMarginTop = 30, kMarginBottom = 40;  // the legend takes the right column

PlotFrame fit_frame(const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  PlotFrame f{kMarginLeft, o.width - kMarginRight, kMarginTop, o.height - kMarginBottom};
  for (const PlotSeries& s : series) {
    for (const auto& [x, v] : s.points) {
      f.x0 = std::min(f.x0, x);
      f.x1 = std::max(f.x1, x);
      if (!plottable(v)) continue;
      f.lo = std::min(f.lo, std::log10(v));
      f.hi = std::max(f.hi, std::log10(v));
    }
  }
  f.any_value = f.lo <= f.hi;
  if (!f.any_value) f.lo = 0, f.hi = 1;
  if (f.hi - f.lo < 1e-6) f.lo -= 0.5, f.hi += 0.5;  // a flat curve sits in the middle
  if (!(f.x1 > f.x0)) f.x1 = f.x0 + 1;
  return f;
}

// Decade grid lines where the range spans one, so values can be read off; the frame around.
void draw_grid(cairo_t* cr, const PlotFrame& f) {
  cairo_set_line_width(cr, 1);
  cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
  for (double d = std::ceil(f.lo); d <= std::floor(f.hi); d += 1) {
    cairo_move_to(cr, f.x_left, f.py(std::pow(10.0, d)));
    cairo_line_to(cr, f.x_right, f.py(std::pow(10.0, d)));
  }
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
  cairo_rectangle(cr, f.x_left, f.y_top, f.x_right - f.x_left, f.y_bottom - f.y_top);
  cairo_stroke(cr);
}

// Later series first, so the headline lies on top; a gap where a value cannot be plotted.
void draw_curves(cairo_t* cr, const std::vector<PlotSeries>& series, const PlotFrame& f) {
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
      if (open) cairo_line_to(cr, f.px(x), f.py(v));
      else cairo_move_to(cr, f.px(x), f.py(v));
      open = true;
    }
    cairo_stroke(cr);
  }
}

// The title (with the headline's last value), the step range, and each decade labelled (the
// axis ends too when fewer than two decades show).
void draw_labels(cairo_t* cr, const std::vector<PlotSeries>& series, const LinePlotOptions& o, const PlotFrame& f) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  std::string title = o.title + " (log scale)";
  if (!series.empty() && !series.front().points.empty()) {
    const auto& last = series.front().points.back();
    title += ": " + series.front().name + " " + short_number(last.second) + " at step " + step_number(last.first);
  }
  detail::draw_text(cr, kMarginLeft, 20, title, 13);
  detail::draw_text(cr, kMarginLeft, o.height - 12, "step " + step_number(f.x0) + " .. " + step_number(f.x1), 12);
  if (!f.any_value) return;
  const double first = std::ceil(f.lo), last = std::floor(f.hi);
  for (double d = first; d <= last; d += 1) detail::draw_text(cr, kMarginLeft - 6, f.py(std::pow(10.0, d)) + 4, short_number(std::pow(10.0, d)), 11, true);
  if (last - first < 1) {
    detail::draw_text(cr, kMarginLeft - 6, f.y_top + 10, short_number(std::pow(10.0, f.hi)), 11, true);
    detail::draw_text(cr, kMarginLeft - 6, f.y_bottom, short_number(std::pow(10.0, f.lo)), 11, true);
  }
}

// Legend: colour, name, last value.
void draw_legend(cairo_t* cr, const std::vector<PlotSeries>& series, const PlotFrame& f) {
  for (size_t k = 0; k < series.size(); ++k) {
    const double y = f.y_top + 14 + 18 * static_cast<double>(k);
    const auto c = series_color(k);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_rectangle(cr, f.x_right + 12, y - 8, 14, k == 0 ? 4 : 2.5);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    std::string label = series[k].name;
    const auto last = std::find_if(series[k].points.rbegin(), series[k].points.rend(), [](const auto& p) { return plottable(p.second); });
    label += last == series[k].points.rend() ? "  no positive value" : "  " + short_number(last->second);
    detail::draw_text(cr, f.x_right + 32, y - 2, label, 11);
  }
}

detail::SurfacePtr draw(const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  detail::SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, o.width, o.height));
  detail::ContextPtr owner(cairo_create(surface.get()));
  cairo_t* cr = owner.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const PlotFrame frame = fit_frame(series, o);
  draw_grid(cr, frame);
  draw_curves(cr, series, frame);
  draw_labels(cr, series, o, frame);
  draw_legend(cr, series, frame);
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
