// How a trained model is sampled: the settings that `generate`, `stream`, `evaluate` and the
// quickstart share, with their one set of defaults. JSON sections read them with
// SamplerSettings::read; the command line with cli/sampling_args.h; both check the same bounds.
#pragma once

#include <cstdint>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar {

struct TrainedModel;
struct AutoregressiveOptions;  // autoregressive.h
struct SamplingOptions;        // generation.h

// What a checkpoint was trained with: window_frames (0: whole crops, no memory) and its memory
// plugin (memory.none for whole crops): the defaults of autoregressive sampling from it.
struct INTERACT2AR_API TrainedWindows {
  int64_t window_frames = 0;
  nlohmann::json memory = "memory.none";
};
INTERACT2AR_API TrainedWindows trained_windows(const TrainedModel& model);

struct INTERACT2AR_API SamplerSettings {
  static constexpr double kGuidance = 2.5;           // classifier-free guidance scale (1: none)
  static constexpr double kEta = 0.0;                // DDIM stochasticity: 0 deterministic, 1 DDPM-like
  static constexpr int64_t kWholeSequenceSteps = 50;  // DDIM steps of a whole sequence
  static constexpr int64_t kWindowSteps = 10;        // DDIM steps of each autoregressive window
  static constexpr int64_t kWindowFrames = 30;       // windows of a model not trained in windows
  static constexpr int64_t kSeamBlendFrames = 8;     // autoregressive.h: blend_seam (0: raw windows)
  static constexpr int64_t kMaxSteps = 1000;

  int64_t steps = 0;              // DDIM steps; 0: kWholeSequenceSteps, or kWindowSteps per window
  double guidance = kGuidance;
  double eta = kEta;
  nlohmann::json memory;          // autoregressive: memory plugin; null: the checkpoint's
  int64_t window = 0;             // autoregressive: frames per window; 0: the checkpoint's, else kWindowFrames
  int64_t seam_blend_frames = kSeamBlendFrames;
  bool seam_anchor = false;       // autoregressive.h: AutoregressiveOptions::seam_anchor
  int64_t seam_inpaint_frames = 0;  // autoregressive.h: AutoregressiveOptions::seam_inpaint_frames

  // Which keys a section accepts: whole-sequence sampling knows steps, guidance and eta only.
  enum class Keys { kWholeSequence, kAll };

  // Reads the keys of `keys` from `r` (strictly, bounds checked, resolved values recorded),
  // starting from `defaults`.
  static SamplerSettings read(OptionReader& r, Keys keys, const SamplerSettings& defaults);

  // The steps, window and memory for a model trained with `trained`.
  int64_t resolved_steps(bool autoregressive) const;
  int64_t resolved_window(const TrainedWindows& trained) const;
  nlohmann::json resolved_memory(const TrainedWindows& trained) const;

  // The samplers' options from these settings: window by window for a model trained with
  // `trained` (autoregressive.h), or whole sequences of `frames` frames (generation.h).
  AutoregressiveOptions window_options(const TrainedWindows& trained, int64_t samples, uint64_t seed) const;
  SamplingOptions whole_options(int64_t frames, int64_t samples, uint64_t seed) const;
};

}  // namespace interact2ar
