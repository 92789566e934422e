#include "interact2ar/training/diffusion_batch.h"

#include <torch/torch.h>

#include <algorithm>

#include "interact2ar/data/interx.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/seed.h"

namespace interact2ar::training {

namespace {

// `people` [L, P, D] in the ground frame of its frame `reference` (motion/ground_frame.h).
torch::Tensor in_ground_frame_of(const torch::Tensor& people, int64_t reference) {
  return motion::to_ground_frame(people.unsqueeze(0), motion::ground_frame_of(people.narrow(0, reference, 1))).squeeze(0);
}

// A sequence's people in the ground frame a window starting at `start` is trained in (P1's frame
// before the window; the window's own first frame when it starts the sequence), or as stored
// when `canonical` is off. [L, P, D].
torch::Tensor window_world(const data::MotionSequence& seq, int64_t start, bool canonical) {
  if (!canonical) return seq.motion;
  return in_ground_frame_of(seq.motion, std::max<int64_t>(start - 1, 0));
}

int64_t uniform_index(int64_t n, at::Generator& generator) {
  return torch::randint(0, n, {1}, generator, torch::kLong).item<int64_t>();
}

}  // namespace

at::Tensor noised_input(const DiffusionBatch& batch, const diffusion::CosineSchedule& schedule, const at::Tensor& timesteps) {
  const at::Tensor x_t = schedule.add_noise(batch.x0, timesteps, batch.noise);
  if (!batch.given.defined()) return x_t;
  return torch::where(batch.given.view({batch.given.size(0), batch.given.size(1), 1, 1}), batch.x0, x_t);
}

DiffusionBatch batch_rows(const DiffusionBatch& batch, int64_t begin, int64_t count) {
  const auto rows = [&](const at::Tensor& t) { return t.defined() ? t.narrow(0, begin, count) : t; };
  DiffusionBatch out;
  out.x0 = rows(batch.x0);
  out.valid = rows(batch.valid);
  out.memory = rows(batch.memory);
  out.memory_offsets = rows(batch.memory_offsets);
  out.memory_valid = rows(batch.memory_valid);
  out.seam_frame = rows(batch.seam_frame);
  out.seam_valid = rows(batch.seam_valid);
  out.texts.assign(batch.texts.begin() + begin, batch.texts.begin() + begin + count);
  out.timesteps = rows(batch.timesteps);
  out.noise = rows(batch.noise);
  out.x_t = rows(batch.x_t);
  out.keep_condition = rows(batch.keep_condition);
  out.given = rows(batch.given);
  return out;
}

DiffusionBatchSampler::DiffusionBatchSampler(const std::vector<data::MotionSequence>& train, const DiffusionBatchOptions& options,
                                             at::Tensor mean, at::Tensor std, const diffusion::CosineSchedule& schedule,
                                             const MemoryStrategy* memory)
    : train_(train), options_(options), mean_(std::move(mean)), std_(std::move(std)), schedule_(schedule), memory_(memory) {
  if (train_.empty()) throw DataError("diffusion batches: no training sequences");
  persons_ = train_.front().motion.size(1);
  for (const auto& seq : train_) {
    if (seq.motion.size(1) != persons_) {
      throw DataError("diffusion batches: sequence " + seq.id + " has " + std::to_string(seq.motion.size(1)) + " people, the first has " +
                      std::to_string(persons_));
    }
  }
  if (options_.seam_given_frames < 0 || (options_.seam_given_frames > 0 && options_.seam_given_frames >= options_.window_frames)) {
    throw ConfigError("diffusion batches: seam_given_frames must be in [0, window_frames - 1] with windows, got " +
                      std::to_string(options_.seam_given_frames));
  }
  if (options_.window_frames == 0 && options_.closest_approach_crops > 0) closest_ = closest_approach_frames(train_);
}

DiffusionBatch DiffusionBatchSampler::draw(const at::Tensor& pick, at::Generator& generator) const {
  const int64_t B = pick.size(0), P = persons_, D = motion::kFeatures;
  const int64_t T = options_.window_frames > 0 ? options_.window_frames : options_.crop_frames;
  const int64_t M = options_.window_frames > 0 && memory_ ? memory_->size() : 0;
  DiffusionBatch batch;
  batch.x0 = torch::zeros({B, T, P, D});
  batch.valid = torch::zeros({B, T}, torch::kBool);
  if (M > 0) {
    batch.memory = torch::zeros({B, M, P, D});
    batch.memory_offsets = torch::zeros({B, M}, torch::kLong);
    batch.memory_valid = torch::zeros({B, M}, torch::kBool);
  }
  if (options_.window_frames > 0) {
    batch.seam_frame = torch::zeros({B, P, D});
    batch.seam_valid = torch::zeros({B}, torch::kBool);
    if (options_.seam_given_frames > 0) batch.given = torch::zeros({B, T}, torch::kBool);
  }
  for (int64_t b = 0; b < B; ++b) {
    const int64_t index = pick[b].item<int64_t>();
    if (options_.window_frames > 0) draw_window(batch, b, index, generator);
    else draw_crop(batch, b, index, generator);
    const auto& texts = train_[static_cast<size_t>(index)].texts;
    batch.texts.push_back(texts[static_cast<size_t>(uniform_index(static_cast<int64_t>(texts.size()), generator))]);
  }
  const int64_t steps = options_.max_timestep > 0 ? std::min(options_.max_timestep, schedule_.steps()) : schedule_.steps();
  batch.timesteps = torch::randint(0, steps, {B}, generator, torch::kLong);
  batch.noise = torch::randn({B, T, P, D}, generator);
  batch.x_t = noised_input(batch, schedule_, batch.timesteps);
  batch.keep_condition = torch::rand({B}, generator) >= options_.condition_dropout;
  return batch;
}

void DiffusionBatchSampler::draw_crop(DiffusionBatch& batch, int64_t row, int64_t sequence, at::Generator& generator) const {
  const data::MotionSequence& seq = train_[static_cast<size_t>(sequence)];
  const int64_t T = options_.crop_frames;
  int64_t start = 0;
  torch::Tensor crop;
  if (options_.closest_approach_crops > 0 && torch::rand({1}, generator).item<double>() < options_.closest_approach_crops) {
    const int64_t L = seq.motion.size(0);
    start = data::crop_start_holding(closest_[static_cast<size_t>(sequence)], L, T, options_.closest_approach_margin, generator);
    crop = seq.motion.narrow(0, start, std::min(T, L));
  } else {
    crop = data::random_crop(seq, T, generator, &start);
  }
  if (options_.canonical_crops) crop = in_ground_frame_of(crop, 0);
  const int64_t n = crop.size(0);
  batch.x0[row].narrow(0, 0, n).copy_((crop - mean_) / std_);
  batch.valid[row].narrow(0, 0, n).fill_(true);
}

void DiffusionBatchSampler::draw_window(DiffusionBatch& batch, int64_t row, int64_t sequence, at::Generator& generator) const {
  const data::MotionSequence& seq = train_[static_cast<size_t>(sequence)];
  const int64_t T = options_.window_frames, L = seq.motion.size(0);
  // A uniformly random start (0 included: the first window has no memory).
  const int64_t start = uniform_index(std::max<int64_t>(1, L - T + 1), generator);
  const torch::Tensor full = (window_world(seq, start, options_.canonical_crops) - mean_) / std_;  // [L, P, D]
  const int64_t n = std::min(T, L - start);
  batch.x0[row].narrow(0, 0, n).copy_(full.narrow(0, start, n));
  batch.valid[row].narrow(0, 0, n).fill_(true);
  if (batch.given.defined()) draw_given(batch, row, start, n, generator);
  const bool dropped = torch::rand({1}, generator).item<double>() < options_.memory_dropout;
  if (!batch.memory.defined()) return;
  if (dropped) {
    batch.memory_offsets[row].copy_(torch::tensor(memory_->offsets(), torch::kLong));  // all invalid: no memory
    return;
  }
  torch::Tensor history = full.narrow(0, 0, start);
  if (options_.memory_noise > 0 && start > 0) history = history + options_.memory_noise * torch::randn(history.sizes(), generator);
  const MemorySelection sel = memory_->select(history.unsqueeze(0), torch::full({1}, start, torch::kLong));
  batch.memory[row].copy_(sel.frames[0]);
  batch.memory_offsets[row].copy_(sel.offsets[0]);
  batch.memory_valid[row].copy_(sel.valid[0]);
  if (start >= 1) {
    batch.seam_frame[row].copy_(history[start - 1]);
    batch.seam_valid[row] = true;
  }
}

void DiffusionBatchSampler::draw_given(DiffusionBatch& batch, int64_t row, int64_t start, int64_t frames, at::Generator& generator) const {
  const int64_t k = options_.seam_given_frames;
  // Only a window with history (as at sampling, where the first window has no frames to be
  // handed) and with frames left after the given ones.
  if (torch::rand({1}, generator).item<double>() >= options_.seam_given_probability || start < 1 || frames <= k) return;
  batch.given[row].narrow(0, 0, k).fill_(true);
}

SequencePicker::SequencePicker(int64_t sequences, int64_t batch_size, int64_t steps_per_epoch, uint64_t seed, std::string seed_label)
    : sequences_(sequences), batch_size_(batch_size), steps_per_epoch_(steps_per_epoch), seed_(seed), seed_label_(std::move(seed_label)) {}

at::Tensor SequencePicker::pick(int64_t step, at::Generator& generator) {
  if (steps_per_epoch_ == 0) return torch::randint(0, sequences_, {batch_size_}, generator, torch::kLong);
  const int64_t epoch = step / steps_per_epoch_;
  if (epoch != order_epoch_) {
    at::Generator shuffle = at::detail::createCPUGenerator(derive_seed(seed_, seed_label_ + std::to_string(epoch)));
    order_ = torch::randperm(sequences_, shuffle, torch::kLong);
    order_epoch_ = epoch;
  }
  return order_.narrow(0, (step % steps_per_epoch_) * batch_size_, batch_size_);
}

std::pair<at::Tensor, at::Tensor> ground_frame_statistics(const std::vector<data::MotionSequence>& train, int64_t frames, bool windows) {
  torch::NoGradGuard no_grad;
  torch::Tensor sum = torch::zeros({motion::kFeatures}, torch::kDouble), sum_sq = sum.clone();
  int64_t count = 0;
  const int64_t stride = std::max<int64_t>(1, frames / 4);
  for (const auto& seq : train) {
    const int64_t L = seq.motion.size(0);
    for (int64_t start = 0; start == 0 || start + frames <= L; start += stride) {
      const int64_t n = std::min(frames, L - start);
      const torch::Tensor crop = windows ? window_world(seq, start, true).narrow(0, start, n) : in_ground_frame_of(seq.motion.narrow(0, start, n), 0);
      const torch::Tensor rows = crop.reshape({-1, motion::kFeatures}).to(torch::kDouble);
      sum += rows.sum(0);
      sum_sq += rows.square().sum(0);
      count += rows.size(0);
    }
  }
  const torch::Tensor mean = sum / static_cast<double>(count);
  const torch::Tensor var = (sum_sq / static_cast<double>(count) - mean.square()).clamp_min(0) *
                            (static_cast<double>(count) / std::max<double>(1.0, static_cast<double>(count - 1)));
  return {mean.to(torch::kFloat), var.sqrt().clamp_min(1e-4).to(torch::kFloat)};
}

std::vector<int64_t> closest_approach_frames(const std::vector<data::MotionSequence>& sequences) {
  torch::NoGradGuard no_grad;
  std::vector<int64_t> out;
  out.reserve(sequences.size());
  for (const auto& seq : sequences) {
    const torch::Tensor p = motion::forward_kinematics(seq.motion.narrow(1, 0, 2)).positions;  // [T, 2, 55, 3]
    const torch::Tensor d = torch::cdist(p.select(1, 0), p.select(1, 1));                      // [T, 55, 55]
    out.push_back(d.flatten(1).amin(1).argmin().item<int64_t>());
  }
  return out;
}

}  // namespace interact2ar::training
