// Job "quickstart": the README's main job, end to end at small scale.
//
//   1. dataset     writes the synthetic Inter-X ("dataset": synth/dataset.h options) unless the
//                  folder already holds one made with the same options;
//   2. train       the "train" job's stage on it ("data", "model", "losses", "training");
//   3. generation  loads the checkpoint's EMA weights and samples every prompt of
//                  "generation" (DDIM with guidance, optional postprocess steps), writing per
//                  sample the exports, an mp4 and a contact sheet under samples/<prompt>/,
//                  and viewer.html with every prompt's samples side by side (render/viewer.h);
//   4. checks      per prompt, optionally, the closest right-wrist distance every sample must
//                  reach (a handshake's hands meet); and per prompt the motion energy: the
//                  samples' mean joint speed within motion_energy_tolerance of the training
//                  data's for the prompt's nearest action (data_reference.h), so a frozen pose
//                  that holds hands out does not pass. Reported in quickstart.md /
//                  quickstart.json, and a warning when one fails.
// `--resume` continues an interrupted training (or skips a finished one) and regenerates.
#include <ATen/ATen.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <fstream>
#include <sstream>

#include "interact2ar/checkpoint.h"
#include "interact2ar/data_reference.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/generation.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/render/viewer.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/seed.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/sampling.h"
#include "train_job.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

struct PromptSpec {
  std::string text;
  double max_right_wrist_distance = 0;  // 0: no check
};

struct GenerationSpec {
  std::vector<PromptSpec> prompts;
  SamplingOptions sampling;
  bool render = true;
  nlohmann::json postprocess;  // array of steps
  double min_pelvis_distance = 0.2;  // a contact check also needs the people apart
  double motion_energy_tolerance = 0.3;  // samples' mean joint speed / the data's within 1 +/- this (0: no check)
  double max_acceleration_ratio = 2.0;   // ... with their mean joint acceleration at most this times the data's (motion, not jitter)
};

// A prompt's motion-energy check: its samples' mean joint speed against the data's.
struct EnergyCheck {
  std::optional<DataReference> reference;
  double sample_speed = 0, ratio = 0, sample_acceleration = 0, acceleration_ratio = 0;
  bool passed = true;
  nlohmann::json to_json() const {
    if (!reference) return nullptr;
    return {{"action", reference->action}, {"data_sequences", reference->sequences}, {"data_speed_m_per_s", reference->statistics.mean_speed},
            {"sample_speed_m_per_s", sample_speed}, {"ratio", ratio}, {"data_acceleration_m_per_s2", reference->statistics.mean_acceleration},
            {"sample_acceleration_m_per_s2", sample_acceleration}, {"acceleration_ratio", acceleration_ratio}, {"passed", passed}};
  }
};

GenerationSpec read_generation(OptionReader& experiment, const PluginRegistry& registry) {
  OptionReader g(experiment.raw("generation", nlohmann::json::object(), "prompts sampled after training"), "/generation", "generation");
  GenerationSpec spec;
  const nlohmann::json prompts = g.raw("prompts", nlohmann::json::array({"two people shake hands"}),
                                       "prompts: strings, or {\"text\", \"max_right_wrist_distance_m\"} objects");
  if (!prompts.is_array() || prompts.empty()) g.fail("prompts", "must be a non-empty array of prompts");
  nlohmann::json resolved_prompts = nlohmann::json::array();
  for (size_t i = 0; i < prompts.size(); ++i) {
    const std::string pointer = "/generation/prompts/" + std::to_string(i);
    PromptSpec p;
    if (prompts[i].is_string()) {
      p.text = prompts[i].get<std::string>();
      resolved_prompts.push_back({{"text", p.text}, {"max_right_wrist_distance_m", 0.0}});
    } else {
      OptionReader r(prompts[i], pointer, "generation");
      p.text = r.require<std::string>("text", "the prompt");
      p.max_right_wrist_distance = r.get<double>("max_right_wrist_distance_m", 0.0,
                                                 "every sample's two right wrists must come this close (m; 0: no check)", Bounds::at_least(0));
      r.finish();
      resolved_prompts.push_back(r.resolved());
    }
    if (p.text.empty()) {
      ConfigError e("the prompt is empty");
      e.set_pointer(pointer);
      throw e;
    }
    spec.prompts.push_back(p);
  }
  g.set_resolved("prompts", resolved_prompts);
  spec.sampling.frames = g.get<int64_t>("frames", 60, "frames per sample (at the model's frame rate)", Bounds::in_range(2, 10000));
  spec.sampling.samples = g.get<int64_t>("samples", 2, "samples per prompt", Bounds::in_range(1, 1000));
  SamplerSettings whole;
  whole.steps = SamplerSettings::kWholeSequenceSteps;
  whole = SamplerSettings::read(g, SamplerSettings::Keys::kWholeSequence, whole);
  spec.sampling.guidance = whole.guidance;
  spec.sampling.steps = whole.steps;
  spec.sampling.eta = whole.eta;
  spec.render = g.get<bool>("render", true, "write render.mp4 and sheet.png per sample");
  spec.min_pelvis_distance = g.get<double>("min_pelvis_distance_m", spec.min_pelvis_distance,
                                           "a wrist check passes only where the two pelvises also stay this far apart (m, ground plane): merged people touch trivially",
                                           Bounds::at_least(0));
  spec.motion_energy_tolerance = g.get<double>("motion_energy_tolerance", spec.motion_energy_tolerance,
                                               "every prompt's samples move with a mean joint speed within 1 +/- this of the training data's for its nearest action (0: no check)",
                                               Bounds::in_range(0, 1));
  spec.max_acceleration_ratio = g.get<double>("max_acceleration_ratio", spec.max_acceleration_ratio,
                                              "an energy check also needs the samples' mean joint acceleration at most this times the data's: speed made of jitter does not count",
                                              Bounds::greater_than(0));
  spec.postprocess = g.raw("postprocess", nlohmann::json::array(), "postprocess steps run on every sample (postprocess.h)");
  g.set_resolved("postprocess", PostprocessChain::build(registry, spec.postprocess, "/generation/postprocess").config());
  g.finish();
  experiment.set_resolved("generation", g.resolved());
  return spec;
}

class QuickstartJob : public Job {
 public:
  QuickstartJob(synth::SynthDatasetOptions dataset, TrainSpec train, GenerationSpec generation)
      : dataset_(std::move(dataset)), train_(std::move(train)), generation_(std::move(generation)) {}

  // The stages: dataset, training, then each prompt sampled, written and checked.
  nlohmann::json run(const RunContext& context) override {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    ensure_dataset();
    const double dataset_seconds = elapsed();
    const nlohmann::json train_row = make_train_job(train_)->run(context);
    if (train_row.value("interrupted", false)) {
      log_warn("quickstart: training was interrupted; continue with --resume");
      return {{"stage", "train (interrupted)"}, {"steps", train_row.value("steps", 0)}};
    }
    const double train_seconds = elapsed() - dataset_seconds;

    TrainedModel model = load_trained_model(context.output_dir / "checkpoint.pt", *context.registry);
    const PostprocessChain chain = PostprocessChain::build(*context.registry, generation_.postprocess, "/generation/postprocess");
    SampleWriteOptions write;
    write.render = generation_.render;
    write.postprocess = &chain;
    std::ostringstream md;
    md << report_header(model, train_row);
    md << "| prompt | samples | closest right wrists (m), per sample | closest pelvises (m) | check | mean joint speed (m/s): samples / data (action) | "
       << "mean joint acceleration (m/s²): samples / data | energy check |\n|---|---|---|---|---|---|---|---|\n";
    const std::optional<data::DatasetSplit> train_split = generation_.motion_energy_tolerance > 0 ? training_split_of(model.config) : std::nullopt;
    nlohmann::json prompts = nlohmann::json::array();
    int checks = 0, passed = 0;
    for (size_t i = 0; i < generation_.prompts.size(); ++i) {
      const nlohmann::json prompt = sample_and_check(context, model, i, write, train_split ? &*train_split : nullptr, md);
      if (prompt.at("check_max_right_wrist_distance_m").get<double>() > 0) {
        ++checks;
        passed += prompt.at("check_passed").get<bool>() ? 1 : 0;
      }
      if (!prompt.at("motion_energy").is_null()) {
        ++checks;
        passed += prompt.at("motion_energy").at("passed").get<bool>() ? 1 : 0;
      }
      prompts.push_back(prompt);
    }
    write_viewer(context, prompts);
    const double total = elapsed();
    md << "\nTimes: dataset " << static_cast<int>(dataset_seconds) << " s, training " << static_cast<int>(train_seconds) << " s, generation "
       << static_cast<int>(total - dataset_seconds - train_seconds) << " s, total " << static_cast<int>(total) << " s.\n";
    write_file_atomic(context.output_dir / "quickstart.md", md.str());
    write_json_atomic(context.output_dir / "quickstart.json",
                      {{"step", model.step}, {"prompts", prompts}, {"checks", checks}, {"checks_passed", passed},
                       {"seconds", {{"dataset", dataset_seconds}, {"train", train_seconds}, {"total", total}}}});
    char checks_text[32];
    std::snprintf(checks_text, sizeof checks_text, "%d/%d", passed, checks);
    return {{"steps", train_row.value("steps", 0)}, {"final_loss", train_row.value("final_loss", 0.0)}, {"prompts", prompts.size()},
            {"checks_passed", checks_text}, {"seconds", total}};
  }

 private:
  // The generator is deterministic, so an existing dataset with the same options and generator
  // version is the one these options write.
  void ensure_dataset() const {
    const fs::path synth_json = dataset_.out / "synth.json";
    std::error_code ec;
    bool up_to_date = false;
    if (fs::exists(synth_json, ec)) {
      const nlohmann::json existing = nlohmann::json::parse(std::ifstream(synth_json), nullptr, false);
      up_to_date = existing.is_object() && existing.contains("options") && existing["options"] == dataset_.to_json() &&
                   existing.value("generator_version", 1) == synth::kSynthGeneratorVersion;
    }
    if (up_to_date) {
      log_info("quickstart: dataset ", dataset_.out.string(), " is up to date");
      return;
    }
    const synth::SynthDatasetReport r = synth::write_synthetic_interx(dataset_);
    log_info("quickstart: wrote ", r.sequences, " sequences to ", dataset_.out.string(), " in ", r.seconds, " s");
  }

  // quickstart.md's opening: the sampling, the check, and what the model depends on besides its
  // configuration (its threads and BLAS kernels, docs/jobs/train.md).
  std::string report_header(const TrainedModel& model, const nlohmann::json& train_row) const {
    std::ostringstream md;
    md << "# Quickstart\n\nModel: step " << model.step << ", " << generation_.sampling.samples << " sample(s) of "
       << generation_.sampling.frames << " frames per prompt, " << generation_.sampling.steps << " DDIM steps (eta "
       << generation_.sampling.eta << "), guidance " << generation_.sampling.guidance << ". A check needs, in every sample, the right wrists within its distance and the pelvises never closer than "
       << generation_.min_pelvis_distance << " m.";
    if (generation_.motion_energy_tolerance > 0) {
      char text[64];
      std::snprintf(text, sizeof text, "%.3g", generation_.max_acceleration_ratio);
      md << " An energy check needs the samples' mean joint speed within ±" << static_cast<int>(std::lround(100 * generation_.motion_energy_tolerance))
         << "% of the training data's for the prompt's nearest action (crops of the same length), and their mean joint acceleration at most "
         << text << "× the data's (speed made of jitter does not count).";
    }
    md << "\n\n";
    const std::string kernels = train_row.value("blas_kernels", std::string()), pins = train_row.value("kernel_pins", std::string());
    md << "Trained on " << train_row.value("threads", int64_t{0}) << " torch thread(s) with "
       << (kernels.empty() ? std::string("a BLAS other than OpenBLAS") : "OpenBLAS's " + kernels + " kernels") << (pins.empty() ? "" : " (" + pins + ")")
       << ".\n\n";
    if (train_row.contains("text_pretraining")) {
      // The text pretraining of this run (absent when the training had already finished).
      const nlohmann::json& tp = train_row["text_pretraining"];
      char line[256];
      std::snprintf(line, sizeof line, "Text encoder: %lld contrastive steps (positives \"%s\")%s; training descriptions nearest their own action's mean: %.0f%% before, %.0f%% after.\n\n",
                    static_cast<long long>(tp.at("steps").get<int64_t>()), tp.at("positives").get<std::string>().c_str(),
                    tp.at("frozen").get<bool>() ? ", then frozen" : ", then fine-tuned",
                    100 * tp.at("separation_before").at("nearest_own_action_mean").get<double>(),
                    100 * tp.at("separation_after").at("nearest_own_action_mean").get<double>());
      md << line;
    }
    return md.str();
  }

  // Samples prompt `i`, writes its samples, adds its row to `md` and returns its summary.
  // The samples' mean joint speed against the data's for the prompt's nearest action.
  EnergyCheck check_energy(const nlohmann::json& samples, const std::string& text, const data::DatasetSplit* train, double fps, uint64_t seed) const {
    EnergyCheck c;
    if (train == nullptr) return c;
    c.reference = data_reference(*train, text, generation_.sampling.frames, fps, seed);
    if (!c.reference) return c;
    const double n = static_cast<double>(samples.size());
    for (const auto& s : samples) {
      c.sample_speed += s.at("statistics").at("mean_speed_m_per_s").get<double>() / n;
      c.sample_acceleration += s.at("statistics").at("mean_acceleration_m_per_s2").get<double>() / n;
    }
    const motion::MotionStatistics& data = c.reference->statistics;
    c.ratio = data.mean_speed > 0 ? c.sample_speed / data.mean_speed : 0.0;
    c.acceleration_ratio = data.mean_acceleration > 0 ? c.sample_acceleration / data.mean_acceleration : 0.0;
    c.passed = std::abs(c.ratio - 1) <= generation_.motion_energy_tolerance && c.acceleration_ratio <= generation_.max_acceleration_ratio;
    if (!c.passed) {
      log_warn("quickstart: energy check failed for \"", text, "\": the samples move at ", c.sample_speed, " m/s and accelerate at ", c.sample_acceleration,
               " m/s^2, the data's ", c.reference->action, " at ", data.mean_speed, " m/s and ", data.mean_acceleration, " m/s^2");
    }
    return c;
  }

  // viewer.html: every prompt's samples side by side (the first render::kMaxViewerPanels).
  void write_viewer(const RunContext& context, const nlohmann::json& prompts) const {
    std::vector<render::ViewerPanel> panels;
    for (const nlohmann::json& prompt : prompts) {
      for (const nlohmann::json& sample : prompt.at("samples")) {
        if (panels.size() == render::kMaxViewerPanels) break;
        const fs::path file = context.output_dir / prompt.at("folder").get<std::string>() / sample.at("folder").get<std::string>() / "motion.npz";
        panels.push_back(render::viewer_panel(motion::read_motion(file), prompt.at("text").get<std::string>() + " · " + sample.at("folder").get<std::string>()));
      }
    }
    render::write_viewer_if_available(context.output_dir / "viewer.html", std::move(panels), "Quickstart samples");
  }

  nlohmann::json sample_and_check(const RunContext& context, TrainedModel& model, size_t i, const SampleWriteOptions& write,
                                  const data::DatasetSplit* train, std::ostringstream& md) const {
    const PromptSpec& p = generation_.prompts[i];
    SamplingOptions sampling = generation_.sampling;
    sampling.seed = derive_seed(context.seed, "quickstart/generation/" + std::to_string(i));
    const at::Tensor x = sample_motions(model, p.text, sampling);
    const fs::path dir = context.output_dir / "samples" / file_name_slug(p.text);
    const nlohmann::json samples = write_samples(x, model.fps, p.text, dir, write);
    std::string distances, pelvises, verdict = "-";
    bool all_close = true;
    for (const auto& s : samples) {
      const double d = s.at("min_right_wrist_distance_m").get<double>();
      const double apart = s.at("min_pelvis_distance_m").get<double>();
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "%s%.3f", distances.empty() ? "" : ", ", d);
      distances += buffer;
      std::snprintf(buffer, sizeof buffer, "%s%.2f", pelvises.empty() ? "" : ", ", apart);
      pelvises += buffer;
      all_close = all_close && d <= p.max_right_wrist_distance && apart >= generation_.min_pelvis_distance;
    }
    if (p.max_right_wrist_distance > 0) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%s (<= %.2f m)", all_close ? "pass" : "FAIL", p.max_right_wrist_distance);
      verdict = buffer;
      if (!all_close) {
        log_warn("quickstart: check failed for \"", p.text, "\": right wrists not within ", p.max_right_wrist_distance,
                 " m (with the pelvises at least ", generation_.min_pelvis_distance, " m apart) in every sample");
      }
    }
    const EnergyCheck energy = check_energy(samples, p.text, train, model.fps, derive_seed(context.seed, "quickstart/data_reference/" + std::to_string(i)));
    std::string speeds = "–", accelerations = "–", energy_verdict = "–";
    if (energy.reference) {
      char buffer[128];
      std::snprintf(buffer, sizeof buffer, "%.3f / %.3f (%s): %.2f×", energy.sample_speed, energy.reference->statistics.mean_speed,
                    energy.reference->action.c_str(), energy.ratio);
      speeds = buffer;
      std::snprintf(buffer, sizeof buffer, "%.2f / %.2f: %.2f×", energy.sample_acceleration, energy.reference->statistics.mean_acceleration,
                    energy.acceleration_ratio);
      accelerations = buffer;
      energy_verdict = energy.passed ? "pass" : "FAIL";
    }
    md << "| " << p.text << " | `samples/" << file_name_slug(p.text) << "/` | " << distances << " | " << pelvises << " | " << verdict << " | "
       << speeds << " | " << accelerations << " | " << energy_verdict << " |\n";
    return {{"text", p.text}, {"folder", "samples/" + file_name_slug(p.text)}, {"seed", sampling.seed}, {"samples", samples},
            {"check_max_right_wrist_distance_m", p.max_right_wrist_distance}, {"check_passed", all_close}, {"motion_energy", energy.to_json()}};
  }

  synth::SynthDatasetOptions dataset_;
  TrainSpec train_;
  GenerationSpec generation_;
};

}  // namespace

JobSpec quickstart_job_spec() {
  JobSpec spec;
  spec.name = "quickstart";
  spec.description = "synthetic dataset, training, generation with renders and checks: the README's main job";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    OptionReader d(experiment.raw("dataset", nlohmann::json::object(), "the synthetic Inter-X to write (synth/dataset.h)"), "/dataset", "dataset");
    synth::SynthDatasetOptions dataset;
    dataset.out = d.get<std::string>("out", "runs/quickstart/synthetic_interx", "folder of the synthetic dataset");
    dataset.preset = d.choice("preset", dataset.preset, {"quickstart", "interx", "custom"}, "size preset");
    dataset.sequences = d.get<int64_t>("sequences", 0, "sequences (0: the preset's count; required for custom)", Bounds::at_least(0));
    dataset.seed = static_cast<uint64_t>(d.get<int64_t>("seed", 0, "the dataset's seed (independent of the experiment's)", Bounds::at_least(0)));
    d.finish();
    if (dataset.preset == "custom" && dataset.sequences == 0) d.fail("sequences", "preset \"custom\" needs a sequence count");
    experiment.set_resolved("dataset", d.resolved());
    TrainSpec train = read_train_spec(experiment, registry, dataset.out.string());
    if (fs::path(train.data.root).lexically_normal() != dataset.out.lexically_normal()) {
      ConfigError e("data.root (" + train.data.root + ") must be the dataset's folder (" + dataset.out.string() + ")");
      e.set_pointer("/data/root");
      throw e;
    }
    GenerationSpec generation = read_generation(experiment, registry);
    return std::make_unique<QuickstartJob>(std::move(dataset), std::move(train), std::move(generation));
  };
  return spec;
}

}  // namespace interact2ar
