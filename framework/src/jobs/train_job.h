// The "train" job's settings and stage, shared with the jobs that train a diffusion model as one
// of their stages (quickstart). Internal to the jobs library.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include <ATen/core/Tensor.h>

#include <nlohmann/json.hpp>

#include "interact2ar/data/interx.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/diffusion/prediction.h"
#include "interact2ar/job.h"
#include "interact2ar/options.h"
#include "interact2ar/text/contrastive_pretraining.h"
#include "interact2ar/training/diffusion_batch.h"

namespace interact2ar {

struct TrainSettings {
  int64_t batch_size = 16;
  int64_t steps = 2000;
  // Length in passes over the training sequences instead of steps (0: `steps`). Each epoch is a
  // fresh shuffle, cut into floor(sequences / batch_size) batches without replacement (the few
  // left over sit out that epoch: drop_last), so steps = epochs × that. Giving both is an error.
  int64_t epochs = 0;
  double learning_rate = 1e-4;
  double weight_decay = 2e-5;
  int64_t warmup_steps = 100;
  double grad_clip = 1.0;
  double ema_decay = 0.999;
  int64_t crop_frames = 60;
  double condition_dropout = 0.1;
  // Learning rate after warm-up: "constant", or "cosine" decay from learning_rate at the end of
  // warm-up to final_lr_fraction × learning_rate at the last step. A short run on a fixed budget
  // ends in a better place when the step size shrinks at the end, rather than stopping mid-stride.
  std::string lr_schedule = "constant";
  double final_lr_fraction = 0.1;
  // "fp32", or "bf16": the denoiser's forward pass under CPU autocast (autocast.h; its matmuls
  // in bf16); the text encoder, the losses (FK included) and the weights stay fp32.
  std::string precision = "fp32";
  int64_t log_every = 10;
  int64_t checkpoint_every = 500;
  // Normalise the 6D rotation parts with the dataset's statistics too (else only the root
  // translation is; 6D values already lie in [-1, 1]).
  bool normalise_rotations = true;
  // Express each crop in the ground frame of P1's first frame, each window in that of P1's last
  // frame before it (motion/ground_frame.h), and fit the normalisation on crops so expressed.
  // Checkpoints without this key in their configuration were trained without it (false).
  bool canonical_crops = true;
  // Probability that a whole-sequence crop is drawn among those holding the frame where the two
  // people come closest (any joint to any joint), rather than among all: in clips with a long
  // lead-in (a walk up to the partner) most uniform crops miss the moment of contact.
  double closest_approach_crops = 0.0;
  // In those crops, at least this many frames between the closest approach and either end of
  // the crop (0: anywhere in it), so the moment of contact lies near the middle of every such crop.
  int64_t closest_approach_margin = 0;
  // Slices of the batch computed at once, each on one torch thread (training/shards.h). Dropout
  // then draws from the shared generator in whichever order the threads reach it: with dropout > 0
  // a run is not bit-reproducible.
  int64_t parallel_shards = 1;
  // Torch intra-op threads of everything the job computes outside the shards (statistics, text
  // pretraining, gradient clipping, the optimizer and EMA; with one shard, the whole step); why
  // it is an option: read_threads (sections.h).
  int64_t threads = 0;
  // Autoregressive training (0: off, whole crops of crop_frames). Each sample is a window of
  // window_frames at a random position of its sequence, with the memory the strategy picks from
  // the ground-truth frames before it (short histories masked); with probability
  // memory_dropout the whole memory is masked, so the same model also generates without memory.
  int64_t window_frames = 0;
  nlohmann::json memory;  // memory plugin (resolved); used when window_frames > 0
  double memory_dropout = 0.1;
  double memory_noise = 0.0;  // noise on the history the memory sees (training/diffusion_batch.h)
  // Windows with history start with this many frames given clean, with probability
  // seam_given_probability (training/diffusion_batch.h); sample such a model with --seam-inpaint.
  int64_t seam_given_frames = 0;
  double seam_given_probability = 0.5;
  int64_t max_timestep = 0;  // diffusion steps drawn below this only (0: all; training/diffusion_batch.h)
  // Contrastive pretraining of the text encoder on the training descriptions before the
  // diffusion training (text/contrastive_pretraining.h; steps 0: none), then frozen unless
  // `freeze` is false. Skipped on --resume: the checkpoint holds the pretrained encoder.
  text::ContrastivePretrainingOptions text_pretraining;

  static TrainSettings read(OptionReader& r);

  // The learning rate of optimizer step `step` (0-based): linear warm-up over warmup_steps, then
  // lr_schedule. A function of the step alone, so a resumed run continues the same curve.
  double learning_rate_at(int64_t step) const;
};

// Everything the train job reads from an experiment: the "data", "model", "losses" and
// "training" sections, each strict, with resolved values recorded in the experiment reader.
// The model is a denoiser (a diffusion model) or a learned baseline (learned_baseline.h), whose
// stages take their steps from training.stages and which has no "losses" section.
struct TrainSpec {
  data::InterXOptions data;
  nlohmann::json text_encoder, denoiser, baseline;  // one of denoiser and baseline is null
  diffusion::Prediction prediction = diffusion::Prediction::kX0;  // model.prediction, for a denoiser
  diffusion::LossOptions losses;
  TrainSettings settings;
  std::map<std::string, int64_t> stage_steps;  // a learned baseline's training.stages
};

// --- Pieces the diffusion training and the learned baselines' training share (train.cc).

// The representation's mean and std [D] the batches are expressed in (the ground-frame crops'
// statistics when canonical_crops).
struct Normalisation {
  at::Tensor mean, std;
};
Normalisation training_normalisation(const TrainSettings& s, const data::InterXDataset& ds, const std::vector<data::MotionSequence>& train);

// The text pretraining stage (s.text_pretraining), logged to log_file; its report for the summary.
nlohmann::json pretrain_text(TextEncoder& encoder, const std::vector<data::MotionSequence>& train,
                             const text::ContrastivePretrainingOptions& options, const RunContext& context, const std::filesystem::path& log_file);

// The descriptions of `train`, sorted, each once.
std::vector<std::string> descriptions_of(const std::vector<data::MotionSequence>& train);

// The pooled vector of every description of `train` (eval mode, no gradients): the condition of a
// frozen encoder, computed once.
std::unordered_map<std::string, at::Tensor> pooled_vectors_of(TextEncoder& encoder, const std::vector<data::MotionSequence>& train);

// The crops (or windows), texts and condition dropout the batches are drawn with.
training::DiffusionBatchOptions training_batch_options(const TrainSettings& s);

// DataError naming the checkpoint when `total` is NaN or infinite.
void throw_if_diverged(double total, int64_t step, const std::filesystem::path& checkpoint);

// The job that trains a learned baseline (train_baseline.cc).
std::unique_ptr<Job> make_baseline_train_job(const TrainSpec& spec);

// `default_data_root`: used when "data" has no "root" (a job that writes its own dataset).
TrainSpec read_train_spec(OptionReader& experiment, const PluginRegistry& registry, const std::string& default_data_root = "");

// The job that trains `spec` in its run folder (checkpoint.pt, train_log.jsonl, loss_curve.png).
std::unique_ptr<Job> make_train_job(const TrainSpec& spec);

}  // namespace interact2ar
