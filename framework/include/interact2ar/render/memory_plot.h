// A picture of which frames memory strategies select (the memory_report job's timelines).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "interact2ar/export.h"

namespace interact2ar {

struct INTERACT2AR_API MemoryPlotRow {
  std::string label;              // left of the row
  int64_t window_start = 0;       // the window being generated: [start, start + frames)
  int64_t window_frames = 0;
  std::vector<int64_t> memory;    // selected frames (valid ones only)
};

// One row per entry on a shared frame axis [0, total_frames): the window as a light bar, each
// memory frame as a dark tick, the span between the earliest memory frame and the window as a
// thin line. Written as PNG (atomically).
INTERACT2AR_API void write_memory_plot(const std::filesystem::path& png, const std::string& title,
                       const std::vector<MemoryPlotRow>& rows, int64_t total_frames);

}  // namespace interact2ar
