// Processes that work as one: torch's c10d with ProcessGroupGloo and its TCPStore rendezvous.
//
// A process learns its place from the torchrun environment (what `interact2ar launch`, torchrun
// and a Slurm wrapper set): RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT. Rank 0 hosts
// the store; every rank connects to it, and the group is ready once all WORLD_SIZE have. Every
// wait, the rendezvous included, ends after INTERACT2AR_DIST_TIMEOUT_S seconds (default
// kDefaultTimeoutSeconds) with an error that says who was waited for, so a rank that never comes
// or dies leaves the others with a clear error, not a hang. The c10d headers stay in
// distributed.cc: including this header costs nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::training {

inline constexpr double kDefaultTimeoutSeconds = 300.0;
inline constexpr int64_t kDefaultMasterPort = 29500;  // torchrun's

struct INTERACT2AR_API WorldSpec {
  int64_t rank = 0, size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int64_t master_port = kDefaultMasterPort;
  double timeout_seconds = kDefaultTimeoutSeconds;
  // Sum the gradients during the backward pass (INTERACT2AR_DIST_OVERLAP=1, the default, as DDP
  // does) or after it (0): overlap needs a core the backward pass leaves free.
  bool overlap_gradients = true;
};

// The torchrun variables (absent: one process); UsageError naming the variable and its value
// when one is not a number in range (RANK < WORLD_SIZE, a port 1..65535, ...).
INTERACT2AR_API WorldSpec world_from_environment();

// An all-reduce under way (ProcessGroup::start_all_reduce_sum).
class INTERACT2AR_API PendingSum {
 public:
  ~PendingSum();
  PendingSum(PendingSum&&) noexcept;
  // Returns when the sum is in the tensor; IoError as all_reduce_sum.
  void wait();

 private:
  friend class ProcessGroup;
  struct State;
  explicit PendingSum(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// One process's membership of the group.
class INTERACT2AR_API ProcessGroup {
 public:
  // Rendezvous with the other ranks. IoError naming the store's address when it cannot be
  // reached or not every rank arrives within the timeout; every later call likewise when a rank
  // is gone or late.
  explicit ProcessGroup(const WorldSpec& world);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  const WorldSpec& world() const;

  // Element-wise sum over the ranks, in place. Tensors are packed into flat buckets of at most
  // `bucket_bytes` (one all-reduce each) and unpacked again; every rank passes the same shapes.
  void all_reduce_sum(const std::vector<at::Tensor>& tensors, int64_t bucket_bytes = 16 << 20);
  // The sum over the ranks of one contiguous tensor, in place, started now and finished by
  // wait(): every rank must start the same sums in the same order.
  PendingSum start_all_reduce_sum(const at::Tensor& flat);
  // Rank 0's values into every rank's tensors, in place.
  void broadcast_from_rank0(const std::vector<at::Tensor>& tensors);
  // Rank 0's `bytes` on every rank (the others' argument is ignored): a file only rank 0 can read.
  std::string broadcast_bytes_from_rank0(const std::string& bytes);
  // The sum over the ranks of one number each.
  double sum(double value);
  // Throws DataError naming `what` and the ranks that differ unless every rank's tensors hold
  // the same values (compared by a checksum of their bytes).
  void check_identical(const std::vector<at::Tensor>& tensors, const std::string& what);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace interact2ar::training
