// Sampling interactions from a trained model, and writing them out as the toolkit does
// everywhere (`interact2ar generate`, the quickstart job, later evaluation and streaming).
//
// sample_motions() runs guided DDIM on whole sequences; write_samples() writes, per sample, a
// folder with motion.npz (the toolkit's own file), the Inter-X/AMASS npz, BVH and joints exports,
// optionally an mp4 render and a png contact sheet, runs the postprocess chain first when one is
// given, and returns the per-sample summary (files, closest right-wrist distance, postprocess
// report, the closest pelvis-to-pelvis distance of synth/plausibility.h: a model that merges
// two people into one spot "touches hands" trivially, so contact checks read both; and the
// motion statistics of motion/statistics.h: a frozen pose that holds hands out passes a distance
// check, not a speed one).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/checkpoint.h"
#include "interact2ar/export.h"
#include "interact2ar/sampling.h"

namespace interact2ar {

class PostprocessChain;

struct INTERACT2AR_API SamplingOptions {
  int64_t frames = 120;   // at the model's frame rate
  int64_t samples = 1;
  uint64_t seed = 0;
  double guidance = SamplerSettings::kGuidance;         // classifier-free guidance scale; 1 = none
  int64_t steps = SamplerSettings::kWholeSequenceSteps;  // DDIM steps
  double eta = SamplerSettings::kEta;                   // DDIM stochasticity: 0 deterministic, 1 DDPM-like
};

// [samples, frames, P, D] float32 motions in world units (de-normalised) for `prompt`; P is the
// model's people (TrainedModel::persons), D the representation's width.
INTERACT2AR_API at::Tensor sample_motions(TrainedModel& model, const std::string& prompt, const SamplingOptions& options);

// One motion per prompt, [B, frames, P, D] world units, every prompt in one batched DDIM run
// (options.samples is ignored). `known`, when defined, is [B, K, P, D] world-unit frames
// (K < frames) imposed as the first K frames of every x0 prediction: inpainting, the way a model
// without memory continues a motion (evaluation's multi-action sequences).
INTERACT2AR_API at::Tensor sample_motions_for_prompts(TrainedModel& model, const std::vector<std::string>& prompts,
                                                      const SamplingOptions& options, const at::Tensor& known = at::Tensor());

struct INTERACT2AR_API SampleWriteOptions {
  bool render = true;                         // render.mp4 and sheet.png per sample
  const PostprocessChain* postprocess = nullptr;  // applied before anything is written
};

// Writes sample-<k>/ folders under `out` and returns a JSON array with one object per sample.
INTERACT2AR_API nlohmann::json write_samples(const at::Tensor& motions, double fps, const std::string& prompt,
                                             const std::filesystem::path& out, const SampleWriteOptions& options);

// The smallest distance between the two first people's right wrists over a [T, P, 315] motion,
// metres (a handshake's check).
INTERACT2AR_API double min_right_wrist_distance(const at::Tensor& motion);


}  // namespace interact2ar
