// `interact2ar generate`: samples interactions from a trained checkpoint.
//
//   generate --checkpoint C --prompt "..." [--frames N] [--num-samples K] [--seed S]
//            [--guidance G] [--steps D] --out DIR [--no-render]
//
// Autoregressive generation (autoregressive.h) is on when the checkpoint was trained in windows
// (training.window_frames > 0: its memory plugin and window length are the defaults) or when
// --memory is given: windows of --window frames, --steps (default 10) DDIM steps each, memory
// from the frames generated so far. --schedule replaces --prompt/--frames by a prompt schedule
// (temporal composition), --disturbances displaces people between windows.
// --postprocess runs the given steps (postprocess.h) on every sample before it is written.
// Per sample, in DIR/sample-<k>/: the exports of the motion module (P1.npz, P2.npz in Inter-X
// and AMASS form, P1.bvh, P2.bvh, joints.npy, export.json), motion.npz (the toolkit's own
// file, for `render` and `export`), render.mp4 and sheet.png; in DIR/: generate.json with the
// prompt, the settings, the checkpoint's step and, per sample, the files and the closest
// distance between the two people's right wrists (a handshake's check).
#include <ATen/ATen.h>

#include <chrono>
#include <iostream>
#include <optional>

#include "autoregressive_args.h"
#include "cli_util.h"
#include "interact2ar/autoregressive.h"
#include "interact2ar/files.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/generation.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/sampling.h"
#include "sampling_args.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

int generate_command(const GlobalOptions& global, const Args& args) {
  std::string checkpoint, prompt, out, memory_arg, schedule_arg, disturbances_arg, scene_arg;
  int64_t frames = 120, samples = 1, seed = 0;
  SamplerSettings sampling;
  bool no_render = false;
  std::string postprocess;
  po::options_description options("generate options");
  options.add_options()
      ("checkpoint", po::value<std::string>(&checkpoint)->required(), "checkpoint.pt written by interact2ar train")
      ("prompt", po::value<std::string>(&prompt), "what the people do (or --schedule)")
      ("frames", po::value<int64_t>(&frames)->default_value(frames), "length, at the model's frame rate")
      ("num-samples", po::value<int64_t>(&samples)->default_value(samples), "samples of the prompt")
      ("seed", po::value<int64_t>(&seed)->default_value(seed), "random seed");
  add_sampler_options(options, sampling, memory_arg);
  options.add_options()
      ("schedule", po::value<std::string>(&schedule_arg), "prompt schedule, JSON file or text: [{\"text\": ..., \"frames\": N}, ...] (autoregressive)")
      ("disturbances", po::value<std::string>(&disturbances_arg), "displacements, JSON file or text: [{\"person\", \"frame\", \"dx\", \"dz\", \"yaw_deg\"}, ...] (autoregressive)")
      ("scene", po::value<std::string>(&scene_arg), "four-person scene, JSON file or text: {\"couples\": [A-B, C-D], \"frames\", \"then\": {\"text\", \"frames\"}, \"spacing_m\"} (autoregressive)")
      ("out", po::value<std::string>(&out)->required(), "output folder")
      ("no-render", po::bool_switch(&no_render), "skip the mp4 and png renders")
      ("postprocess", po::value<std::string>(&postprocess), "postprocess steps: a JSON file or inline JSON array, e.g. '[{\"type\": \"postprocess.foot_contact_ceres\"}]'");
  po::variables_map vm;
  if (!parse_command("generate", "generate --checkpoint C (--prompt \"...\" | --schedule S) --out DIR [--frames N --num-samples K --seed S --guidance G --steps D --eta E --memory M --window N --seam-blend B --disturbances E --postprocess P]",
                     args, options, {}, vm)) {
    return 0;
  }
  if (frames < 2 || frames > 10000) throw UsageError("generate: --frames must be 2..10000, got " + std::to_string(frames));
  if (samples < 1 || samples > 1000) throw UsageError("generate: --num-samples must be 1..1000, got " + std::to_string(samples));
  check_sampler_options("generate", vm, sampling);
  if (seed < 0) throw UsageError("generate: --seed must be >= 0");
  if (static_cast<int>(!prompt.empty()) + static_cast<int>(!schedule_arg.empty()) + static_cast<int>(!scene_arg.empty()) != 1) {
    throw UsageError("generate: give one of --prompt, --schedule and --scene (they exclude each other)");
  }

  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  const PostprocessChain chain =
      PostprocessChain::build(registry, postprocess.empty() ? nlohmann::json() : read_postprocess_argument(postprocess), "--postprocess");
  std::vector<PromptSegment> schedule;
  if (!schedule_arg.empty()) schedule = read_prompt_schedule(json_argument("schedule", schedule_arg), "--schedule");
  std::vector<DisturbanceEvent> events;
  if (!disturbances_arg.empty()) events = read_disturbances(json_argument("disturbances", disturbances_arg), "--disturbances");
  std::optional<FourPersonScene> scene;
  if (!scene_arg.empty()) scene = read_four_person_scene(json_argument("scene", scene_arg), "--scene");
  if (scene && !events.empty()) throw UsageError("generate: --disturbances do not apply to a --scene");
  TrainedModel model = load_trained_model(checkpoint, registry);

  // Autoregressive when asked for, or when the model was trained in windows.
  const TrainedWindows trained = trained_windows(model);
  if (!memory_arg.empty()) sampling.memory = memory_argument(memory_arg);
  nlohmann::json memory_config;
  if (!memory_arg.empty() || trained.window_frames > 0 || !schedule.empty() || !events.empty() || scene || vm.count("window")) {
    memory_config = sampling.resolved_memory(trained);
  }
  const bool autoregressive = !memory_config.is_null();
  if (!autoregressive && !events.empty()) throw UsageError("generate: --disturbances needs autoregressive generation");
  if (scene) {
    schedule = {{"A, B: " + scene->first_text, scene->frames}, {"C, D: " + scene->second_text, 0}, {"then B, C: " + scene->then_text, scene->then_frames}};
  } else if (schedule.empty()) {
    schedule = {{prompt, frames}};
  }
  int64_t total = 0;
  for (const auto& segment : schedule) total += segment.frames;
  const int64_t steps = sampling.resolved_steps(autoregressive), window = sampling.resolved_window(trained);
  const double guidance = sampling.guidance, eta = sampling.eta;
  const int64_t seam_blend = sampling.seam_blend_frames;

  const auto start = std::chrono::steady_clock::now();
  at::Tensor x;
  nlohmann::json windows = nlohmann::json::array();
  nlohmann::json summary = {{"prompt", schedule.size() == 1 ? schedule[0].text : std::string()}, {"checkpoint", fs::absolute(checkpoint).string()},
                            {"step", model.step}, {"frames", total}, {"fps", model.fps}, {"seed", seed}, {"guidance", guidance},
                            {"steps", steps}, {"eta", eta}, {"postprocess", chain.config()}};
  if (autoregressive) {
    const auto memory = registry.create_as<MemoryStrategy>(memory_config, "--memory");
    if (trained.window_frames == 0 && memory->size() > 0) {
      log_warn("generate: this checkpoint was trained on whole crops, never with memory; --memory ", memory->config().dump(), " may not help");
    }
    AutoregressiveOptions o;
    o.window_frames = window;
    o.steps = steps;
    o.seam_blend_frames = seam_blend;
    o.guidance = guidance;
    o.eta = eta;
    o.samples = samples;
    o.seed = static_cast<uint64_t>(seed);
    AutoregressiveHooks hooks;
    hooks.on_window = [&](const WindowRecord& r) {
      windows.push_back({{"window", r.index}, {"start", r.start}, {"frames", r.frames}, {"text", r.text}, {"seconds", r.seconds}});
      log_info("generate: window ", r.index, " (frames ", r.start, "..", r.start + r.frames - 1, ") in ", r.seconds, " s");
    };
    x = scene ? sample_four_person_scene(autoregressive_model(model), *memory, *scene, o, hooks)
              : sample_autoregressive(autoregressive_model(model), *memory, schedule, events, o, hooks);
    summary["autoregressive"] = {{"memory", memory->config()}, {"window_frames", window}, {"seam_blend_frames", seam_blend}, {"windows", windows}};
    nlohmann::json schedule_json = nlohmann::json::array(), events_json = nlohmann::json::array();
    for (const auto& segment : schedule) schedule_json.push_back({{"text", segment.text}, {"frames", segment.frames}});
    if (scene) {
      summary["scene"] = {{"couples", {scene->first_text, scene->second_text}}, {"frames", scene->frames},
                          {"then", {{"text", scene->then_text}, {"frames", scene->then_frames}}}, {"spacing_m", scene->spacing_m}, {"people", 4}};
    }
    for (const auto& e : events) events_json.push_back({{"person", e.person}, {"frame", e.frame}, {"dx", e.dx}, {"dz", e.dz}, {"yaw_deg", e.yaw_deg}});
    summary["schedule"] = schedule_json;
    summary["disturbances"] = events_json;
  } else {
    SamplingOptions whole;
    whole.frames = total;
    whole.samples = samples;
    whole.seed = static_cast<uint64_t>(seed);
    whole.guidance = guidance;
    whole.steps = steps;
    whole.eta = eta;
    x = sample_motions(model, schedule[0].text, whole);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary["seconds"] = seconds;
  log_info("generate: ", samples, " sample(s) of ", total, " frames in ", seconds, " s");
  SampleWriteOptions write;
  write.render = !no_render;
  write.postprocess = &chain;
  std::string caption;
  for (const auto& segment : schedule) caption += (caption.empty() ? "" : " | ") + segment.text;  // a scene: all three prompts
  summary["samples"] = write_samples(x, model.fps, caption, out, write);
  if (autoregressive && !scene) {
    // Seams between windows against the rest (1: as smooth), per sample, before any postprocess.
    for (int64_t k = 0; k < samples; ++k) summary["samples"][static_cast<size_t>(k)]["seams"] = measure_seams(x[k], window);
  }
  write_json_atomic(fs::path(out) / "generate.json", summary);
  std::cout << "wrote " << samples << " sample(s) to " << out << " (generate.json)\n";
  return 0;
}

}  // namespace interact2ar::cli
