#include "interact2ar/training/loss_curves.h"

#include <algorithm>
#include <fstream>

namespace interact2ar::training {

LossCurves::LossCurves(std::string headline, std::set<std::string> excluded) : excluded_(std::move(excluded)) {
  series_.push_back({std::move(headline), {}});
}

void LossCurves::add(const nlohmann::json& line) {
  if (!line.is_object() || !line.contains("step") || !line["step"].is_number()) return;
  const double step = line["step"].get<double>();
  for (const auto& [key, value] : line.items()) {
    if (key == "step" || excluded_.count(key) > 0 || !value.is_number()) continue;
    const std::string& name = key;  // a structured binding cannot be captured before C++20
    auto it = std::find_if(series_.begin(), series_.end(), [&name](const render::PlotSeries& s) { return s.name == name; });
    if (it == series_.end()) it = series_.insert(series_.end(), render::PlotSeries{name, {}});
    it->points.emplace_back(step, value.get<double>());
  }
}

void LossCurves::read(const std::filesystem::path& log_file, int64_t last_step) {
  std::ifstream in(log_file);
  std::string text;
  while (std::getline(in, text)) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_object() && j.contains("step") && j["step"].is_number() && j["step"].get<int64_t>() <= last_step) add(j);
  }
}

void LossCurves::plot(const std::filesystem::path& png, const std::string& title) const {
  render::LinePlotOptions o;
  o.title = title;
  render::write_log_line_plot(series_, o, png);
}

}  // namespace interact2ar::training
