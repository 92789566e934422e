// What `view`, `generate` and `stream` share to make the browser viewer (render/viewer.h): the
// panels of an output folder and the timeline of autoregressive windows.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/render/viewer.h"

namespace interact2ar::cli {

// The frames at which windows [{"start", ...}, ...] after the first begin.
inline std::vector<int64_t> seams_of_windows(const nlohmann::json& windows) {
  std::vector<int64_t> seams;
  for (const nlohmann::json& w : windows) {
    if (w.value("start", int64_t{0}) > 0) seams.push_back(w.value("start", int64_t{0}));
  }
  return seams;
}

// A stream's timeline from its windows [{"start", "frames", "text"}, ...]: one segment per run
// of windows with the same prompt, a seam at every window after the first.
inline void add_stream_timeline(render::ViewerPanel& panel, const nlohmann::json& stream_summary) {
  const nlohmann::json windows = stream_summary.value("windows", nlohmann::json::array());
  for (const nlohmann::json& w : windows) {
    const std::string text = w.value("text", std::string());
    const int64_t start = w.value("start", int64_t{0}), frames = w.value("frames", int64_t{0});
    if (!panel.segments.empty() && panel.segments.back().text == text) {
      panel.segments.back().frames = start + frames - panel.segments.back().start;
    } else {
      panel.segments.push_back({text, start, frames});
    }
  }
  panel.seams = seams_of_windows(windows);
}

// The panels of one `view` input: a motion file or Inter-X folder, a sample folder, or a
// generate / stream output folder, of which the first `limit` samples (view_command.cc).
std::vector<render::ViewerPanel> viewer_panels_of(const std::filesystem::path& input, size_t limit = SIZE_MAX);

}  // namespace interact2ar::cli
