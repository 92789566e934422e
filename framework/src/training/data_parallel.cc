#include "interact2ar/training/data_parallel.h"

#include <ATen/ATen.h>
#include <unistd.h>

#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/training/distributed.h"

namespace interact2ar::training {

namespace fs = std::filesystem;

ShardRows rows_of_rank(const ProcessGroup* group, int64_t batch) {
  if (!group) return {0, batch};
  const WorldSpec& w = group->world();
  if (batch < w.size) {
    throw ConfigError("training.batch_size (" + std::to_string(batch) + ") must be at least the number of ranks (WORLD_SIZE=" +
                          std::to_string(w.size) + "): every rank computes rows of each batch",
                      "/training/batch_size");
  }
  return shard_rows(batch, w.size, w.rank);
}

void start_from_rank0(ProcessGroup* group, const std::vector<at::Tensor>& tensors) {
  if (!group) return;
  at::NoGradGuard no_grad;
  group->broadcast_from_rank0(tensors);
}

bool sum_over_ranks(ProcessGroup* group, const std::vector<at::Tensor>& params, std::vector<double>& values, bool flag) {
  if (!group) return flag;
  std::vector<at::Tensor> tensors;
  for (const at::Tensor& p : params) {
    if (!p.requires_grad()) continue;
    if (!p.grad().defined()) p.mutable_grad() = at::zeros_like(p);
    tensors.push_back(p.grad());
  }
  const at::Tensor numbers = at::zeros({static_cast<int64_t>(values.size()) + 1}, at::kDouble);
  for (size_t i = 0; i < values.size(); ++i) numbers[static_cast<int64_t>(i)] = values[i];
  numbers[static_cast<int64_t>(values.size())] = flag ? 1.0 : 0.0;
  tensors.push_back(numbers);
  group->all_reduce_sum(tensors);
  for (size_t i = 0; i < values.size(); ++i) values[i] = numbers[static_cast<int64_t>(i)].item<double>();
  return numbers[static_cast<int64_t>(values.size())].item<double>() > 0;
}

at::Tensor all_rows(ProcessGroup* group, const at::Tensor& own, ShardRows rows, int64_t batch) {
  if (!group) return own;
  std::vector<int64_t> shape = own.sizes().vec();
  shape[0] = batch;
  // Each rank fills its own rows of zeros: the sum is the gather (x + 0 is exact).
  const at::Tensor gathered = at::zeros(shape, own.options().requires_grad(false));
  gathered.narrow(0, rows.begin, rows.count).copy_(own.detach());
  group->all_reduce_sum({gathered});
  return at::cat({gathered.narrow(0, 0, rows.begin), own, gathered.narrow(0, rows.begin + rows.count, batch - rows.begin - rows.count)});
}

struct OverlappedGradientSum::State {
  ProcessGroup* group = nullptr;
  std::vector<at::Tensor> params;        // those that require a gradient, in reverse order
  std::vector<int64_t> bucket_of, offset_of;
  std::vector<at::Tensor> buckets;       // flat float buffers
  std::vector<int64_t> missing;          // per bucket: gradients not in yet
  std::vector<char> arrived;             // per parameter: its gradient is in its bucket
  std::vector<std::optional<PendingSum>> sums;
  size_t next = 0;                       // the next bucket to start, in order
  std::mutex mutex;

  // Starts every bucket from `next` on that is complete (all of them when `all`).
  void start_ready(bool all) {
    while (next < buckets.size() && (all || missing[next] == 0)) {
      sums[next].emplace(group->start_all_reduce_sum(buckets[next]));
      ++next;
    }
  }
};

OverlappedGradientSum::OverlappedGradientSum(ProcessGroup& group, const std::vector<at::Tensor>& params, int64_t bucket_bytes)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.group = &group;
  for (auto it = params.rbegin(); it != params.rend(); ++it)
    if (it->requires_grad()) s.params.push_back(*it);
  int64_t used = 0;
  std::vector<int64_t> sizes;
  for (const at::Tensor& p : s.params) {
    const int64_t bytes = p.numel() * static_cast<int64_t>(sizeof(float));
    if (sizes.empty() || (used > 0 && used + bytes > bucket_bytes)) {
      sizes.push_back(0);
      used = 0;
    }
    s.bucket_of.push_back(static_cast<int64_t>(sizes.size()) - 1);
    s.offset_of.push_back(sizes.back());
    sizes.back() += p.numel();
    used += bytes;
  }
  for (const int64_t n : sizes) s.buckets.push_back(at::zeros({n}, at::kFloat));
  s.sums.resize(s.buckets.size());
}

OverlappedGradientSum::~OverlappedGradientSum() = default;

void OverlappedGradientSum::backward(const at::Tensor& loss) {
  State& s = *state_;
  s.next = 0;
  s.missing.assign(s.buckets.size(), 0);
  for (const int64_t b : s.bucket_of) ++s.missing[static_cast<size_t>(b)];
  s.arrived.assign(s.params.size(), 0);
  std::vector<unsigned> hooks;
  for (size_t i = 0; i < s.params.size(); ++i) {
    hooks.push_back(s.params[i].register_hook([&s, i](const at::Tensor& grad) {
      const int64_t b = s.bucket_of[i];
      s.buckets[static_cast<size_t>(b)].narrow(0, s.offset_of[i], grad.numel()).copy_(grad.detach().reshape({-1}));
      const std::lock_guard<std::mutex> lock(s.mutex);
      s.arrived[i] = 1;
      --s.missing[static_cast<size_t>(b)];
      s.start_ready(false);
    }));
  }
  try {
    loss.backward();
  } catch (...) {
    for (size_t i = 0; i < s.params.size(); ++i) s.params[i].remove_hook(hooks[i]);
    throw;
  }
  for (size_t i = 0; i < s.params.size(); ++i) s.params[i].remove_hook(hooks[i]);
  // A parameter the loss did not reach adds zeros; its bucket has not started (it is incomplete).
  for (size_t i = 0; i < s.params.size(); ++i) {
    if (!s.arrived[i]) s.buckets[static_cast<size_t>(s.bucket_of[i])].narrow(0, s.offset_of[i], s.params[i].numel()).zero_();
  }
  s.start_ready(true);
  for (auto& sum : s.sums) {
    sum->wait();
    sum.reset();
  }
  at::NoGradGuard no_grad;
  for (size_t i = 0; i < s.params.size(); ++i) {
    at::Tensor& p = s.params[i];
    const at::Tensor summed = s.buckets[static_cast<size_t>(s.bucket_of[i])].narrow(0, s.offset_of[i], p.numel()).view_as(p);
    if (p.grad().defined()) p.mutable_grad().copy_(summed);
    else p.mutable_grad() = summed.clone();
  }
}

void check_identical(ProcessGroup* group, const std::vector<at::Tensor>& tensors, const std::string& what) {
  if (group) group->check_identical(tensors, what);
}

ResumeCheckpoint::ResumeCheckpoint(ProcessGroup* group, const fs::path& file) : path_(file) {
  constexpr const char* kMissing = "--resume: no checkpoint in the run folder (none that rank 0 can read)";
  std::error_code ec;
  if (!group) {
    if (!fs::exists(file, ec)) throw IoError(kMissing, file.string());
    return;
  }
  const bool root = group->world().rank == 0;
  std::string bytes;
  if (root && fs::exists(file, ec)) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in) bytes = buffer.str();
  }
  bytes = group->broadcast_bytes_from_rank0(bytes);
  if (bytes.empty()) throw IoError(kMissing, file.string());
  if (root) return;
  path_ = fs::temp_directory_path() / ("interact2ar-resume-" + std::to_string(::getpid()) + "-rank" + std::to_string(group->world().rank) + ".pt");
  write_file_atomic(path_, bytes);
  temporary_ = true;
}

ResumeCheckpoint::~ResumeCheckpoint() {
  std::error_code ec;
  if (temporary_) fs::remove(path_, ec);
}

}  // namespace interact2ar::training
