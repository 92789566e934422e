// `interact2ar generate`: samples interactions from a trained checkpoint.
//
//   generate --checkpoint C --prompt "..." [--frames N] [--num-samples K] [--seed S]
//            [--guidance G] [--steps D] --out DIR [--no-render]
//
// Per sample, in DIR/sample-<k>/: the exports of the motion module (P1.npz, P2.npz in Inter-X
// and AMASS form, P1.bvh, P2.bvh, joints.npy, export.json), motion.npz (the toolkit's own
// file, for `render` and `export`), render.mp4 and sheet.png; in DIR/: generate.json with the
// prompt, the settings, the checkpoint's step and, per sample, the files and the closest
// distance between the two people's right wrists (a handshake's check).
#include <torch/torch.h>

#include <chrono>
#include <iostream>

#include "cli_util.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/files.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/exporters.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/render/stick_figure.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

int generate_command(const GlobalOptions& global, const Args& args) {
  std::string checkpoint, prompt, out;
  int64_t frames = 120, samples = 1, seed = 0, steps = 50;
  double guidance = 2.5;
  bool no_render = false;
  po::options_description options("generate options");
  options.add_options()
      ("checkpoint", po::value<std::string>(&checkpoint)->required(), "checkpoint.pt written by interact2ar train")
      ("prompt", po::value<std::string>(&prompt)->required(), "what the people do")
      ("frames", po::value<int64_t>(&frames)->default_value(frames), "length, at the model's frame rate")
      ("num-samples", po::value<int64_t>(&samples)->default_value(samples), "samples of the prompt")
      ("seed", po::value<int64_t>(&seed)->default_value(seed), "random seed")
      ("guidance", po::value<double>(&guidance)->default_value(guidance), "classifier-free guidance scale (1: none)")
      ("steps", po::value<int64_t>(&steps)->default_value(steps), "DDIM steps")
      ("out", po::value<std::string>(&out)->required(), "output folder")
      ("no-render", po::bool_switch(&no_render), "skip the mp4 and png renders");
  po::variables_map vm;
  if (!parse_command("generate", "generate --checkpoint C --prompt \"...\" --out DIR [--frames N --num-samples K --seed S --guidance G --steps D]",
                     args, options, {}, vm)) {
    return 0;
  }
  if (frames < 2 || frames > 10000) throw UsageError("generate: --frames must be 2..10000, got " + std::to_string(frames));
  if (samples < 1 || samples > 1000) throw UsageError("generate: --num-samples must be 1..1000, got " + std::to_string(samples));
  if (steps < 1 || steps > 1000) throw UsageError("generate: --steps must be 1..1000, got " + std::to_string(steps));
  if (seed < 0) throw UsageError("generate: --seed must be >= 0");
  if (prompt.empty()) throw UsageError("generate: --prompt is empty");

  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  TrainedModel model = load_trained_model(checkpoint, registry);
  const auto start = std::chrono::steady_clock::now();
  torch::NoGradGuard no_grad;
  torch::manual_seed(static_cast<uint64_t>(seed));
  const torch::Tensor condition = model.text->encode({prompt}).pooled;  // [1, C]
  const diffusion::CosineSchedule schedule;
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    return denoise_with_condition(*model.denoiser, x, t, keep, condition);
  };
  diffusion::DdimOptions o;
  o.steps = steps;
  o.guidance = guidance;
  at::Generator gen = at::detail::createCPUGenerator(static_cast<uint64_t>(seed));
  const torch::Tensor x = diffusion::ddim_sample(schedule, call, {samples, frames, 2, 315}, o, gen) * model.std + model.mean;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log_info("generate: ", samples, " sample(s) of ", frames, " frames in ", seconds, " s");

  const torch::Tensor joints = motion::forward_kinematics(x.to(torch::kDouble)).positions;  // [K, T, 2, 55, 3]
  nlohmann::json summary = {{"prompt", prompt}, {"checkpoint", fs::absolute(checkpoint).string()}, {"step", model.step},
                            {"frames", frames}, {"fps", model.fps}, {"seed", seed}, {"guidance", guidance}, {"steps", steps},
                            {"seconds", seconds}, {"samples", nlohmann::json::array()}};
  for (int64_t k = 0; k < samples; ++k) {
    const fs::path dir = fs::path(out) / ("sample-" + std::to_string(k));
    motion::MotionClip clip;
    clip.motion = x[k].to(torch::kFloat).contiguous();
    clip.fps = model.fps;
    clip.texts = {prompt};
    clip.world_offset = torch::zeros({3});
    fs::create_directories(dir);
    motion::write_motion(dir / "motion.npz", clip);
    motion::ExportOptions e;
    e.formats = {"npz", "bvh", "joints"};
    std::vector<std::string> files = {"motion.npz"};
    for (const fs::path& f : motion::export_clip(clip, e, dir)) files.push_back(f.filename().string());
    if (!no_render) {
      render::RenderOptions r;
      render::render_clip(clip, dir / "render.mp4", r);
      render::render_clip(clip, dir / "sheet.png", r);
      files.insert(files.end(), {"render.mp4", "sheet.png"});
    }
    const double wrists = (joints[k].select(1, 0).select(1, 21) - joints[k].select(1, 1).select(1, 21)).norm(2, -1).min().item<double>();
    summary["samples"].push_back({{"folder", dir.filename().string()}, {"files", files}, {"min_right_wrist_distance_m", wrists}});
  }
  write_json_atomic(fs::path(out) / "generate.json", summary);
  std::cout << "wrote " << samples << " sample(s) to " << out << " (generate.json)\n";
  return 0;
}

}  // namespace interact2ar::cli
