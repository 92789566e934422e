#include "interact2ar/generation.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>

#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/exporters.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/statistics.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/render/stick_figure.h"
#include "interact2ar/synth/plausibility.h"

namespace interact2ar {

namespace fs = std::filesystem;

at::Tensor sample_motions(TrainedModel& model, const std::string& prompt, const SamplingOptions& options) {
  c10::NoGradGuard no_grad;
  // A learned baseline samples with its own method and settings.
  if (model.baseline) return model.baseline->generate(std::vector<std::string>(static_cast<size_t>(options.samples), prompt), options.frames, options.seed);
  // The text encoder draws nothing at eval time; the seed still fixes anything a plugin draws.
  at::manual_seed(options.seed);
  const at::Tensor condition = model.text->encode({prompt}).pooled;  // [1, C]
  const diffusion::CosineSchedule schedule;
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    return denoise_with_condition(*model.denoiser, x, t, keep, condition);
  };
  diffusion::DdimOptions o;
  o.steps = options.steps;
  o.guidance = options.guidance;
  o.eta = options.eta;
  diffusion::pair_halves(o);
  at::Generator gen = at::detail::createCPUGenerator(options.seed);
  const at::Tensor x = diffusion::ddim_sample(schedule, call, {options.samples, options.frames, model.persons, model.denoiser->features()}, o, gen);
  return (x * model.std + model.mean).to(at::kFloat).contiguous();
}

at::Tensor sample_motions_for_prompts(TrainedModel& model, const std::vector<std::string>& prompts, const SamplingOptions& options,
                                      const at::Tensor& known) {
  if (prompts.empty()) throw DataError("sample_motions_for_prompts: no prompts");
  c10::NoGradGuard no_grad;
  const auto B = static_cast<int64_t>(prompts.size());
  if (known.defined()) {
    const int64_t P = model.persons, D = motion::kFeatures;
    if (known.dim() != 4 || known.size(0) != B || known.size(1) >= options.frames || known.size(2) != P || known.size(3) != D) {
      throw DataError("sample_motions_for_prompts: known frames must be [" + std::to_string(B) + ", K < " + std::to_string(options.frames) + ", " +
                      std::to_string(P) + ", " + std::to_string(D) + "]");
    }
  }
  if (model.baseline) {  // its own method continues the known frames
    if (!known.defined()) return model.baseline->generate(prompts, options.frames, options.seed);
    const at::Tensor rest = model.baseline->continue_motion(known, prompts, options.frames - known.size(1), options.seed);
    return at::cat({known.to(at::kFloat), rest.to(at::kFloat)}, 1).contiguous();
  }
  at::manual_seed(options.seed);
  at::Tensor known_normalised;
  motion::GroundFrame frame;
  if (known.defined()) {
    at::Tensor k = known.to(at::kFloat);
    if (model.canonical_crops) {
      // Trained on crops in the ground frame of their first frame: continue in that of the first
      // known frame, and turn the result back.
      frame = motion::ground_frame_of(k.select(1, 0));
      k = motion::to_ground_frame(k, frame);
    }
    known_normalised = (k - model.mean) / model.std;
  }
  const at::Tensor condition = model.text->encode(prompts).pooled.to(at::kFloat);  // [B, C]
  const diffusion::CosineSchedule schedule;
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    DenoiserInput in;
    in.x_t = x;
    in.timesteps = t;
    in.condition = condition.repeat({x.size(0) / B, 1});  // both guidance halves: rows b and B + b share prompt b
    in.keep_condition = keep;
    return model.denoiser->forward(in).to(at::kFloat);
  };
  diffusion::DdimOptions o;
  o.steps = options.steps;
  o.guidance = options.guidance;
  o.eta = options.eta;
  diffusion::pair_halves(o);
  if (known_normalised.defined()) {
    o.constrain = [&](at::Tensor& x0, int64_t) { x0.narrow(1, 0, known_normalised.size(1)).copy_(known_normalised); };
  }
  at::Generator gen = at::detail::createCPUGenerator(options.seed);
  const at::Tensor x = diffusion::ddim_sample(schedule, call, {B, options.frames, model.persons, model.denoiser->features()}, o, gen);
  at::Tensor world = (x * model.std + model.mean).to(at::kFloat);
  if (frame.yaw.defined()) world = motion::from_ground_frame(world, frame);
  return world.contiguous();
}

double min_right_wrist_distance(const at::Tensor& motion) {
  const at::Tensor joints = motion::forward_kinematics(motion.to(at::kDouble)).positions;  // [T, P, 55, 3]
  constexpr int64_t kRightWrist = 21;
  return (joints.select(1, 0).select(1, kRightWrist) - joints.select(1, 1).select(1, kRightWrist)).norm(2, -1).min().item<double>();
}

nlohmann::json write_samples(const at::Tensor& motions, double fps, const std::string& prompt, const fs::path& out,
                             const SampleWriteOptions& options) {
  nlohmann::json samples = nlohmann::json::array();
  for (int64_t k = 0; k < motions.size(0); ++k) {
    const fs::path dir = out / ("sample-" + std::to_string(k));
    motion::MotionClip clip;
    clip.motion = motions[k].to(at::kFloat).contiguous();
    clip.fps = fps;
    clip.texts = {prompt};
    clip.world_offset = at::zeros({3});
    nlohmann::json entry = {{"folder", dir.filename().string()}};
    if (options.postprocess != nullptr && !options.postprocess->empty()) {
      entry["min_right_wrist_distance_before_postprocess_m"] = min_right_wrist_distance(clip.motion);
      PostprocessResult refined = options.postprocess->apply(clip.motion, fps);
      clip.motion = refined.motion;
      entry["postprocess"] = refined.report;
    }
    fs::create_directories(dir);
    motion::write_motion(dir / "motion.npz", clip);
    motion::ExportOptions e;
    e.formats = {"npz", "bvh", "joints"};
    std::vector<std::string> files = {"motion.npz"};
    for (const fs::path& f : motion::export_clip(clip, e, dir)) files.push_back(f.filename().string());
    if (options.render) {
      render::RenderOptions r;
      r.caption = prompt;
      render::render_clip(clip, dir / "render.mp4", r);
      render::render_clip(clip, dir / "sheet.png", r);
      files.insert(files.end(), {"render.mp4", "sheet.png"});
    }
    entry["files"] = files;
    entry["min_right_wrist_distance_m"] = min_right_wrist_distance(clip.motion);
    entry["min_pelvis_distance_m"] = synth::measure_plausibility(clip.motion, fps).min_pelvis_distance;  // every pair, ground plane
    if (clip.motion.size(0) >= 4) {
      entry["statistics"] = motion::motion_statistics(motion::forward_kinematics(clip.motion.to(at::kDouble)).positions, fps).to_json();
    }
    samples.push_back(std::move(entry));
  }
  return samples;
}

}  // namespace interact2ar
