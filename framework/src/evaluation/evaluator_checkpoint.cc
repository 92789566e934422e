#include "interact2ar/evaluation/evaluator_checkpoint.h"

#include <torch/torch.h>

#include "interact2ar/archive_file.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {

namespace fs = std::filesystem;

void save_evaluator_checkpoint(const fs::path& file, Evaluator& evaluator, const EvaluatorTrainingState& state) {
  torch::serialize::OutputArchive archive, net, opt;
  evaluator.module().save(net);
  state.optimizer->save(opt);
  archive.write("evaluator", net);
  archive.write("optimizer", opt);
  archive.write("step", torch::tensor(state.step, torch::kLong));
  archive.write("generator", state.generator->get_state());
  archive.write("config", c10::IValue(state.config.dump()));
  archive.write("fps", torch::tensor(state.fps, torch::kDouble));
  archive.write("frames", torch::tensor(state.frames, torch::kLong));
  write_archive_atomic(file, archive, "evaluator checkpoint");
}

int64_t load_evaluator_training_state(const fs::path& file, Evaluator& evaluator, torch::optim::Optimizer& optimizer, at::Generator& generator) {
  check_archive_integrity(file, "evaluator checkpoint");
  try {
    torch::serialize::InputArchive archive, net, opt;
    archive.load_from(file.string());
    archive.read("evaluator", net);
    archive.read("optimizer", opt);
    evaluator.module().load(net);
    optimizer.load(opt);
    torch::Tensor t, state;
    archive.read("step", t);
    archive.read("generator", state);
    generator.set_state(state);
    return t.item<int64_t>();
  } catch (const std::exception& e) {
    throw IoError(std::string("cannot resume from the evaluator checkpoint: ") + archive_error_text(e), file.string());
  }
}

TrainedEvaluator load_trained_evaluator(const fs::path& file, const PluginRegistry& registry) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw IoError("evaluator checkpoint not found", file.string());
  check_archive_integrity(file, "evaluator checkpoint");
  TrainedEvaluator out;
  torch::serialize::InputArchive archive, net;
  c10::IValue config;
  try {
    archive.load_from(file.string());
    archive.read("config", config);
  } catch (const std::exception& e) {
    throw IoError(std::string("not an evaluator checkpoint of interact2ar train-evaluator: ") + archive_error_text(e), file.string());
  }
  if (!config.isString()) throw IoError("damaged evaluator checkpoint: its configuration is not text", file.string());
  out.config = nlohmann::json::parse(config.toStringRef(), nullptr, false);
  if (!out.config.is_object() || !out.config.contains("evaluator")) {
    throw IoError("not an evaluator checkpoint (its configuration has no \"evaluator\"; a model checkpoint?)", file.string());
  }
  out.evaluator = registry.create_as<Evaluator>(out.config.at("evaluator"), "/evaluator");
  try {
    archive.read("evaluator", net);
    out.evaluator->module().load(net);
    torch::Tensor step, fps, frames;
    archive.read("step", step);
    archive.read("fps", fps);
    archive.read("frames", frames);
    out.step = step.item<int64_t>();
    out.fps = fps.item<double>();
    out.frames = frames.item<int64_t>();
  } catch (const std::exception& e) {
    throw IoError(std::string("evaluator checkpoint does not match its own configuration: ") + archive_error_text(e), file.string());
  }
  out.evaluator->module().eval();
  return out;
}

}  // namespace interact2ar
