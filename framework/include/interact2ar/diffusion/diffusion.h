// Gaussian diffusion on the motion representation: the cosine noise schedule, noising,
// and DDIM sampling from an x0-predicting denoiser with classifier-free guidance.
//
// The denoiser predicts the clean sample x0 (not the noise): the kinematic losses (FK joint
// positions, velocities, foot contact, distance maps) are taken on that prediction. Sampling
// turns the x0 prediction into the implied noise and takes deterministic DDIM steps
// (eta = 0; eta > 0 adds fresh noise, eta = 1 is DDPM-like) over any number of steps spread
// evenly over the 1000 training steps.
//
// Classifier-free guidance: x0 = x0(uncond) + g * (x0(cond) - x0(uncond)); both are computed in
// one denoiser call on a batch of twice the size whose second half has its condition dropped,
// or, with paired halves, as two calls of the batch's size at once.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace at {
class Generator;
}

namespace interact2ar {
class PairedCalls;
}

namespace interact2ar::diffusion {

// The number of diffusion steps models are trained with (issue 5: a 1000-step schedule).
inline constexpr int64_t kTrainingSteps = 1000;

// Nichol & Dhariwal's cosine schedule: alpha_bar(t) = f(t) / f(0), f(t) = cos^2(((t/T + s) /
// (1 + s)) * pi/2), s = 0.008, betas clipped to 0.999. Steps t = 0 .. T-1; alpha_bar(0) is just
// below 1, alpha_bar(T-1) about 0.
class INTERACT2AR_API CosineSchedule {
 public:
  explicit CosineSchedule(int64_t steps = kTrainingSteps, double offset = 0.008);

  int64_t steps() const { return static_cast<int64_t>(alpha_bar_.size()); }
  double alpha_bar(int64_t t) const;   // t in [0, steps); t = -1 means "clean" (1.0)
  double beta(int64_t t) const;
  const std::vector<double>& alpha_bars() const { return alpha_bar_; }

  // x_t = sqrt(alpha_bar_t) x0 + sqrt(1 - alpha_bar_t) noise, with t [B] (long) per sample.
  at::Tensor add_noise(const at::Tensor& x0, const at::Tensor& t, const at::Tensor& noise) const;
  // The noise implied by an x0 prediction: (x_t - sqrt(ab) x0) / sqrt(1 - ab).
  at::Tensor implied_noise(const at::Tensor& x_t, const at::Tensor& x0, const at::Tensor& t) const;
  // The x0 implied by a velocity prediction v = sqrt(ab) noise - sqrt(1 - ab) x0:
  // sqrt(ab) x_t - sqrt(1 - ab) v (diffusion/prediction.h).
  at::Tensor x0_from_velocity(const at::Tensor& x_t, const at::Tensor& v, const at::Tensor& t) const;

 private:
  at::Tensor per_sample(const at::Tensor& t, const at::Tensor& like, bool sqrt_one_minus) const;
  std::vector<double> alpha_bar_, beta_;
};

// The `count` timesteps DDIM visits, from steps-1 down to 0, evenly spread (count in 1..steps).
INTERACT2AR_API std::vector<int64_t> ddim_timesteps(int64_t steps, int64_t count);

// The denoiser as the sampler sees it: x_t [B, ...], t [B] long, keep_condition [B] bool (false:
// the condition is dropped, the unconditional pass) -> predicted x0 [B, ...].
using Denoiser = std::function<at::Tensor(const at::Tensor& x_t, const at::Tensor& t, const at::Tensor& keep_condition)>;

struct INTERACT2AR_API DdimOptions {
  int64_t steps = 50;      // DDIM steps (10 for autoregressive windows)
  double guidance = 1.0;   // classifier-free guidance scale; 1 = conditional only, one pass
  double eta = 0.0;        // 0 = deterministic DDIM
  // Called on every x0 prediction before it is used (e.g. to impose known frames: inpainting).
  std::function<void(at::Tensor& x0, int64_t step)> constrain;
  // With guidance, the two halves of a step as two calls at once on this (when it is parallel),
  // instead of one call with both: the denoiser must then be safe to call from two threads.
  // pair_halves() sets it as the samplers do.
  std::shared_ptr<PairedCalls> halves;
};

// Gives `options` paired halves that split torch's threads (at::get_num_threads()) between
// them: how generate, stream, evaluate and the benchmarks sample. Call it after any Bf16Calls
// of the same run, so that the worker's casts are undone first.
INTERACT2AR_API void pair_halves(DdimOptions& options);

// Whether ddim_sample makes a guided step's halves as two calls at once.
INTERACT2AR_API bool halves_paired(const DdimOptions& options);

// The batch of each denoiser call ddim_sample makes for B samples: 2B (conditional then
// unconditional halves) with guidance, unless the halves are paired; B otherwise.
INTERACT2AR_API int64_t denoiser_batch(const DdimOptions& options, int64_t B);

// Samples [shape] from pure noise, one denoiser call per step (two with paired halves).
INTERACT2AR_API at::Tensor ddim_sample(const CosineSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                                       const DdimOptions& options, at::Generator& generator);

}  // namespace interact2ar::diffusion
