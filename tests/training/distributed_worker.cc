// One rank of a c10d group for DistributedGroup tests (distributed_test.cc starts two): runs
// every ProcessGroup call on values that depend on the rank and prints what it got, one JSON line.
#include <ATen/ATen.h>

#include <iostream>

#include <nlohmann/json.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/training/distributed.h"

int main() {
  using namespace interact2ar;
  const training::WorldSpec world = training::world_from_environment();
  training::ProcessGroup group(world);
  const double r = static_cast<double>(world.rank);
  // Three float tensors and a double one, in buckets of 64 bytes: several all-reduces, two dtypes.
  std::vector<at::Tensor> tensors = {at::full({3, 4}, r + 1), at::arange(10, at::kFloat) * (r + 1), at::full({2}, 10 * r, at::kDouble),
                                     at::full({5}, -r)};
  group.all_reduce_sum(tensors, 64);
  nlohmann::json out;
  out["rank"] = world.rank;
  for (const at::Tensor& t : tensors) out["sums"].push_back(t.to(at::kDouble).sum().item<double>());
  std::vector<at::Tensor> from_zero = {at::full({4}, r + 7), at::full({2, 2}, r * 3, at::kDouble)};
  group.broadcast_from_rank0(from_zero);
  for (const at::Tensor& t : from_zero) out["broadcast"].push_back(t.to(at::kDouble).sum().item<double>());
  out["sum"] = group.sum(r + 0.5);
  group.check_identical({at::ones({6}), at::arange(4, at::kDouble)}, "equal tensors");
  try {
    group.check_identical({at::ones({6}) * (world.rank == 1 ? 1.0001 : 1.0)}, "the parameters");
    out["differ"] = "not seen";
  } catch (const Error& e) {
    out["differ"] = e.what();
  }
  std::cout << out.dump() << std::endl;
  return 0;
}
