#include "interact2ar/training/diffusion_step.h"

#include <torch/torch.h>

#include <algorithm>
#include <map>
#include <vector>

#include "interact2ar/autocast.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/errors.h"
#include "interact2ar/training/data_parallel.h"
#include "interact2ar/training/distributed.h"
#include "interact2ar/training/shards.h"

namespace interact2ar::training {

namespace {

DenoiserInput input_of(const DiffusionBatch& part) {
  DenoiserInput in;
  in.x_t = part.x_t;
  in.timesteps = part.timesteps;
  in.keep_condition = part.keep_condition;
  in.frame_valid = part.valid;
  in.memory = part.memory;
  in.memory_offsets = part.memory_offsets;
  in.memory_valid = part.memory_valid;
  return in;
}

torch::Tensor condition_of(const DiffusionBatch& part, const DiffusionStepModel& model) {
  if (!model.frozen_condition) return model.text->encode(part.texts).pooled;
  std::vector<torch::Tensor> rows;
  for (const std::string& text : part.texts) rows.push_back(model.frozen_condition->at(text));
  return torch::stack(rows);
}

// Each term's element count over the slices and, with a group, over the ranks (one all-reduce).
std::map<std::string, torch::Tensor> whole_batch_counts(const std::vector<diffusion::LossTerms>& slices, ProcessGroup* group) {
  std::vector<std::string> names;
  std::vector<torch::Tensor> counts;
  for (const auto& [name, count] : slices.front().counts) {
    torch::Tensor sum = count.clone();
    for (size_t k = 1; k < slices.size(); ++k) sum += slices[k].counts.at(name);
    names.push_back(name);
    counts.push_back(sum);
  }
  const torch::Tensor packed = torch::stack(counts);
  if (group) group->all_reduce_sum({packed});
  std::map<std::string, torch::Tensor> out;
  for (size_t i = 0; i < names.size(); ++i) out.emplace(names[i], packed[static_cast<int64_t>(i)]);
  return out;
}

}  // namespace

diffusion::LossTerms diffusion_forward_backward(const DiffusionBatch& batch, const DiffusionStepModel& model,
                                                const DiffusionStepOptions& options) {
  const int64_t B = batch.x0.size(0);
  const int64_t shards = std::min<int64_t>(options.shards, B);
  if (options.overlap && shards > 1) throw ConfigError("diffusion_forward_backward: overlapped gradient sums need one shard, not " + std::to_string(shards));
  std::vector<diffusion::LossTerms> shard_loss(static_cast<size_t>(shards));
  // Forward passes first, graphs kept: the whole batch's counts are known only when every slice
  // (and rank) has its own.
  run_shards(shards, [&](int64_t k) {
    const ShardRows rows = shard_rows(B, shards, k);
    const DiffusionBatch part = batch_rows(batch, rows.begin, rows.count);
    DenoiserInput in = input_of(part);
    in.condition = condition_of(part, model);
    torch::Tensor predicted;
    {
      // Per thread, like the shard itself. The text encoder stays in fp32 (libtorch 1.13's
      // transformer masks padding with a masked_fill that has no bf16 kernel).
      ScopedBf16Autocast bf16(options.bf16);
      predicted = model.denoiser->forward(in).to(torch::kFloat);
    }
    // Frames handed to the model clean (seam_given_frames) count as predicted exactly: they add no
    // error of their own, and the velocity terms see the step from the last of them to the first new one.
    if (part.given.defined()) predicted = torch::where(part.given.view({part.given.size(0), part.given.size(1), 1, 1}), part.x0, predicted);
    diffusion::LossTerms l = diffusion::diffusion_losses(predicted, part.x0, options.mean, options.std, part.valid, options.losses, part.timesteps);
    if (part.seam_frame.defined()) {
      diffusion::add_seam_velocity_loss(l, predicted, part.x0, part.seam_frame, part.seam_valid, part.valid.select(1, 0), options.mean,
                                        options.std, options.losses, part.timesteps);
    }
    shard_loss[static_cast<size_t>(k)] = std::move(l);
  });
  const std::map<std::string, torch::Tensor> whole = whole_batch_counts(shard_loss, options.group);
  run_shards(shards, [&](int64_t k) {
    diffusion::LossTerms& l = shard_loss[static_cast<size_t>(k)];
    diffusion::rescale_to_whole(l, whole, options.losses);
    if (options.overlap) options.overlap->backward(l.total);
    else l.total.backward();
    l.total = l.total.detach();
    for (auto& [name, value] : l.terms) value = value.detach();
  });
  diffusion::LossTerms loss = shard_loss.front();
  for (size_t k = 1; k < shard_loss.size(); ++k) {
    loss.total = loss.total + shard_loss[k].total;
    for (auto& [name, value] : loss.terms) value = value + shard_loss[k].terms.at(name);
  }
  loss.counts = whole;
  return loss;
}

}  // namespace interact2ar::training
