#include "interact2ar/training/diffusion_step.h"

#include <torch/torch.h>

#include <algorithm>
#include <vector>

#include "interact2ar/autocast.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/training/shards.h"

namespace interact2ar::training {

namespace {

DenoiserInput slice_input(const DiffusionBatch& batch, int64_t b0, int64_t n) {
  DenoiserInput in;
  in.x_t = batch.x_t.narrow(0, b0, n);
  in.timesteps = batch.timesteps.narrow(0, b0, n);
  in.keep_condition = batch.keep_condition.narrow(0, b0, n);
  in.frame_valid = batch.valid.narrow(0, b0, n);
  if (batch.memory.defined()) {
    in.memory = batch.memory.narrow(0, b0, n);
    in.memory_offsets = batch.memory_offsets.narrow(0, b0, n);
    in.memory_valid = batch.memory_valid.narrow(0, b0, n);
  }
  return in;
}

torch::Tensor condition_of(const DiffusionBatch& batch, const DiffusionStepModel& model, int64_t b0, int64_t n) {
  const auto first = batch.texts.begin() + b0;
  if (!model.frozen_condition) return model.text->encode(std::vector<std::string>(first, first + n)).pooled;
  std::vector<torch::Tensor> rows;
  for (auto it = first; it != first + n; ++it) rows.push_back(model.frozen_condition->at(*it));
  return torch::stack(rows);
}

}  // namespace

diffusion::LossTerms diffusion_forward_backward(const DiffusionBatch& batch, const DiffusionStepModel& model,
                                                const DiffusionStepOptions& options) {
  const int64_t B = batch.x0.size(0);
  const int64_t shards = std::min<int64_t>(options.shards, B);
  std::vector<diffusion::LossTerms> shard_loss(static_cast<size_t>(shards));
  run_shards(shards, [&](int64_t k) {
    const ShardRows rows = shard_rows(B, shards, k);
    const int64_t b0 = rows.begin, n = rows.count;
    DenoiserInput in = slice_input(batch, b0, n);
    in.condition = condition_of(batch, model, b0, n);
    torch::Tensor predicted;
    {
      // Per thread, like the shard itself. The text encoder stays in fp32 (libtorch 1.13's
      // transformer masks padding with a masked_fill that has no bf16 kernel).
      ScopedBf16Autocast bf16(options.bf16);
      predicted = model.denoiser->forward(in).to(torch::kFloat);
    }
    const torch::Tensor x0 = batch.x0.narrow(0, b0, n);
    diffusion::LossTerms l = diffusion::diffusion_losses(predicted, x0, options.mean, options.std, in.frame_valid, options.losses, in.timesteps);
    if (batch.seam_frame.defined()) {
      diffusion::add_seam_velocity_loss(l, predicted, x0, batch.seam_frame.narrow(0, b0, n), batch.seam_valid.narrow(0, b0, n),
                                        in.frame_valid.select(1, 0), options.mean, options.std, options.losses, in.timesteps);
    }
    const double share = static_cast<double>(n) / static_cast<double>(B);
    (l.total * share).backward();
    l.total = l.total.detach() * share;
    for (auto& [name, value] : l.terms) value = value.detach() * share;
    shard_loss[static_cast<size_t>(k)] = std::move(l);
  });
  diffusion::LossTerms loss = shard_loss.front();
  for (size_t k = 1; k < shard_loss.size(); ++k) {
    loss.total = loss.total + shard_loss[k].total;
    for (auto& [name, value] : loss.terms) value = value + shard_loss[k].terms.at(name);
  }
  return loss;
}

}  // namespace interact2ar::training
