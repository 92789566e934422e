// Private to the framework: text drawing and image output shared by the plots and the renders.
#pragma once

#include <cairo.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "interact2ar/errors.h"

namespace interact2ar::detail {

// Owners of cairo objects, so an exception between create and destroy leaks nothing.
struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;

// Draws `text` with its baseline at y, starting at x (or ending at x when right-aligned).
inline void draw_text(cairo_t* cr, double x, double y, const std::string& text, double size, bool right = false) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, right ? x - ext.x_advance : x, y);
  cairo_show_text(cr, text.c_str());
}

// A flushed CAIRO_FORMAT_RGB24 surface as packed RGB bytes (width * height * 3).
inline std::vector<uint8_t> surface_rgb(cairo_surface_t* surface) {
  const int width = cairo_image_surface_get_width(surface), height = cairo_image_surface_get_height(surface);
  const unsigned char* px = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  std::vector<uint8_t> rgb(static_cast<size_t>(width) * static_cast<size_t>(height) * 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const unsigned char* p = px + y * stride + x * 4;  // B G R x on little-endian
      uint8_t* q = rgb.data() + (static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)) * 3;
      q[0] = p[2];
      q[1] = p[1];
      q[2] = p[0];
    }
  }
  return rgb;
}

// Writes a flushed surface to `png` through a temporary file in the same folder, renamed into
// place, so a reader never sees half a picture and a failed write leaves the old one.
inline void write_png_atomically(cairo_surface_t* surface, const std::filesystem::path& png) {
  const std::filesystem::path tmp = png.string() + ".tmp." + std::to_string(::getpid()) + ".png";
  const cairo_status_t status = cairo_surface_write_to_png(surface, tmp.c_str());
  if (status != CAIRO_STATUS_SUCCESS) throw IoError(std::string("cannot write PNG: ") + cairo_status_to_string(status), tmp.string());
  std::error_code ec;
  std::filesystem::rename(tmp, png, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw IoError("cannot rename PNG into place: " + ec.message(), png.string());
  }
}

}  // namespace interact2ar::detail
