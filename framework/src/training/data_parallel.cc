#include "interact2ar/training/data_parallel.h"

#include <ATen/ATen.h>
#include <unistd.h>

#include <fstream>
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
