// The forward and backward pass of one diffusion training step, on slices of the batch at once.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>

#include <ATen/core/Tensor.h>

#include "interact2ar/diffusion/losses.h"
#include "interact2ar/export.h"
#include "interact2ar/training/diffusion_batch.h"

namespace interact2ar {
class Denoiser;
class TextEncoder;
}  // namespace interact2ar

namespace interact2ar::training {

class OverlappedGradientSum;
class ProcessGroup;

struct INTERACT2AR_API DiffusionStepModel {
  TextEncoder* text = nullptr;
  Denoiser* denoiser = nullptr;
  // A frozen text encoder's pooled vector of every training text, computed once; null: the
  // encoder encodes each batch's texts (and learns).
  const std::unordered_map<std::string, at::Tensor>* frozen_condition = nullptr;
};

struct INTERACT2AR_API DiffusionStepOptions {
  int64_t shards = 1;   // slices of the batch computed at once, one torch thread each (training/shards.h)
  bool bf16 = false;    // the denoiser's forward under CPU autocast (autocast.h); the rest in fp32
  diffusion::LossOptions losses;
  at::Tensor mean, std;  // [D]: the batch's normalisation, for the kinematic terms
  // Data-parallel processes: `batch` is this rank's rows of a global batch whose other rows the
  // other ranks compute (null: `batch` is the whole batch).
  ProcessGroup* group = nullptr;
  // With a group and one shard: the backward pass sums the gradients over the ranks as it runs
  // (data_parallel.h); the caller then sums only the loss terms. Null: the caller sums gradients.
  OverlappedGradientSum* overlap = nullptr;
};

// Predicts x0 for `batch`, scores it (diffusion/losses.h; the seam term too for windows) and
// accumulates the gradients into the modules' parameters. Every slice's (and with a group every
// rank's) terms are re-weighed by the element counts of the whole batch (rescale_to_whole), so
// the gradients summed over slices and ranks are those of the whole batch's loss, whatever the
// padding and masks. The caller zeroes the gradients first and, with a group, sums gradients and
// returned terms over the ranks. Returns this batch's share of the loss terms, detached.
INTERACT2AR_API diffusion::LossTerms diffusion_forward_backward(const DiffusionBatch& batch, const DiffusionStepModel& model,
                                                                const DiffusionStepOptions& options);

}  // namespace interact2ar::training
