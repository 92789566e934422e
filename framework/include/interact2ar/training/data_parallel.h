// What a training job does differently as one rank of several (training/distributed.h): every
// function here is a no-op, or the plain single-process answer, when the group is null.
//
// The recipe, as torch's DistributedDataParallel users know it: every rank draws the same global
// batch from the shared seed and computes its own rows of it (rows_of_rank); the gradients and
// the loss terms are summed over the ranks after the backward pass (sum_over_ranks), so every
// rank takes the same optimizer step; parameters start as rank 0's (broadcast) and are checked
// identical at every checkpoint; rank 0 alone writes. Because the global batch does not depend
// on the world size, a run resumes at any world size.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"
#include "interact2ar/training/shards.h"

namespace interact2ar::training {

class ProcessGroup;

// Rows of a global batch of `batch` rows that this rank computes (all of them alone).
// ConfigError when the batch has fewer rows than there are ranks.
INTERACT2AR_API ShardRows rows_of_rank(const ProcessGroup* group, int64_t batch);

// Rank 0's values of `tensors` on every rank.
INTERACT2AR_API void start_from_rank0(ProcessGroup* group, const std::vector<at::Tensor>& tensors);

// Sums over the ranks, in one bucketed all-reduce: the gradients of `params` that require one
// (a rank whose rows did not reach a parameter adds zeros), `values` (this rank's shares of the
// loss terms) and `flag`, which comes back true on every rank when it is true on any (an
// interrupt that one rank saw stops all at the same step).
INTERACT2AR_API bool sum_over_ranks(ProcessGroup* group, const std::vector<at::Tensor>& params, std::vector<double>& values, bool flag);

// The rows of every rank, where this rank computed `own` (rows `rows` of a batch of `batch`):
// `own` itself in its place, gradient and all, and the other ranks' rows as constants. A loss
// over the whole batch (a contrastive one) computed from this on every rank has, summed over
// the ranks, the gradient of that loss computed in one process.
INTERACT2AR_API at::Tensor all_rows(ProcessGroup* group, const at::Tensor& own, ShardRows rows, int64_t batch);

// Gradients summed over the ranks while the backward pass runs, as DDP's reducer does: a hook on
// each parameter copies its gradient into a flat bucket (16 MiB, parameters in reverse order,
// roughly the order backward reaches them), and a bucket whose gradients are all in starts its
// all-reduce at once, in bucket order so every rank starts the same sums in the same order.
// For a rank whose step is one backward pass (one shard); several passes sum after them.
class INTERACT2AR_API OverlappedGradientSum {
 public:
  OverlappedGradientSum(ProcessGroup& group, const std::vector<at::Tensor>& params, int64_t bucket_bytes = 16 << 20);
  ~OverlappedGradientSum();
  OverlappedGradientSum(const OverlappedGradientSum&) = delete;
  OverlappedGradientSum& operator=(const OverlappedGradientSum&) = delete;

  // loss.backward(); returns with every parameter's gradient the sum over the ranks (a
  // parameter the loss did not reach adds zeros).
  void backward(const at::Tensor& loss);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// DataError naming `what` unless every rank holds the same values of `tensors`.
INTERACT2AR_API void check_identical(ProcessGroup* group, const std::vector<at::Tensor>& tensors, const std::string& what);

// The checkpoint a resumed run loads: `file` itself on rank 0; on the other ranks, which need not
// see rank 0's folder, a temporary copy of the bytes rank 0 read, removed with this object.
// IoError naming `file` on every rank when rank 0 has no such file.
class INTERACT2AR_API ResumeCheckpoint {
 public:
  ResumeCheckpoint(ProcessGroup* group, const std::filesystem::path& file);
  ~ResumeCheckpoint();
  ResumeCheckpoint(const ResumeCheckpoint&) = delete;
  ResumeCheckpoint& operator=(const ResumeCheckpoint&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  bool temporary_ = false;
};

}  // namespace interact2ar::training
