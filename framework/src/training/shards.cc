#include "interact2ar/training/shards.h"

#include <exception>
#include <thread>
#include <vector>

#include "interact2ar/errors.h"
#include "interact2ar/threads.h"

namespace interact2ar::training {

ShardRows shard_rows(int64_t batch, int64_t shards, int64_t k) {
  if (shards < 1 || k < 0 || k >= shards) throw ConfigError("shard_rows: shard " + std::to_string(k) + " of " + std::to_string(shards));
  const int64_t begin = k * batch / shards;
  return {begin, (k + 1) * batch / shards - begin};
}

void run_shards(int64_t shards, const std::function<void(int64_t k)>& run) {
  if (shards <= 1) {
    run(0);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<size_t>(shards));
  std::vector<std::thread> workers;
  workers.reserve(static_cast<size_t>(shards));
  for (int64_t k = 0; k < shards; ++k) {
    workers.emplace_back([&, k] {
      try {
        ScopedTorchThreads one(1);
        run(k);
      } catch (...) {
        errors[static_cast<size_t>(k)] = std::current_exception();
      }
    });
  }
  for (auto& w : workers) w.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace interact2ar::training
