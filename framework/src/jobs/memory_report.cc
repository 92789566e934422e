// Job "memory_report": what a memory strategy shows the denoiser, window by window.
//
// Simulates autoregressive generation of `total_frames` frames in windows of `window_frames`
// and runs the configured strategy's select() on the history that exists before each window
// (a history whose feature value is the frame index, so the gathered frames prove which frames
// were taken). Writes memory_report.json and memory_timeline.png per run; over a sweep,
// memory_comparison.png shows the last window of every run on one axis.
#include <cmath>

#include <ATen/ATen.h>

#include "interact2ar/render/memory_plot.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

std::string short_config(const nlohmann::json& config) {
  std::string text = config.value("type", std::string("?"));
  std::string opts;
  for (auto it = config.begin(); it != config.end(); ++it) {
    if (it.key() == "type") continue;
    opts += (opts.empty() ? "" : " ") + it.key() + "=" + it.value().dump();
  }
  return opts.empty() ? text : text + " " + opts;
}

class MemoryReportJob : public Job {
 public:
  MemoryReportJob(int64_t total_frames, int64_t window_frames, nlohmann::json memory)
      : total_frames_(total_frames), window_frames_(window_frames), memory_(std::move(memory)) {}

  nlohmann::json run(const RunContext& context) override {
    std::unique_ptr<MemoryStrategy> strategy =
        context.registry->create_as<MemoryStrategy>(memory_, "/generation/memory");
    const int64_t windows = (total_frames_ + window_frames_ - 1) / window_frames_;
    // history[0, t, 0, 0] = t: gathered values are frame numbers.
    const at::Tensor history =
        at::arange(total_frames_, at::kFloat).view({1, total_frames_, 1, 1});

    nlohmann::json per_window = nlohmann::json::array();
    std::vector<MemoryPlotRow> rows;
    int64_t first_full = -1;
    double valid_sum = 0;
    for (int64_t k = 0; k < windows; ++k) {
      const int64_t start = k * window_frames_;
      const MemorySelection s =
          strategy->select(history.narrow(1, 0, start), at::full({1}, start, at::kLong));
      std::vector<int64_t> frames;
      const at::Tensor valid = s.valid[0];
      const at::Tensor gathered = s.frames.view({1, -1})[0];
      for (int64_t m = 0; m < valid.size(0); ++m) {
        if (valid[m].item<bool>()) frames.push_back(static_cast<int64_t>(std::lround(gathered[m].item<float>())));
      }
      const int64_t M = strategy->size();
      if (first_full < 0 && static_cast<int64_t>(frames.size()) == M) first_full = k;
      valid_sum += M > 0 ? static_cast<double>(frames.size()) / static_cast<double>(M) : 1.0;
      per_window.push_back({{"window", k},
                            {"start", start},
                            {"frames", std::min(window_frames_, total_frames_ - start)},
                            {"memory_frames", frames}});
      rows.push_back({"window " + std::to_string(k) + " @" + std::to_string(start), start,
                      std::min(window_frames_, total_frames_ - start), frames});
    }
    const nlohmann::json report = {
        {"memory", strategy->config()},
        {"memory_size", strategy->size()},
        {"span_frames", strategy->span()},
        {"offsets", strategy->offsets()},
        {"window_frames", window_frames_},
        {"total_frames", total_frames_},
        {"windows", per_window},
    };
    write_json_atomic(context.output_dir / "memory_report.json", report);
    write_memory_plot(context.output_dir / "memory_timeline.png",
                      "memory per window: " + short_config(strategy->config()), rows, total_frames_);

    const MemoryPlotRow& last = rows.back();
    return {
        {"memory", short_config(strategy->config())},
        {"M", strategy->size()},
        {"span", strategy->span()},
        {"frames_per_memory_frame",
         strategy->size() > 0 ? std::round(100.0 * static_cast<double>(strategy->span()) /
                                           static_cast<double>(strategy->size())) / 100.0
                              : 0.0},
        {"first_full_window", first_full},
        {"mean_valid_fraction", std::round(1000.0 * valid_sum / static_cast<double>(windows)) / 1000.0},
        {"last_window", {{"start", last.window_start}, {"frames", last.window_frames},
                         {"memory", last.memory}, {"total_frames", total_frames_}}},
    };
  }

 private:
  int64_t total_frames_;
  int64_t window_frames_;
  nlohmann::json memory_;
};

}  // namespace

JobSpec memory_report_job_spec() {
  JobSpec spec;
  spec.name = "memory_report";
  spec.description = "which frames a memory strategy selects for every window of a generation";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    OptionReader gen(experiment.raw("generation", nlohmann::json::object(),
                                    "autoregressive generation settings"),
                     "/generation", "generation");
    const int64_t window = gen.get<int64_t>("window_frames", 30, "frames per generated window (n)",
                                            Bounds::at_least(1));
    const nlohmann::json memory_config =
        gen.raw("memory", {{"type", "memory.mixed"}}, "memory strategy plugin and its options");
    gen.set_resolved("memory", registry.resolve(memory_config, "/generation/memory", PluginKind::kMemory));
    gen.finish();
    experiment.set_resolved("generation", gen.resolved());

    OptionReader rep(experiment.raw("memory_report", nlohmann::json::object(), "report settings"),
                     "/memory_report", "memory_report");
    const int64_t total = rep.get<int64_t>("total_frames", 300, "length of the simulated generation",
                                           Bounds::at_least(1));
    rep.finish();
    experiment.set_resolved("memory_report", rep.resolved());
    return std::make_unique<MemoryReportJob>(total, window, memory_config);
  };
  spec.summarize = [](const fs::path& dir, const std::vector<nlohmann::json>& summaries) {
    if (summaries.size() < 2) return;
    std::vector<MemoryPlotRow> rows;
    int64_t total = 0;
    for (const nlohmann::json& s : summaries) {
      const nlohmann::json& last = s["last_window"];
      rows.push_back({s["memory"].get<std::string>(), last["start"].get<int64_t>(),
                      last["frames"].get<int64_t>(), last["memory"].get<std::vector<int64_t>>()});
      total = std::max(total, last["total_frames"].get<int64_t>());
    }
    write_memory_plot(dir / "memory_comparison.png", "memory of the last window, per run", rows, total);
  };
  return spec;
}

}  // namespace interact2ar
