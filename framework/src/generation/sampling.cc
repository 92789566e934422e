#include "interact2ar/sampling.h"

#include "interact2ar/autoregressive.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/generation.h"

namespace interact2ar {

TrainedWindows trained_windows(const TrainedModel& model) {
  const nlohmann::json training = model.config.value("training", nlohmann::json::object());
  TrainedWindows t;
  t.window_frames = training.value("window_frames", int64_t{0});
  if (t.window_frames > 0) t.memory = training.value("memory", nlohmann::json("memory.none"));
  return t;
}

SamplerSettings SamplerSettings::read(OptionReader& r, Keys keys, const SamplerSettings& defaults) {
  SamplerSettings s = defaults;
  const bool windows = keys == Keys::kAll;
  s.steps = r.get<int64_t>("steps", s.steps,
                           windows ? "DDIM steps (0: " + std::to_string(kWindowSteps) + " per window, " + std::to_string(kWholeSequenceSteps) +
                                         " for whole sequences)"
                                   : std::string("DDIM steps"),
                           windows ? Bounds::in_range(0, kMaxSteps) : Bounds::in_range(1, kMaxSteps));
  s.guidance = r.get<double>("guidance", s.guidance, "classifier-free guidance scale (1: none)", Bounds::at_least(0));
  s.eta = r.get<double>("eta", s.eta, "DDIM stochasticity (0: deterministic, 1: DDPM-like)", Bounds::in_range(0, 1));
  if (!windows) return s;
  s.memory = r.raw("memory", s.memory, "memory plugin for autoregressive sampling (null: the one it was trained with)");
  s.window = r.get<int64_t>("window", s.window, "frames per window (0: as trained, else " + std::to_string(kWindowFrames) + ")",
                            Bounds::at_least(0));
  s.seam_blend_frames = r.get<int64_t>("seam_blend_frames", s.seam_blend_frames,
                                       "autoregressive: frames over which each window's jump from the history fades (0: raw windows, as the model makes them)",
                                       Bounds::at_least(0));
  s.seam_anchor = r.get<bool>("seam_anchor", s.seam_anchor,
                              "autoregressive: shift each window's predicted root translation, at every DDIM step, so that it starts where the history was going");
  s.seam_inpaint_frames = r.get<int64_t>("seam_inpaint_frames", s.seam_inpaint_frames,
                                         "autoregressive: frames each window starts early, fixed to the last frames made (0: off; below the window)",
                                         Bounds::at_least(0));
  return s;
}

int64_t SamplerSettings::resolved_steps(bool autoregressive) const {
  if (steps > 0) return steps;
  return autoregressive ? kWindowSteps : kWholeSequenceSteps;
}

int64_t SamplerSettings::resolved_window(const TrainedWindows& trained) const {
  if (window > 0) return window;
  return trained.window_frames > 0 ? trained.window_frames : kWindowFrames;
}

nlohmann::json SamplerSettings::resolved_memory(const TrainedWindows& trained) const { return memory.is_null() ? trained.memory : memory; }

AutoregressiveOptions SamplerSettings::window_options(const TrainedWindows& trained, int64_t samples, uint64_t seed) const {
  AutoregressiveOptions o;
  o.window_frames = resolved_window(trained);
  o.steps = resolved_steps(true);
  o.guidance = guidance;
  o.eta = eta;
  o.seam_blend_frames = seam_blend_frames;
  o.seam_anchor = seam_anchor;
  o.seam_inpaint_frames = seam_inpaint_frames;
  o.samples = samples;
  o.seed = seed;
  return o;
}

SamplingOptions SamplerSettings::whole_options(int64_t frames, int64_t samples, uint64_t seed) const {
  SamplingOptions o;
  o.frames = frames;
  o.samples = samples;
  o.seed = seed;
  o.guidance = guidance;
  o.steps = resolved_steps(false);
  o.eta = eta;
  return o;
}

}  // namespace interact2ar
