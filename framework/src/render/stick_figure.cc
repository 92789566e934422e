#include "interact2ar/render/stick_figure.h"

#include <cairo.h>
#include <unistd.h>

#include <ATen/ATen.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "cairo_text.h"
#include "interact2ar/errors.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/progress.h"

namespace interact2ar::render {

namespace fs = std::filesystem;

namespace {

using Vec = std::array<double, 3>;
Vec sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
Vec unit(const Vec& a) {
  const double n = std::sqrt(dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

constexpr double kFieldOfView = 40.0 * 3.14159265358979323846 / 180.0;

bool is_face(int64_t j) { return j >= 22 && j <= 24; }
bool is_finger(int64_t j) { return j >= 25; }

using detail::draw_text;

// Draws one frame (joints [P, 55, 3] float64 contiguous) into `cr`, in a cell at (ox, oy).
void draw_frame(cairo_t* cr, const at::Tensor& joints, const Camera& cam, int width, int height, double ox, double oy,
                const std::string& caption, const std::string& counter) {
  const motion::Skeleton& sk = motion::smplx_skeleton();
  cairo_save(cr);
  cairo_translate(cr, ox, oy);
  cairo_rectangle(cr, 0, 0, width, height);
  cairo_clip(cr);
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.98);
  cairo_paint(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);

  // Floor grid around the people, 1 m squares.
  const at::Tensor center = joints.view({-1, 3}).mean(0);
  const double gx = std::round(center[0].item<double>()), gz = std::round(center[2].item<double>());
  cairo_set_source_rgb(cr, 0.80, 0.82, 0.86);
  cairo_set_line_width(cr, 1.0);
  for (int k = -4; k <= 4; ++k) {
    for (int axis = 0; axis < 2; ++axis) {
      double a[3] = {gx + (axis ? k : -4), 0.0, gz + (axis ? -4 : k)};
      double b[3] = {gx + (axis ? k : 4), 0.0, gz + (axis ? 4 : k)};
      double ua, va, ub, vb;
      if (cam.project(a, &ua, &va) && cam.project(b, &ub, &vb)) {
        cairo_move_to(cr, ua, va);
        cairo_line_to(cr, ub, vb);
      }
    }
  }
  cairo_stroke(cr);

  const int64_t P = joints.size(0);
  const double* data = joints.data_ptr<double>();
  // Farther people first, so nearer ones are drawn over them.
  std::vector<std::pair<double, int64_t>> depth;
  for (int64_t p = 0; p < P; ++p) {
    const double* pelvis = data + p * motion::kJoints * 3;
    depth.emplace_back(dot(sub({pelvis[0], pelvis[1], pelvis[2]}, cam.eye), cam.forward), p);
  }
  std::sort(depth.rbegin(), depth.rend());
  for (const auto& [d, p] : depth) {
    const auto color = person_color(p);
    const double* pj = data + p * motion::kJoints * 3;
    std::vector<double> u(motion::kJoints), v(motion::kJoints);
    std::vector<bool> ok(motion::kJoints);
    for (int64_t j = 0; j < motion::kJoints; ++j) ok[static_cast<size_t>(j)] = cam.project(pj + j * 3, &u[static_cast<size_t>(j)], &v[static_cast<size_t>(j)]);
    cairo_set_source_rgb(cr, color[0], color[1], color[2]);
    for (int64_t j = 1; j < motion::kJoints; ++j) {
      const auto parent = static_cast<size_t>(sk.parents[static_cast<size_t>(j)]);
      const auto jj = static_cast<size_t>(j);
      if (is_face(j) || !ok[jj] || !ok[parent]) continue;
      cairo_set_line_width(cr, is_finger(j) ? 1.2 : 3.5);
      cairo_move_to(cr, u[parent], v[parent]);
      cairo_line_to(cr, u[jj], v[jj]);
      cairo_stroke(cr);
    }
    for (int64_t j = 0; j < motion::kJoints; ++j) {
      const auto jj = static_cast<size_t>(j);
      if (is_face(j) || !ok[jj]) continue;
      cairo_arc(cr, u[jj], v[jj], is_finger(j) ? 1.0 : 2.6, 0, 2 * 3.14159265358979323846);
      cairo_fill(cr);
    }
    // Head: a circle around the head joint, 11 cm radius in the world.
    const int64_t head = 15;
    if (ok[head]) {
      double top[3] = {pj[head * 3], pj[head * 3 + 1] + 0.11, pj[head * 3 + 2]};
      double ut, vt;
      if (cam.project(top, &ut, &vt)) {
        cairo_set_line_width(cr, 2.5);
        cairo_arc(cr, u[head], v[head], std::max(3.0, std::hypot(ut - u[head], vt - v[head])), 0, 2 * 3.14159265358979323846);
        cairo_stroke(cr);
      }
    }
  }
  cairo_set_source_rgb(cr, 0.12, 0.12, 0.14);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  if (!caption.empty()) draw_text(cr, 10, 22, caption, std::max(10.0, height / 28.0));
  draw_text(cr, width - 10, height - 10, counter, std::max(9.0, height / 36.0), true);
  cairo_restore(cr);
}

std::string counter_text(int64_t frame, int64_t frames, double fps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "frame %lld/%lld  %.2f s", static_cast<long long>(frame + 1),
                static_cast<long long>(frames), static_cast<double>(frame) / fps);
  return buf;
}

}  // namespace

bool Camera::project(const double p[3], double* u, double* v) const {
  const Vec d = sub({p[0], p[1], p[2]}, eye);
  const double z = dot(d, forward);
  if (z <= 1e-3) return false;
  *u = cx + focal * dot(d, right) / z;
  *v = cy - focal * dot(d, up) / z;
  return true;
}

Camera fit_camera(const at::Tensor& joints_in, int width, int height) {
  const at::Tensor pts = joints_in.reshape({-1, 3}).to(at::kDouble);
  const at::Tensor lo = std::get<0>(pts.min(0)), hi = std::get<0>(pts.max(0));
  const at::Tensor mid = (lo + hi) / 2;
  const double radius = std::max(0.5, ((hi - lo) / 2).norm().item<double>());
  const Vec center = {mid[0].item<double>(), mid[1].item<double>(), mid[2].item<double>()};
  // From the front-left (+Z is forward for the dataset's people), 20 degrees above.
  const double azimuth = 30.0 * 3.14159265358979323846 / 180.0, elevation = 20.0 * 3.14159265358979323846 / 180.0;
  const Vec direction = {std::sin(azimuth) * std::cos(elevation), std::sin(elevation), std::cos(azimuth) * std::cos(elevation)};
  const double aspect = std::min(1.0, static_cast<double>(width) / height);
  const double distance = radius / std::sin(kFieldOfView / 2 * aspect) * 1.02;
  Camera cam;
  cam.eye = {center[0] + direction[0] * distance, center[1] + direction[1] * distance, center[2] + direction[2] * distance};
  cam.forward = unit(sub(center, cam.eye));
  cam.right = unit(cross(cam.forward, {0, 1, 0}));
  cam.up = cross(cam.right, cam.forward);
  cam.focal = (height / 2.0) / std::tan(kFieldOfView / 2);
  cam.cx = width / 2.0;
  cam.cy = height / 2.0;
  return cam;
}

std::vector<uint8_t> render_frame_rgb(const at::Tensor& joints, const Camera& camera, const RenderOptions& o,
                                      int64_t frame, int64_t frames, double fps) {
  detail::SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, o.width, o.height));
  detail::ContextPtr cr(cairo_create(surface.get()));
  draw_frame(cr.get(), joints.to(at::kDouble).contiguous(), camera, o.width, o.height, 0, 0, o.caption,
             counter_text(frame, frames, fps));
  cairo_surface_flush(surface.get());
  return detail::surface_rgb(surface.get());
}

void render_clip(const motion::MotionClip& clip, const fs::path& out, RenderOptions o) {
  const std::string ext = out.extension().string();
  if (ext != ".mp4" && ext != ".gif" && ext != ".png") {
    throw UsageError("render: output must end in .mp4, .gif or .png, got '" + out.string() + "'");
  }
  if (o.width < 64 || o.height < 64 || o.width > 8192 || o.height > 8192) throw UsageError("render: size must be 64..8192 pixels");
  o.width += o.width % 2;  // H.264 wants even sizes
  o.height += o.height % 2;
  if (o.caption.empty() && !clip.texts.empty()) o.caption = clip.texts.front();
  const at::Tensor joints = motion::forward_kinematics(clip.motion.to(at::kDouble)).positions.contiguous();  // [T, P, 55, 3]
  const int64_t T = joints.size(0);
  if (T == 0) throw DataError("render: the motion has no frames");
  std::error_code ec;
  if (out.has_parent_path()) fs::create_directories(out.parent_path(), ec);
  const fs::path tmp = out.parent_path() / (out.stem().string() + ".tmp." + std::to_string(::getpid()) + ext);

  if (ext == ".png") {
    const int n = static_cast<int>(std::min<int64_t>(o.sheet_frames, T));
    const int columns = std::min(n, std::max(1, o.sheet_columns));
    const int rows = (n + columns - 1) / columns;
    const int cell_w = o.width / 2, cell_h = o.height / 2;
    const Camera cam = fit_camera(joints, cell_w, cell_h);
    const int title = 30;
    detail::SurfacePtr surface(
        cairo_image_surface_create(CAIRO_FORMAT_RGB24, columns * cell_w, rows * cell_h + title));
    detail::ContextPtr cr(cairo_create(surface.get()));
    cairo_set_source_rgb(cr.get(), 1, 1, 1);
    cairo_paint(cr.get());
    cairo_set_source_rgb(cr.get(), 0.1, 0.1, 0.1);
    cairo_select_font_face(cr.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    draw_text(cr.get(), 8, 21, o.caption, 15);
    for (int i = 0; i < n; ++i) {
      const int64_t f = n == 1 ? 0 : static_cast<int64_t>(std::llround(static_cast<double>(i) * static_cast<double>(T - 1) / (n - 1)));
      draw_frame(cr.get(), joints[f], cam, cell_w - 2, cell_h - 2, (i % columns) * cell_w + 1, title + (i / columns) * cell_h + 1,
                 "", counter_text(f, T, clip.fps));
    }
    cairo_surface_flush(surface.get());
    const cairo_status_t status = cairo_surface_write_to_png(surface.get(), tmp.c_str());
    if (status != CAIRO_STATUS_SUCCESS) throw IoError(std::string("cannot write PNG: ") + cairo_status_to_string(status), tmp.string());
  } else {
    const Camera cam = fit_camera(joints, o.width, o.height);
    char fps_text[32];
    std::snprintf(fps_text, sizeof fps_text, "%.6g", clip.fps);
    const std::string codec = ext == ".mp4" ? "-c:v libx264 -pix_fmt yuv420p -crf 20 -f mp4"
                                            : "-vf \"split[a][b];[a]palettegen[p];[b][p]paletteuse\" -f gif";
    const std::string cmd = "ffmpeg -hide_banner -loglevel error -y -f rawvideo -pix_fmt rgb24 -s " + std::to_string(o.width) + "x" +
                            std::to_string(o.height) + " -r " + fps_text + " -i - " + codec + " '" + tmp.string() + "'";
    FILE* pipe = popen(cmd.c_str(), "w");
    if (pipe == nullptr) throw IoError("cannot start ffmpeg (is it installed?)", out.string());
    ProgressBar bar("render", T, {30.0, "frame"});
    bool write_failed = false;
    for (int64_t f = 0; f < T && !write_failed; ++f) {
      const std::vector<uint8_t> rgb = render_frame_rgb(joints[f], cam, o, f, T, clip.fps);
      write_failed = std::fwrite(rgb.data(), 1, rgb.size(), pipe) != rgb.size();
      bar.advance();
    }
    bar.finish();
    const int status = pclose(pipe);
    if (write_failed || status != 0) {
      fs::remove(tmp, ec);
      throw IoError("ffmpeg failed (exit status " + std::to_string(status) + "); is ffmpeg installed with libx264?", out.string());
    }
  }
  fs::rename(tmp, out, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError("cannot rename into place: " + ec.message(), out.string());
  }
  log_info("render: ", out.string(), " (", T, " frames, ", clip.motion.size(1), " people)");
}

void render_strip_sheet(const std::vector<SheetStrip>& strips, const fs::path& out, const StripSheetOptions& o) {
  if (out.extension() != ".png") throw UsageError("sheet: output must end in .png, got '" + out.string() + "'");
  if (strips.empty()) throw DataError("sheet: nothing to draw");
  if (o.frames < 1 || o.columns < 1 || o.frame_width < 32 || o.frame_height < 32) throw UsageError("sheet: bad layout");
  if (!(0 <= o.from && o.from <= o.to && o.to <= 1)) throw UsageError("sheet: frames must come from within the clip (0 <= from <= to <= 1)");
  const int label_h = 20, title_h = o.title.empty() ? 0 : 34, gap = 6;
  const int strip_w = o.frames * o.frame_width, cell_w = strip_w + gap, cell_h = label_h + o.frame_height + gap;
  const int columns = std::min<int>(o.columns, static_cast<int>(strips.size()));
  const int rows = (static_cast<int>(strips.size()) + columns - 1) / columns;
  detail::SurfacePtr surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, columns * cell_w + gap, title_h + rows * cell_h + gap));
  detail::ContextPtr cr(cairo_create(surface.get()));
  cairo_set_source_rgb(cr.get(), 1, 1, 1);
  cairo_paint(cr.get());
  cairo_select_font_face(cr.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_source_rgb(cr.get(), 0.1, 0.1, 0.1);
  if (!o.title.empty()) draw_text(cr.get(), gap + 2, 24, o.title, 18);
  for (size_t k = 0; k < strips.size(); ++k) {
    const at::Tensor joints = motion::forward_kinematics(strips[k].motion.to(at::kDouble)).positions.contiguous();
    const int64_t T = joints.size(0);
    if (T == 0) throw DataError("sheet: '" + strips[k].label + "' has no frames");
    const double x0 = gap + static_cast<double>(static_cast<int>(k) % columns) * cell_w;
    const double y0 = title_h + gap + static_cast<double>(static_cast<int>(k) / columns) * cell_h;
    cairo_select_font_face(cr.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_source_rgb(cr.get(), 0.1, 0.1, 0.1);
    draw_text(cr.get(), x0 + 2, y0 + 15, strips[k].label, 13);
    const Camera cam = fit_camera(joints, o.frame_width, o.frame_height);
    for (int i = 0; i < o.frames; ++i) {
      const double u = o.frames == 1 ? 0.5 * (o.from + o.to) : o.from + (o.to - o.from) * i / (o.frames - 1);
      const int64_t f = std::clamp<int64_t>(std::llround(u * static_cast<double>(T - 1)), 0, T - 1);
      draw_frame(cr.get(), joints[f], cam, o.frame_width - 2, o.frame_height - 2, x0 + i * o.frame_width + 1, y0 + label_h, "", "");
    }
  }
  cairo_surface_flush(surface.get());
  std::error_code ec;
  if (out.has_parent_path()) fs::create_directories(out.parent_path(), ec);
  detail::write_png_atomically(surface.get(), out);
  log_info("sheet: ", out.string(), " (", strips.size(), " strips)");
}

}  // namespace interact2ar::render
