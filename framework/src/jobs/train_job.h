// The "train" job's parts, shared with the jobs that train as one of their stages (quickstart).
// Internal to the framework library.
#pragma once

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/data/interx.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/job.h"
#include "interact2ar/options.h"
#include "interact2ar/render/line_plot.h"
#include "interact2ar/text/contrastive_pretraining.h"

namespace interact2ar {

// `training.threads` of a training job: torch intra-op threads, 0 meaning the process's
// (configured_threads()), resolved to the concrete number so config.resolved.json says what ran.
// A training's result depends on it: parallel reductions (gradient norms, the backward pass's
// sums) add their partial results in an order set by how many threads share the work, and
// training amplifies a last-bit difference into another model (measured: the quickstart's
// contrastive loss after 300 text steps is 0.9204 on 1 thread, 0.9207 on 2, 0.9154 on 4).
int64_t read_threads(OptionReader& r);

struct TrainSettings {
  int64_t batch_size = 16;
  int64_t steps = 2000;
  // Length in passes over the training sequences instead of steps (0: `steps`). Each epoch is a
  // fresh shuffle, cut into floor(sequences / batch_size) batches without replacement (the few
  // left over sit out that epoch: drop_last), so steps = epochs × that. The shuffle of epoch e
  // comes from a generator of its own, seeded from the experiment's seed and e, so --resume in
  // the middle of an epoch continues its order. With `steps`, every batch is drawn uniformly
  // with replacement. Giving both is an error.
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
  // translation is; 6D values already lie in [-1, 1]). See the README for the measurement.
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
  // the crop (0: anywhere in it). With a margin the moment of contact lies near the middle of
  // every such crop instead of anywhere, so the model does not learn a contact whose timing is
  // spread over the whole window.
  int64_t closest_approach_margin = 0;
  // Slices of the batch computed at once, each on one torch thread. On this 2-core machine two
  // slices train the small model a little faster than one batch on two intra-op threads (2.9
  // against 2.7 steps/s: its kernels are too small to split well). Dropout then draws from the shared generator in
  // whichever order the threads reach it: with dropout > 0 a run is not bit-reproducible.
  int64_t parallel_shards = 1;
  // Torch intra-op threads of everything the job computes outside the shards (statistics, text
  // pretraining, gradient clipping, the optimizer and EMA; with one shard, the whole step); why
  // it is an option: read_threads.
  int64_t threads = 0;
  // Autoregressive training (0: off, whole crops of crop_frames). Each sample is a window of
  // window_frames at a random position of its sequence, with the memory the strategy picks from
  // the ground-truth frames before it (short histories masked); with probability
  // memory_dropout the whole memory is masked, so the same model also generates without memory.
  int64_t window_frames = 0;
  nlohmann::json memory;  // memory plugin (resolved); used when window_frames > 0
  double memory_dropout = 0.1;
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
struct TrainSpec {
  data::InterXOptions data;
  nlohmann::json text_encoder, denoiser;
  diffusion::LossOptions losses;
  TrainSettings settings;
};

// `default_data_root`: used when "data" has no "root" (a job that writes its own dataset).
TrainSpec read_train_spec(OptionReader& experiment, const PluginRegistry& registry, const std::string& default_data_root = "");

// The experiment's "data" section (strict), its resolved value recorded. `default_root`: used when
// it has no "root" (a job that writes its own dataset). Shared by every job that reads a dataset.
data::InterXOptions read_data_section(OptionReader& experiment, const std::string& doc, const std::string& default_root = "");

// Padded crops of `frames` frames of each sequence (first two people) with their valid-frame
// masks: motion [N, frames, 2, 315], valid [N, frames] (a prefix per row). A random start drawn
// from `generator`, or the first frames when it is null.
struct PaddedCrops {
  at::Tensor motion, valid;
};
PaddedCrops padded_crops(const std::vector<const data::MotionSequence*>& sequences, int64_t frames, at::Generator* generator);

// The loss curves of a training, for loss_curve.png: one series per numeric key of the log's
// step lines except the `excluded` ones, the `headline` key (the total) first and the others in
// the lines' key order, so every logged term gets its curve without a list to keep in step
// with the losses. Shared by the training jobs.
class LossCurves {
 public:
  LossCurves(std::string headline, std::set<std::string> excluded);
  // A train_log.jsonl line; lines without "step" (the text pretraining's) are not curves.
  void add(const nlohmann::json& line);
  // The step lines of `log_file` up to `last_step` (a resumed run's curves continue the old
  // ones); nothing when the file does not exist.
  void read(const std::filesystem::path& log_file, int64_t last_step);
  // The log-scale plot (render/line_plot.h), written atomically; nothing before two points.
  void plot(const std::filesystem::path& png, const std::string& title) const;

 private:
  std::set<std::string> excluded_;
  std::vector<render::PlotSeries> series_;
};

// The job that trains `spec` in its run folder (checkpoint.pt, train_log.jsonl, loss_curve.png).
std::unique_ptr<Job> make_train_job(const TrainSpec& spec);

}  // namespace interact2ar
