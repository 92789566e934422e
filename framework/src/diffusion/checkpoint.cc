#include "interact2ar/checkpoint.h"

#include <torch/torch.h>

#include "interact2ar/archive_file.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

// An archive key older checkpoints may lack; `fallback` then.
int64_t optional_integer(torch::serialize::InputArchive& archive, const std::string& key, int64_t fallback) {
  torch::Tensor value;
  return archive.try_read(key, value) ? value.item<int64_t>() : fallback;
}

// What a damaged archive could hold that the modules would not catch: the normalisation, frame
// rate, people and step are checked before anything uses them.
void check_model_values(const TrainedModel& m, const fs::path& file) {
  const auto bad = [&](const std::string& what) { throw IoError("damaged checkpoint: " + what, file.string()); };
  for (const at::Tensor* t : {&m.mean, &m.std}) {
    if (!t->defined() || t->dim() != 1 || t->size(0) != motion::kFeatures || !t->is_floating_point()) {
      bad("the normalisation is not " + std::to_string(motion::kFeatures) + " values per person");
    }
    if (!at::isfinite(*t).all().item<bool>()) bad("the normalisation holds NaN or infinite values");
  }
  if (!(m.std > 0).all().item<bool>()) bad("a normalisation scale is not positive");
  if (!(m.fps > 0 && m.fps <= 1000)) bad("frame rate " + std::to_string(m.fps) + " is not in (0, 1000]");
  if (m.persons < 1 || m.persons > 64) bad(std::to_string(m.persons) + " people per motion (1..64)");
  if (m.step < 0) bad("negative step " + std::to_string(m.step));
}

// The configuration entry of a loaded checkpoint archive.
nlohmann::json configuration_of(torch::serialize::InputArchive& archive, const fs::path& file) {
  c10::IValue config;
  try {
    archive.read("config", config);
  } catch (const std::exception& e) {
    throw IoError(std::string("not a checkpoint of interact2ar train: ") + archive_error_text(e), file.string());
  }
  if (!config.isString()) throw IoError("damaged checkpoint: its configuration is not text", file.string());
  return nlohmann::json::parse(config.toStringRef(), nullptr, false);
}

// The archive of `file`, checked against its CRCs first.
void load_archive(torch::serialize::InputArchive& archive, const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw IoError("checkpoint not found", file.string());
  check_archive_integrity(file, "checkpoint");
  try {
    archive.load_from(file.string());
  } catch (const std::exception& e) {
    throw IoError(std::string("not a checkpoint of interact2ar train: ") + archive_error_text(e), file.string());
  }
}

}  // namespace

TrainedModel::TrainedModel() = default;
TrainedModel::TrainedModel(TrainedModel&&) noexcept = default;
TrainedModel& TrainedModel::operator=(TrainedModel&&) noexcept = default;
TrainedModel::~TrainedModel() = default;

std::vector<at::Tensor> checkpoint_parameters(TextEncoder& text, torch::nn::Module& network) {
  std::vector<torch::Tensor> p = text.module().parameters();
  const auto d = network.parameters();
  p.insert(p.end(), d.begin(), d.end());
  return p;
}

std::vector<at::Tensor> checkpoint_parameters(TextEncoder& text, Denoiser& denoiser) { return checkpoint_parameters(text, denoiser.module()); }

void save_training_checkpoint(const fs::path& file, TextEncoder& text, torch::nn::Module& network, const char* network_key,
                              const TrainingCheckpoint& state) {
  torch::serialize::OutputArchive archive, text_archive, network_archive, optimizer, averages;
  text.module().save(text_archive);
  network.save(network_archive);
  state.optimizer->save(optimizer);
  for (size_t i = 0; i < state.averages->size(); ++i) averages.write(std::to_string(i), (*state.averages)[i]);
  archive.write("text_encoder", text_archive);
  archive.write(network_key, network_archive);
  archive.write("optimizer", optimizer);
  archive.write("ema", averages);
  archive.write("step", torch::tensor(state.step, torch::kLong));
  archive.write("generator", state.generator->get_state());
  archive.write("default_generator", at::detail::getDefaultCPUGenerator().get_state());
  archive.write("config", c10::IValue(state.config.dump()));
  archive.write("mean", state.mean);
  archive.write("std", state.std);
  archive.write("fps", torch::tensor(state.fps, torch::kDouble));
  archive.write("persons", torch::tensor(state.persons, torch::kLong));
  write_archive_atomic(file, archive, "checkpoint");
}

void save_training_checkpoint(const fs::path& file, TextEncoder& text, Denoiser& denoiser, const TrainingCheckpoint& state) {
  save_training_checkpoint(file, text, denoiser.module(), kDenoiserKey, state);
}

int64_t load_training_checkpoint(const fs::path& file, TextEncoder& text, torch::nn::Module& network, const char* network_key,
                                 std::vector<at::Tensor>& averages, torch::optim::Optimizer& optimizer, at::Generator& generator) {
  check_archive_integrity(file, "checkpoint");
  torch::serialize::InputArchive archive, text_archive, network_archive, optimizer_archive, averages_archive;
  try {
    archive.load_from(file.string());
    archive.read("text_encoder", text_archive);
    archive.read(network_key, network_archive);
    archive.read("optimizer", optimizer_archive);
    archive.read("ema", averages_archive);
    text.module().load(text_archive);
    network.load(network_archive);
    optimizer.load(optimizer_archive);
    for (size_t i = 0; i < averages.size(); ++i) averages_archive.read(std::to_string(i), averages[i]);
    torch::Tensor step, state, default_state;
    archive.read("step", step);
    archive.read("generator", state);
    archive.read("default_generator", default_state);
    generator.set_state(state);
    at::Generator global = at::detail::getDefaultCPUGenerator();  // a handle: shares the global state
    global.set_state(default_state);
    return step.item<int64_t>();
  } catch (const std::exception& e) {  // c10::Error, or torch::jit's errors reading the archive's types
    throw IoError(std::string("cannot resume from checkpoint (does it belong to this experiment?): ") + archive_error_text(e), file.string());
  }
}

int64_t load_training_checkpoint(const fs::path& file, TextEncoder& text, Denoiser& denoiser, std::vector<at::Tensor>& averages,
                                 torch::optim::Optimizer& optimizer, at::Generator& generator) {
  return load_training_checkpoint(file, text, denoiser.module(), kDenoiserKey, averages, optimizer, generator);
}

nlohmann::json checkpoint_configuration(const fs::path& file) {
  torch::serialize::InputArchive archive;
  load_archive(archive, file);
  return configuration_of(archive, file);
}

TrainedModel load_trained_model(const fs::path& file, const PluginRegistry& registry, bool ema) {
  TrainedModel out;
  torch::serialize::InputArchive archive, text, network, averages;
  load_archive(archive, file);
  out.config = configuration_of(archive, file);
  const bool has_model = out.config.is_object() && out.config.contains("model") && out.config["model"].is_object() &&
                         out.config["model"].contains("text_encoder") &&
                         (out.config["model"].contains(kDenoiserKey) != out.config["model"].contains(kBaselineKey));
  if (!has_model) throw IoError("checkpoint has no model configuration", file.string());
  const nlohmann::json& model = out.config.at("model");
  const bool learned_baseline = model.contains(kBaselineKey);
  const char* network_key = learned_baseline ? kBaselineKey : kDenoiserKey;
  // Trained before canonical crops existed (no key): in the stored frame.
  const nlohmann::json training = out.config.value("training", nlohmann::json::object());
  out.canonical_crops = training.is_object() && training.contains("canonical_crops") && training["canonical_crops"].is_boolean() &&
                        training["canonical_crops"].get<bool>();
  out.seam_given_frames = training.is_object() && training.contains("seam_given_frames") && training["seam_given_frames"].is_number_integer()
                              ? training["seam_given_frames"].get<int64_t>()
                              : 0;
  try {
    out.text = registry.create_as<TextEncoder>(model.at("text_encoder"), "/model/text_encoder");
    if (learned_baseline) out.baseline = registry.create_as<LearnedBaseline>(model.at(kBaselineKey), "/model/baseline");
    else {
      // Trained before model.prediction existed (no key): x0.
      const nlohmann::json prediction = model.value("prediction", nlohmann::json("x0"));
      out.prediction = diffusion::parse_prediction(prediction.is_string() ? prediction.get<std::string>() : prediction.dump(), "/model/prediction");
      out.denoiser = diffusion::as_x0_predictor(registry.create_as<Denoiser>(model.at(kDenoiserKey), "/model/denoiser"), out.prediction);
    }
  } catch (Error& e) {
    e.set_file(file.string());
    throw;
  }
  torch::nn::Module& net = learned_baseline ? out.baseline->module() : out.denoiser->module();
  try {
    archive.read("text_encoder", text);
    archive.read(network_key, network);
    out.text->module().load(text);
    net.load(network);
    torch::Tensor step, fps;
    archive.read("step", step);
    archive.read("mean", out.mean);
    archive.read("std", out.std);
    archive.read("fps", fps);
    out.step = step.item<int64_t>();
    out.fps = fps.item<double>();
    out.persons = optional_integer(archive, "persons", out.persons);
    check_model_values(out, file);
    if (ema) {
      archive.read("ema", averages);
      std::vector<torch::Tensor> params = checkpoint_parameters(*out.text, net);
      torch::NoGradGuard no_grad;
      for (size_t i = 0; i < params.size(); ++i) {
        torch::Tensor average;
        averages.read(std::to_string(i), average);
        if (!average.sizes().equals(params[i].sizes())) throw IoError("damaged checkpoint: moving average " + std::to_string(i) + " has the wrong shape", file.string());
        params[i].copy_(average);
      }
    }
  } catch (const std::exception& e) {
    if (dynamic_cast<const Error*>(&e)) throw;
    throw IoError(std::string("checkpoint does not match its own configuration: ") + archive_error_text(e), file.string());
  }
  out.text->module().eval();
  net.eval();
  if (learned_baseline) {
    try {
      out.baseline->attach(out.text.get(), out.mean, out.std, out.persons);
    } catch (Error& e) {
      e.set_file(file.string());
      throw;
    }
  }
  return out;
}

}  // namespace interact2ar
