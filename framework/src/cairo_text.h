// Private to the framework: text drawing shared by the plots and the renders.
#pragma once

#include <cairo.h>

#include <string>

namespace interact2ar::detail {

// Draws `text` with its baseline at y, starting at x (or ending at x when right-aligned).
inline void draw_text(cairo_t* cr, double x, double y, const std::string& text, double size, bool right = false) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, right ? x - ext.x_advance : x, y);
  cairo_show_text(cr, text.c_str());
}

}  // namespace interact2ar::detail
