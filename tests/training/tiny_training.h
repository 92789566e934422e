// A tiny diffusion training, run in-process through the jobs library: a 40-sequence synthetic
// dataset, a 3-word GloVe cache, the smallest text encoder and InterGen denoiser.
#pragma once

#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "framework/test_util.h"
#include "interact2ar/experiment.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/text/glove.h"

namespace interact2ar::testing {

// The message of the `Error` that `f` throws ("(no error)" when it throws none).
template <typename Error>
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

class TinyTraining {
 public:
  TinyTraining() {
    synth::SynthDatasetOptions data;
    data.out = dir_.path() / "data";
    data.preset = "custom";
    data.sequences = 40;
    synth::write_synthetic_interx(data);
    const auto wink = dir_.write("wink.json", R"({"dimensions":2,"words":["two","people","an"],)"
                                              R"("vectors":{"two":[0.5,1,1.1,0],"people":[2,3,3.6,1],"an":[4,5,6.4,2]}})");
    const std::filesystem::path cache = dir_.path() / "glove.bin";
    text::convert_wink_embeddings(wink, cache);
    experiment_ = {{"name", "tiny"}, {"seed", 4}, {"job", "train"},
                   {"data", {{"root", data.out.string()}, {"cache_dir", (dir_.path() / "cache").string()}}},
                   {"model", {{"text_encoder", {{"type", "text_encoder.glove_transformer"}, {"cache", cache.string()}, {"width", 16}, {"heads", 2},
                                                {"ff", 16}, {"layers", 1}, {"pooled_dims", 8}}},
                              {"denoiser", {{"type", "denoiser.intergen"}, {"condition_dims", 8}, {"blocks", 1}, {"heads", 2},
                                            {"latent", 16}, {"ff", 16}}}}},
                   {"training", {{"steps", 6}, {"batch_size", 3}, {"crop_frames", 12}, {"log_every", 1}, {"checkpoint_every", 3}}}};
    registry_.load_directory(PLUGIN_DIR);
  }

  nlohmann::json& experiment() { return experiment_; }
  const PluginRegistry& registry() const { return registry_; }
  std::filesystem::path out(const std::string& name) const { return dir_.path() / name; }
  const TempDir& dir() const { return dir_; }

  // Trains the experiment with `sets` ("training.steps=3", ...) applied, into out(name).
  ExperimentResult train(const std::string& name, const std::vector<std::string>& sets = {}, bool resume = false) const {
    const std::filesystem::path file = dir_.write(name + ".json", experiment_.dump(2));
    ExperimentRunOptions o;
    for (const auto& s : sets) o.overrides.push_back(Override::parse(s));
    o.output_dir = out(name).string();
    o.resume = resume;
    return run_experiment(file, registry_, o);
  }

  // The step lines of a run's train_log.jsonl (text pretraining lines left out).
  std::vector<nlohmann::json> log(const std::string& name) const {
    std::vector<nlohmann::json> lines;
    std::istringstream in(read_text_file(out(name) / "train_log.jsonl"));
    for (std::string line; std::getline(in, line);) {
      const nlohmann::json j = nlohmann::json::parse(line);
      if (j.contains("step")) lines.push_back(j);
    }
    return lines;
  }

 private:
  TempDir dir_;
  nlohmann::json experiment_;
  PluginRegistry registry_;
};

}  // namespace interact2ar::testing
