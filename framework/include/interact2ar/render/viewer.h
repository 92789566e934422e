// The browser viewer: one self-contained HTML file that plays interactions in 3-D.
//
// The page (framework/data/viewer.html and viewer.js) inlines three.js and its orbit controls
// from the npm package the set-up fetches (npm_packages.h), so it needs no network and opens
// from a file:// URL. Each panel is one motion: every person in its own colour
// (render/palette.h), spheres at the joints and capsules along the bones (hands included), a
// floor grid with shadows, an orbit camera; under it the prompt of the current schedule
// segment, a timeline with the segments and the autoregressive window seams, and the closest
// distance between the people over time. All panels share one clock: play/pause, speed and a
// frame scrubber. #frame=N in the URL opens it paused at frame N; #selftest makes the page check
// itself (tests/render/viewer_test.cc drives it in headless Chromium).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::motion {
struct MotionClip;
}

namespace interact2ar::render {

// Each panel is a WebGL context; browsers keep about 16 alive, and more would be too small to read.
inline constexpr size_t kMaxViewerPanels = 12;

struct INTERACT2AR_API ViewerSegment {
  std::string text;
  int64_t start = 0, frames = 0;
};

struct INTERACT2AR_API ViewerPanel {
  std::string title;
  at::Tensor motion;                    // [T, P, 315] (representation.h)
  double fps = 30.0;
  std::vector<ViewerSegment> segments;  // the prompt schedule; empty: one segment, `texts` joined
  std::vector<std::string> texts;       // the clip's prompt(s)
  std::vector<int64_t> seams;           // frames at which a new autoregressive window starts
};

// A panel of a clip: its motion, rate and prompts.
INTERACT2AR_API ViewerPanel viewer_panel(const motion::MotionClip& clip, const std::string& title);

// Whether the page can be made here (three.js fetched); `why` says what is missing otherwise.
INTERACT2AR_API bool viewer_available(std::string* why = nullptr);

// The page for `panels` (1 to kMaxViewerPanels; every panel is resampled to the first's frame
// rate). DataError when three.js is not there, naming what to run.
INTERACT2AR_API std::string viewer_html(const std::vector<ViewerPanel>& panels, const std::string& title);

// viewer_html written atomically to `file`.
INTERACT2AR_API void write_viewer(const std::filesystem::path& file, const std::vector<ViewerPanel>& panels, const std::string& title);

// Keeps the first kMaxViewerPanels panels, saying in the log (naming `where`) how many it left out.
INTERACT2AR_API void keep_first_panels(std::vector<ViewerPanel>& panels, const std::string& where);

// For jobs whose other outputs do not depend on the page: the first kMaxViewerPanels panels
// written, or a warning in the log saying why not (three.js not fetched); whether it was written.
INTERACT2AR_API bool write_viewer_if_available(const std::filesystem::path& file, std::vector<ViewerPanel> panels, const std::string& title);

}  // namespace interact2ar::render
