// Stick-figure renders of motions: pictures people look at instead of reading numbers.
//
// Each person is drawn in its own colour: body bones thick, finger bones thin (so hand poses are
// visible), joints as dots, over a floor grid (1 m squares on y = 0), with the text prompt as a
// caption and a frame counter. One perspective camera is fitted to the whole clip (all joints of
// all people over all frames), so both people stay in view and the camera never jumps.
//   .mp4 / .gif : every frame, piped as raw video to the `ffmpeg` command line
//   .png        : a contact sheet of evenly spaced frames
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/render/palette.h"

namespace interact2ar::render {

struct INTERACT2AR_API Camera {
  std::array<double, 3> eye{}, right{}, up{}, forward{};
  double focal = 1.0;          // pixels
  double cx = 0.0, cy = 0.0;   // image centre, pixels
  // Pixel coordinates of a world point; false when it lies behind the camera.
  bool project(const double p[3], double* u, double* v) const;
};

// A camera looking at the clip from the front-left, 20 degrees above, far enough that every
// joint of `joints` [T, P, 55, 3] (or [P, 55, 3]) fits the width x height image with a margin.
INTERACT2AR_API Camera fit_camera(const at::Tensor& joints, int width, int height);

struct INTERACT2AR_API RenderOptions {
  int width = 640;
  int height = 480;
  int sheet_frames = 8;     // contact sheet: frames shown
  int sheet_columns = 4;
  std::string caption;      // usually the prompt
};

// One frame as packed RGB bytes (width * height * 3), for tests and for callers that encode
// images themselves. joints: [P, 55, 3].
INTERACT2AR_API std::vector<uint8_t> render_frame_rgb(const at::Tensor& joints, const Camera& camera,
                                                      const RenderOptions& options, int64_t frame, int64_t frames,
                                                      double fps);

// Renders `clip` to `out` (.mp4, .gif or .png, by extension); written atomically.
INTERACT2AR_API void render_clip(const motion::MotionClip& clip, const std::filesystem::path& out,
                                 RenderOptions options);

// A sheet of labelled frame strips: one strip of `frames` evenly spaced frames per motion, laid
// out in `columns` columns, each strip with its own camera. For looking at many clips at once
// (`data sheet`: one strip per action).
struct INTERACT2AR_API SheetStrip {
  at::Tensor motion;  // [T, P, 315]
  std::string label;
};
struct INTERACT2AR_API StripSheetOptions {
  int frames = 4;         // per strip
  int columns = 4;        // strips per row
  int frame_width = 150;
  int frame_height = 150;
  // Frames are spread evenly over this part of each clip: the first and last moments of a clip
  // are usually people standing, not the interaction.
  double from = 0.12, to = 0.88;
  std::string title;
};
INTERACT2AR_API void render_strip_sheet(const std::vector<SheetStrip>& strips, const std::filesystem::path& out,
                                        const StripSheetOptions& options);

}  // namespace interact2ar::render
