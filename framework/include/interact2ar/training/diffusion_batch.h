// The batches a diffusion model trains on: crops (or windows with their memory) of training
// sequences, a description each, a diffusion step, noise and the condition dropout, every draw
// from one generator in a fixed order, so a seed and a step give the same batch on resume.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar {
class MemoryStrategy;
namespace data {
struct MotionSequence;
}
namespace diffusion {
class CosineSchedule;
}
}  // namespace interact2ar

namespace interact2ar::training {

struct INTERACT2AR_API DiffusionBatchOptions {
  int64_t batch_size = 16;
  int64_t crop_frames = 60;        // whole crops
  int64_t window_frames = 0;       // > 0: windows of this length with memory instead of crops
  bool canonical_crops = true;     // each crop / window in its ground frame (motion/ground_frame.h)
  double closest_approach_crops = 0.0;  // probability that a crop holds the people's closest approach
  int64_t closest_approach_margin = 0;  // ... at least this far from the crop's ends
  double memory_dropout = 0.1;     // windows: probability that the whole memory is masked
  // windows: Gaussian noise (std, in normalised units) on the frames before the window that the
  // memory and the seam term see, so that training memory is imperfect like generated memory
  double memory_noise = 0.0;
  // windows: a window with history starts, with probability seam_given_probability, with its first
  // seam_given_frames frames given: clean in x_t, and counted as exact in the loss, so the model
  // learns to continue frames it is handed (seam inpainting at sampling, autoregressive.h). 0: off.
  int64_t seam_given_frames = 0;
  double seam_given_probability = 0.5;
  double condition_dropout = 0.1;  // probability that the text is dropped (classifier-free guidance)
  // Steps are drawn uniformly below this (0: all of the schedule's). A diagnostic: a denoiser
  // trained only on nearly clean inputs shows whether it can learn to reproduce its input at all.
  int64_t max_timestep = 0;
};

// B rows of T frames of the sequences' P people, D features; M memory frames.
struct INTERACT2AR_API DiffusionBatch {
  at::Tensor x0;                // [B, T, P, D] normalised clean motion
  at::Tensor valid;             // [B, T] bool, a prefix per row (short sequences are padded)
  at::Tensor memory;            // [B, M, P, D] normalised; undefined without a memory strategy
  at::Tensor memory_offsets;    // [B, M] int64 (< 0)
  at::Tensor memory_valid;      // [B, M] bool
  at::Tensor seam_frame;        // [B, P, D]: the ground-truth frame before each window (windows only)
  at::Tensor seam_valid;        // [B] bool
  std::vector<std::string> texts;  // one description per row
  at::Tensor timesteps;         // [B] int64
  at::Tensor noise, x_t;        // [B, T, P, D]
  at::Tensor keep_condition;    // [B] bool
  at::Tensor given;             // [B, T] bool: frames given clean in x_t (seam_given_frames); undefined when off
};

// `batch`'s clean motion noised to `timesteps` [B] by `schedule` with its own noise, the given
// frames (seam_given_frames) left clean: the x_t it trains on, at any step.
INTERACT2AR_API at::Tensor noised_input(const DiffusionBatch& batch, const diffusion::CosineSchedule& schedule, const at::Tensor& timesteps);

// Rows [begin, begin + count) of `batch` (views of its tensors): a slice a thread or a rank computes.
INTERACT2AR_API DiffusionBatch batch_rows(const DiffusionBatch& batch, int64_t begin, int64_t count);

class INTERACT2AR_API DiffusionBatchSampler {
 public:
  // `train`, `schedule` (t is drawn uniformly from its steps, x_t noised by it) and `memory` (may
  // be null: no memory) must outlive the sampler; mean and std [D] are the normalisation the
  // batch is expressed in. Every sequence must have the same number of people.
  DiffusionBatchSampler(const std::vector<data::MotionSequence>& train, const DiffusionBatchOptions& options, at::Tensor mean,
                        at::Tensor std, const diffusion::CosineSchedule& schedule, const MemoryStrategy* memory);

  // The batch of the sequences `pick` [B] (indices into `train`).
  DiffusionBatch draw(const at::Tensor& pick, at::Generator& generator) const;

  int64_t persons() const { return persons_; }

 private:
  void draw_crop(DiffusionBatch& batch, int64_t row, int64_t sequence, at::Generator& generator) const;
  void draw_window(DiffusionBatch& batch, int64_t row, int64_t sequence, at::Generator& generator) const;
  // Marks row's first seam_given_frames frames given (one draw, made whatever the outcome).
  void draw_given(DiffusionBatch& batch, int64_t row, int64_t start, int64_t frames, at::Generator& generator) const;

  const std::vector<data::MotionSequence>& train_;
  DiffusionBatchOptions options_;
  at::Tensor mean_, std_;
  const diffusion::CosineSchedule& schedule_;
  const MemoryStrategy* memory_;
  int64_t persons_;
  std::vector<int64_t> closest_;  // per sequence, the frame of the closest approach (when used)
};

// Which sequences each step trains on: `steps` mode draws B uniformly with replacement from the
// step's generator; `epochs` mode (steps_per_epoch > 0) cuts a fresh shuffle per epoch into
// floor(N / B) batches (drop_last), the shuffle of epoch e seeded from `seed` and e alone, so a
// resumed run continues the order.
class INTERACT2AR_API SequencePicker {
 public:
  // `seed_label`: the epoch's shuffle is seeded by derive_seed(seed, seed_label + "<epoch>").
  SequencePicker(int64_t sequences, int64_t batch_size, int64_t steps_per_epoch, uint64_t seed, std::string seed_label);
  at::Tensor pick(int64_t step, at::Generator& generator);

 private:
  int64_t sequences_, batch_size_, steps_per_epoch_;
  uint64_t seed_;
  std::string seed_label_;
  at::Tensor order_;
  int64_t order_epoch_ = -1;
};

// Mean and std [D] of the representation as training sees it with ground-frame crops: crops of
// `frames` frames (windows, when `windows`) every frames / 4 frames of every sequence, each in
// its ground frame (the dataset's own statistics are over the stored frame, where positions and
// headings spread over the whole room).
INTERACT2AR_API std::pair<at::Tensor, at::Tensor> ground_frame_statistics(const std::vector<data::MotionSequence>& train, int64_t frames,
                                                                          bool windows);

// Per sequence, the frame where its first two people come closest: the smallest distance between
// any joint of one and any joint of the other.
INTERACT2AR_API std::vector<int64_t> closest_approach_frames(const std::vector<data::MotionSequence>& sequences);

}  // namespace interact2ar::training
