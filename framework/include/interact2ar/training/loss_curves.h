// The loss curves of a training, for loss_curve.png.
//
// One series per numeric key of the log's step lines except the `excluded` ones, the `headline`
// key (the total) first and the others in the lines' key order, so every logged term gets its
// curve without a list to keep in step with the losses.
#pragma once

#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/render/line_plot.h"

namespace interact2ar::training {

class INTERACT2AR_API LossCurves {
 public:
  LossCurves(std::string headline, std::set<std::string> excluded);
  // A train_log.jsonl line; lines without "step" (the text pretraining's) are not curves.
  void add(const nlohmann::json& line);
  // The step lines of `log_file` up to `last_step` (a resumed run's curves continue the old
  // ones); nothing when the file does not exist.
  void read(const std::filesystem::path& log_file, int64_t last_step);
  // The log-scale plot (render/line_plot.h), written atomically; nothing before two points.
  void plot(const std::filesystem::path& png, const std::string& title) const;

 private:
  std::set<std::string> excluded_;
  std::vector<render::PlotSeries> series_;
};

}  // namespace interact2ar::training
