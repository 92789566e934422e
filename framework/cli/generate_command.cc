// `interact2ar generate`: samples interactions from a trained checkpoint.
//
//   generate --checkpoint C --prompt "..." [--frames N] [--num-samples K] [--seed S]
//            [--guidance G] [--steps D] --out DIR [--no-render]
//
// Autoregressive generation (autoregressive.h) is on when the checkpoint was trained in windows
// (training.window_frames > 0: its memory plugin and window length are the defaults) or when
// --memory is given: windows of --window frames, --steps (default 10) DDIM steps each, memory
// from the frames generated so far. --schedule replaces --prompt/--frames by a prompt schedule
// (temporal composition), --disturbances displaces people between windows, --continue starts
// from the first --continue-frames frames of a motion (a motion .npz or an Inter-X sequence
// folder), which every sample continues: memory, not output; the seams then include where the
// generated frames meet them.
// --postprocess runs the given steps (postprocess.h) on every sample before it is written.
// Per sample, in DIR/sample-<k>/: the exports of the motion module (P1.npz, P2.npz in Inter-X
// and AMASS form, P1.bvh, P2.bvh, joints.npy, export.json), motion.npz (the toolkit's own
// file, for `render` and `export`), render.mp4 and sheet.png; in DIR/: viewer.html (the first
// samples side by side in the browser viewer, where three.js is fetched), generate.json with the
// prompt, the settings, the checkpoint's step and, per sample, the files, the closest distance
// between the two people's right wrists (a handshake's check) and the motion statistics; beside
// them the data's statistics for each prompt's nearest action (data_reference.h), where the
// checkpoint's training data is here (--no-data-reference skips it).
#include <ATen/ATen.h>

#include <chrono>
#include <iostream>
#include <optional>
#include <set>

#include "autoregressive_args.h"
#include "cli_util.h"
#include "interact2ar/autoregressive.h"
#include "interact2ar/data_reference.h"
#include "interact2ar/files.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/generation.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/sampling.h"
#include "sampling_args.h"
#include "view_panels.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

namespace {

// The command line's values.
struct GenerateArgs {
  std::string checkpoint, prompt, out, memory, schedule, disturbances, scene, postprocess, continue_from, weights;
  int64_t frames = 120, samples = 1, seed = 0, continue_frames = 0;
  SamplerSettings sampling;
  bool no_render = false;
  bool no_data_reference = false;
  bool window_given = false;
  bool ddim_given = false;  // --steps, --guidance or --eta
  bool moving_averages = true;  // --weights ema
};

// Parses and checks the arguments; false for --help.
bool parse_generate_args(const Args& args, GenerateArgs& a) {
  po::options_description options("generate options");
  options.add_options()
      ("checkpoint", po::value<std::string>(&a.checkpoint)->required(), "checkpoint.pt written by interact2ar train")
      ("prompt", po::value<std::string>(&a.prompt), "what the people do (or --schedule)")
      ("frames", po::value<int64_t>(&a.frames)->default_value(a.frames), "length, at the model's frame rate")
      ("num-samples", po::value<int64_t>(&a.samples)->default_value(a.samples), "samples of the prompt")
      ("seed", po::value<int64_t>(&a.seed)->default_value(a.seed), "random seed");
  add_weights_option(options, a.weights);
  add_sampler_options(options, a.sampling, a.memory);
  options.add_options()
      ("schedule", po::value<std::string>(&a.schedule), "prompt schedule, JSON file or text: [{\"text\": ..., \"frames\": N}, ...] (autoregressive)")
      ("disturbances", po::value<std::string>(&a.disturbances), "displacements, JSON file or text: [{\"person\", \"frame\", \"dx\", \"dz\", \"yaw_deg\"}, ...] (autoregressive)")
      ("continue", po::value<std::string>(&a.continue_from), "continue a motion: a motion .npz or an Inter-X folder <root>/motions/<id> (autoregressive)")
      ("continue-frames", po::value<int64_t>(&a.continue_frames)->default_value(a.continue_frames), "--continue: its first frames to continue, at the model's rate (0: all)")
      ("scene", po::value<std::string>(&a.scene), "four-person scene, JSON file or text: {\"couples\": [A-B, C-D], \"frames\", \"then\": {\"text\", \"frames\"}, \"spacing_m\"} (autoregressive)")
      ("out", po::value<std::string>(&a.out)->required(), "output folder")
      ("no-render", po::bool_switch(&a.no_render), "skip the mp4 and png renders")
      ("no-data-reference", po::bool_switch(&a.no_data_reference), "skip the training data's motion statistics beside the samples'")
      ("postprocess", po::value<std::string>(&a.postprocess), "postprocess steps: a JSON file or inline JSON array, e.g. '[{\"type\": \"postprocess.foot_contact_ceres\"}]'");
  po::variables_map vm;
  if (!parse_command("generate", "generate --checkpoint C (--prompt \"...\" | --schedule S) --out DIR [--frames N --num-samples K --seed S --weights ema|raw --guidance G --steps D --eta E --memory M --window N --seam-blend B --seam-anchor --seam-inpaint K --disturbances E --continue M --continue-frames N --postprocess P]",
                     args, options, {}, vm)) {
    return false;
  }
  if (a.frames < 2 || a.frames > 10000) throw UsageError("generate: --frames must be 2..10000, got " + std::to_string(a.frames));
  if (a.samples < 1 || a.samples > 1000) throw UsageError("generate: --num-samples must be 1..1000, got " + std::to_string(a.samples));
  check_sampler_options("generate", vm, a.sampling);
  a.moving_averages = moving_average_weights("generate", a.weights);
  if (a.seed < 0) throw UsageError("generate: --seed must be >= 0");
  if (static_cast<int>(!a.prompt.empty()) + static_cast<int>(!a.schedule.empty()) + static_cast<int>(!a.scene.empty()) != 1) {
    throw UsageError("generate: give one of --prompt, --schedule and --scene (they exclude each other)");
  }
  if (a.continue_frames < 0) throw UsageError("generate: --continue-frames must be >= 0, got " + std::to_string(a.continue_frames));
  if (a.continue_frames > 0 && a.continue_from.empty()) throw UsageError("generate: --continue-frames needs --continue");
  if (!a.continue_from.empty() && !a.scene.empty()) throw UsageError("generate: --continue does not apply to a --scene");
  a.window_given = vm.count("window") > 0;
  a.ddim_given = ddim_options_given(vm);
  return true;
}

// What is sampled: the schedule (one segment for a plain prompt), the disturbances, the scene.
struct GenerateRequest {
  std::vector<PromptSegment> schedule;
  std::vector<DisturbanceEvent> events;
  std::optional<FourPersonScene> scene;
  at::Tensor prefix;  // [T0, P, D] world units: what the samples continue (undefined: nothing)
  int64_t total_frames() const {
    int64_t total = 0;
    for (const auto& segment : schedule) total += segment.frames;
    return total;
  }
};

GenerateRequest read_request(const GenerateArgs& a) {
  GenerateRequest r;
  if (!a.schedule.empty()) r.schedule = read_prompt_schedule(json_argument("schedule", a.schedule), "--schedule");
  if (!a.disturbances.empty()) r.events = read_disturbances(json_argument("disturbances", a.disturbances), "--disturbances");
  if (!a.scene.empty()) r.scene = read_four_person_scene(json_argument("scene", a.scene), "--scene");
  if (r.scene && !r.events.empty()) throw UsageError("generate: --disturbances do not apply to a --scene");
  return r;
}

// The first `frames` frames (0: all) of the motion at `path`, at `fps` and with `persons` people.
at::Tensor continued_frames(const std::string& path, int64_t frames, double fps, int64_t persons) {
  const motion::MotionClip clip = motion::read_motion(path);
  if (clip.motion.size(1) != persons) {
    throw DataError("generate: --continue " + path + " has " + std::to_string(clip.motion.size(1)) + " people, the model makes " +
                    std::to_string(persons));
  }
  const at::Tensor motion = motion::resample(clip.motion, clip.fps, fps);
  if (frames > motion.size(0)) {
    throw UsageError("generate: --continue-frames " + std::to_string(frames) + " is more than the " + std::to_string(motion.size(0)) +
                     " frames of " + path + " at " + std::to_string(static_cast<int>(fps)) + " fps");
  }
  return motion.narrow(0, 0, frames > 0 ? frames : motion.size(0)).contiguous();
}

// Window by window: the schedule (or scene) with its disturbances; records every window and the
// autoregressive settings in `summary`.
at::Tensor generate_autoregressive(const GenerateArgs& a, const GenerateRequest& r, TrainedModel& model, const PluginRegistry& registry,
                                   const nlohmann::json& memory_config, const TrainedWindows& trained, nlohmann::json& summary) {
  const auto memory = registry.create_as<MemoryStrategy>(memory_config, "--memory");
  if (trained.window_frames == 0 && memory->size() > 0) {
    log_warn("generate: this checkpoint was trained on whole crops, never with memory; --memory ", memory->config().dump(), " may not help");
  }
  AutoregressiveOptions o = a.sampling.window_options(trained, a.samples, static_cast<uint64_t>(a.seed));
  if (r.prefix.defined()) o.prefix = r.prefix.unsqueeze(0).expand({a.samples, -1, -1, -1});
  nlohmann::json windows = nlohmann::json::array();
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& w) {
    windows.push_back({{"window", w.index}, {"start", w.start}, {"frames", w.frames}, {"text", w.text}, {"seconds", w.seconds}});
    log_info("generate: window ", w.index, " (frames ", w.start, "..", w.start + w.frames - 1, ") in ", w.seconds, " s");
  };
  const at::Tensor x = r.scene ? sample_four_person_scene(autoregressive_model(model), *memory, *r.scene, o, hooks)
                               : sample_autoregressive(autoregressive_model(model), *memory, r.schedule, r.events, o, hooks);
  summary["autoregressive"] = {{"memory", memory->config()}, {"window_frames", o.window_frames}, {"seam_blend_frames", o.seam_blend_frames}, {"seam_anchor", o.seam_anchor},
                               {"seam_inpaint_frames", o.seam_inpaint_frames},
                               {"windows", windows}};
  nlohmann::json schedule_json = nlohmann::json::array(), events_json = nlohmann::json::array();
  for (const auto& segment : r.schedule) schedule_json.push_back({{"text", segment.text}, {"frames", segment.frames}});
  if (r.scene) {
    summary["scene"] = {{"couples", {r.scene->first_text, r.scene->second_text}}, {"frames", r.scene->frames},
                        {"then", {{"text", r.scene->then_text}, {"frames", r.scene->then_frames}}}, {"spacing_m", r.scene->spacing_m}, {"people", 4}};
  }
  for (const auto& e : r.events) events_json.push_back({{"person", e.person}, {"frame", e.frame}, {"dx", e.dx}, {"dz", e.dz}, {"yaw_deg", e.yaw_deg}});
  summary["schedule"] = schedule_json;
  summary["disturbances"] = events_json;
  if (r.prefix.defined()) summary["continue"] = {{"motion", a.continue_from}, {"frames", r.prefix.size(0)}};
  return x;
}

// Per distinct prompt of the schedule, the data's statistics for its nearest action (null when
// the training data is not here).
nlohmann::json data_references(const GenerateRequest& r, const TrainedModel& model, uint64_t seed) {
  const std::optional<data::DatasetSplit> train = training_split_of(model.config);
  if (!train) return nullptr;
  nlohmann::json out = nlohmann::json::array();
  std::set<std::string> seen;
  for (const PromptSegment& segment : r.schedule) {
    if (!seen.insert(segment.text).second) continue;
    const int64_t frames = segment.frames > 0 ? segment.frames : r.total_frames();
    const std::optional<DataReference> ref = data_reference(*train, segment.text, frames, model.fps, seed);
    nlohmann::json entry = ref ? ref->to_json() : nlohmann::json{{"action", nullptr}};
    entry["text"] = segment.text;
    out.push_back(std::move(entry));
  }
  return out;
}

at::Tensor generate_whole(const GenerateArgs& a, const GenerateRequest& r, TrainedModel& model) {
  return sample_motions(model, r.schedule[0].text, a.sampling.whole_options(r.total_frames(), a.samples, static_cast<uint64_t>(a.seed)));
}

}  // namespace

int generate_command(const GlobalOptions& global, const Args& args) {
  GenerateArgs a;
  if (!parse_generate_args(args, a)) return 0;
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  const PostprocessChain chain =
      PostprocessChain::build(registry, a.postprocess.empty() ? nlohmann::json() : read_postprocess_argument(a.postprocess), "--postprocess");
  GenerateRequest r = read_request(a);
  TrainedModel model = load_trained_model(a.checkpoint, registry, a.moving_averages);
  refuse_ddim_options_for_baseline("generate", a.checkpoint, model.baseline != nullptr, a.ddim_given);

  // Autoregressive when asked for, or when the model was trained in windows.
  const TrainedWindows trained = trained_windows(model);
  if (!a.memory.empty()) a.sampling.memory = memory_argument(a.memory);
  nlohmann::json memory_config;
  if (!a.memory.empty() || trained.window_frames > 0 || !r.schedule.empty() || !r.events.empty() || r.scene || a.window_given) {
    memory_config = a.sampling.resolved_memory(trained);
  }
  const bool autoregressive = !memory_config.is_null();
  if (!autoregressive && !r.events.empty()) throw UsageError("generate: --disturbances needs autoregressive generation");
  if (!a.continue_from.empty()) {
    if (!autoregressive) throw UsageError("generate: --continue needs autoregressive generation (a checkpoint trained in windows, or --memory)");
    r.prefix = continued_frames(a.continue_from, a.continue_frames, model.fps, model.persons);
    if (r.prefix.size(0) <= a.sampling.seam_inpaint_frames) {
      throw UsageError("generate: --continue needs more frames (" + std::to_string(r.prefix.size(0)) + ") than --seam-inpaint fixes (" +
                       std::to_string(a.sampling.seam_inpaint_frames) + ")");
    }
  }
  if (r.scene) {
    r.schedule = {{"A, B: " + r.scene->first_text, r.scene->frames}, {"C, D: " + r.scene->second_text, 0},
                  {"then B, C: " + r.scene->then_text, r.scene->then_frames}};
  } else if (r.schedule.empty()) {
    r.schedule = {{a.prompt, a.frames}};
  }

  const auto start = std::chrono::steady_clock::now();
  nlohmann::json summary = {{"prompt", r.schedule.size() == 1 ? r.schedule[0].text : std::string()}, {"checkpoint", fs::absolute(a.checkpoint).string()},
                            {"weights", a.weights}, {"step", model.step}, {"frames", r.total_frames()}, {"fps", model.fps}, {"seed", a.seed},
                            {"guidance", a.sampling.guidance}, {"steps", a.sampling.resolved_steps(autoregressive)}, {"eta", a.sampling.eta},
                            {"postprocess", chain.config()}};
  if (model.baseline) {
    const nlohmann::json& b = model.baseline->config();
    summary["baseline"] = b;
    summary["guidance"] = b.value("guidance", nlohmann::json(nullptr));
    summary["steps"] = b.value("decoding_steps", nlohmann::json(nullptr));
    summary["eta"] = nullptr;
  }
  const at::Tensor x = autoregressive ? generate_autoregressive(a, r, model, registry, memory_config, trained, summary) : generate_whole(a, r, model);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary["seconds"] = seconds;
  log_info("generate: ", a.samples, " sample(s) of ", r.total_frames(), " frames in ", seconds, " s");
  SampleWriteOptions write;
  write.render = !a.no_render;
  write.postprocess = &chain;
  std::string caption;
  for (const auto& segment : r.schedule) caption += (caption.empty() ? "" : " | ") + segment.text;  // a scene: all three prompts
  summary["samples"] = write_samples(x, model.fps, caption, a.out, write);
  if (autoregressive && !r.scene) {
    // Seams between windows against the rest (1: as smooth), per sample, before any postprocess;
    // continuing a motion, its frames are the first window.
    const int64_t window = a.sampling.resolved_window(trained);
    for (int64_t k = 0; k < a.samples; ++k) {
      const at::Tensor seen = r.prefix.defined() ? at::cat({r.prefix, x[k]}, 0) : x[k];
      summary["samples"][static_cast<size_t>(k)]["seams"] =
          measure_seams(seen, window, model.fps, a.sampling.seam_inpaint_frames, r.prefix.defined() ? r.prefix.size(0) : 0);
    }
  }
  if (!a.no_data_reference) summary["data_reference"] = data_references(r, model, static_cast<uint64_t>(a.seed));
  write_json_atomic(fs::path(a.out) / "generate.json", summary);
  const bool viewer = render::write_viewer_if_available(fs::path(a.out) / "viewer.html", viewer_panels_of(a.out, render::kMaxViewerPanels), caption);
  std::cout << "wrote " << a.samples << " sample(s) to " << a.out << " (generate.json" << (viewer ? ", viewer.html" : "") << ")\n";
  return 0;
}

}  // namespace interact2ar::cli
