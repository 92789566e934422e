// `interact2ar checkpoint <checkpoint.pt>`: loads a trained model as generate and stream do
// (every check a damaged file fails, with its one-line error) and prints what it holds as JSON.
#include <iostream>

#include "cli_util.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar::cli {

int checkpoint_command(const GlobalOptions& global, const Args& args) {
  std::string file;
  po::options_description options("checkpoint options");
  po::variables_map vm;
  if (!parse_command("checkpoint", "checkpoint <checkpoint.pt>", args, options, {{"checkpoint", &file}}, vm)) return 0;
  if (file.empty()) throw UsageError("checkpoint: which file?");
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  const TrainedModel model = load_trained_model(file, registry);
  int64_t parameters = 0;
  const char* network = model.baseline ? kBaselineKey : kDenoiserKey;
  for (const auto& p : checkpoint_parameters(*model.text, model.baseline ? model.baseline->module() : model.denoiser->module())) parameters += p.numel();
  const nlohmann::json out = {{"file", file},
                              {"experiment", model.config.value("name", std::string())},
                              {"step", model.step},
                              {"parameters", parameters},
                              {"persons", model.persons},
                              {"fps", model.fps},
                              {"canonical_crops", model.canonical_crops},
                              {"seam_given_frames", model.seam_given_frames},
                              {"prediction", model.denoiser ? nlohmann::json(diffusion::to_string(model.prediction)) : nlohmann::json()},
                              {"text_encoder", model.config["model"]["text_encoder"]},
                              {network, model.config["model"][network]}};
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace interact2ar::cli
