#include "interact2ar/render/memory_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>

#include "cairo_text.h"
#include "interact2ar/errors.h"

namespace interact2ar {

namespace fs = std::filesystem;

using detail::draw_text;

void write_memory_plot(const fs::path& png, const std::string& title,
                       const std::vector<MemoryPlotRow>& rows, int64_t total_frames) {
  // Label column as wide as the widest label (measured on a scratch surface).
  double label_w = 120;
  {
    cairo_surface_t* scratch = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1);
    cairo_t* m = cairo_create(scratch);
    cairo_select_font_face(m, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(m, 11);
    for (const MemoryPlotRow& r : rows) {
      cairo_text_extents_t ext;
      cairo_text_extents(m, r.label.c_str(), &ext);
      label_w = std::max(label_w, ext.x_advance + 10);
    }
    cairo_destroy(m);
    cairo_surface_destroy(scratch);
  }
  const double margin = 20, row_h = 22, top = 50, axis_h = 40;
  const int width = static_cast<int>(label_w) + 1000;
  const int height = static_cast<int>(top + row_h * static_cast<double>(rows.size()) + axis_h + margin);
  const double plot_w = width - label_w - 2 * margin;
  const double frames = static_cast<double>(std::max<int64_t>(total_frames, 1));
  auto x_of = [&](double f) { return label_w + margin + plot_w * f / frames; };

  const detail::SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  detail::ContextPtr owner(cairo_create(surface.get()));
  cairo_t* cr = owner.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  draw_text(cr, margin, 28, title, 16);

  for (size_t i = 0; i < rows.size(); ++i) {
    const MemoryPlotRow& r = rows[i];
    const double y = top + row_h * static_cast<double>(i);
    const double mid = y + row_h / 2;
    if (i % 2 == 0) {
      cairo_set_source_rgb(cr, 0.965, 0.965, 0.975);
      cairo_rectangle(cr, 0, y, width, row_h);
      cairo_fill(cr);
    }
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    draw_text(cr, label_w, mid + 4, r.label, 11, true);
    // The window being generated.
    cairo_set_source_rgb(cr, 0.62, 0.78, 0.95);
    cairo_rectangle(cr, x_of(static_cast<double>(r.window_start)), y + 4,
                    x_of(static_cast<double>(r.window_start + r.window_frames)) -
                        x_of(static_cast<double>(r.window_start)),
                    row_h - 8);
    cairo_fill(cr);
    if (!r.memory.empty()) {
      // Context span: from the earliest memory frame to the window.
      cairo_set_source_rgb(cr, 0.75, 0.55, 0.35);
      cairo_set_line_width(cr, 1);
      cairo_move_to(cr, x_of(static_cast<double>(r.memory.front())), mid + 0.5);
      cairo_line_to(cr, x_of(static_cast<double>(r.window_start)), mid + 0.5);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0.70, 0.25, 0.05);
      const double tick_w = std::max(1.5, plot_w / frames * 0.8);
      for (int64_t f : r.memory) {
        cairo_rectangle(cr, x_of(static_cast<double>(f)), y + 3, tick_w, row_h - 6);
      }
      cairo_fill(cr);
    }
  }
  // Frame axis.
  const double axis_y = top + row_h * static_cast<double>(rows.size()) + 8;
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 1);
  cairo_move_to(cr, x_of(0), axis_y + 0.5);
  cairo_line_to(cr, x_of(frames), axis_y + 0.5);
  cairo_stroke(cr);
  const double step = std::pow(10.0, std::floor(std::log10(frames / 4)));
  const double tick = frames / step > 10 ? step * 2 : step;
  for (double f = 0; f <= frames + 1e-9; f += tick) {
    cairo_move_to(cr, x_of(f) + 0.5, axis_y);
    cairo_line_to(cr, x_of(f) + 0.5, axis_y + 5);
    cairo_stroke(cr);
    draw_text(cr, x_of(f) - 8, axis_y + 18, std::to_string(static_cast<int64_t>(f)), 10);
  }
  draw_text(cr, x_of(frames), axis_y + 32, "frame (30 fps)", 10, true);
  cairo_set_source_rgb(cr, 0.62, 0.78, 0.95);
  cairo_rectangle(cr, margin, axis_y + 22, 12, 10);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  draw_text(cr, margin + 16, axis_y + 31, "window generated", 10);
  cairo_set_source_rgb(cr, 0.70, 0.25, 0.05);
  cairo_rectangle(cr, margin + 130, axis_y + 22, 4, 10);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  draw_text(cr, margin + 140, axis_y + 31, "memory frame", 10);

  owner.reset();
  cairo_surface_flush(surface.get());
  detail::write_png_atomically(surface.get(), png);
}

}  // namespace interact2ar
