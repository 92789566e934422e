// `interact2ar bench allreduce [--mb=M] [--repeats=K]`: the c10d/Gloo all-reduce of an M MiB
// float32 buffer, K times, between the processes of the torchrun environment (run it under
// `interact2ar launch`; alone it is a group of one). Every rank checks that the sum is exact
// (rank r contributes r + 1 everywhere); rank 0 prints one JSON line: world size, size, seconds
// per all-reduce and the bus bandwidth 2 (W - 1) / W * bytes / seconds, as NCCL's tests define
// it, so that figures for different world sizes compare.
#include <ATen/ATen.h>

#include <chrono>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "interact2ar/training/distributed.h"

namespace interact2ar::cli {

int bench_allreduce(const GlobalOptions&, const Args& args) {
  double mb = 16;
  int64_t repeats = 10;
  po::options_description options("bench allreduce options");
  options.add_options()
      ("mb", po::value<double>(&mb)->default_value(mb), "MiB of float32 per all-reduce")
      ("repeats", po::value<int64_t>(&repeats)->default_value(repeats), "timed all-reduces (after one warm-up)");
  po::variables_map vm;
  if (!parse_command("bench allreduce", "bench allreduce [--mb=M] [--repeats=K] (under interact2ar launch)", args, options, {}, vm)) return 0;
  if (!(mb > 0 && mb <= 4096)) throw UsageError("bench allreduce: --mb must be in (0, 4096], got " + std::to_string(mb));
  if (repeats < 1 || repeats > 1000000) throw UsageError("bench allreduce: --repeats must be 1..1000000, got " + std::to_string(repeats));

  const training::WorldSpec world = training::world_from_environment();
  training::ProcessGroup group(world);
  const int64_t n = std::max<int64_t>(1, static_cast<int64_t>(mb * (1 << 20) / 4));
  const at::Tensor buffer = at::empty({n}, at::kFloat);
  const double W = static_cast<double>(world.size), expected = W * (W + 1) / 2;
  double seconds = 0;
  for (int64_t k = 0; k <= repeats; ++k) {
    buffer.fill_(static_cast<double>(world.rank + 1));
    const auto start = std::chrono::steady_clock::now();
    group.all_reduce_sum({buffer}, /*bucket_bytes=*/static_cast<int64_t>(buffer.nbytes()));
    if (k > 0) seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!buffer.eq(expected).all().item<bool>()) {
      throw DataError("bench allreduce: rank " + std::to_string(world.rank) + " got a sum other than " + std::to_string(expected));
    }
  }
  const double per = seconds / static_cast<double>(repeats), bytes = static_cast<double>(buffer.nbytes());
  if (world.rank == 0) {
    std::cout << nlohmann::json{{"world_size", world.size}, {"mib", bytes / (1 << 20)}, {"repeats", repeats}, {"sum_exact", true},
                                {"seconds_per_allreduce", per}, {"bus_gb_per_s", world.size > 1 ? 2 * (W - 1) / W * bytes / per / 1e9 : 0.0}}
                     .dump()
              << std::endl;
  }
  return 0;
}

}  // namespace interact2ar::cli
