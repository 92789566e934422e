// Data-parallel slices of one batch on the threads of one process.
#pragma once

#include <cstdint>
#include <functional>

#include "interact2ar/export.h"

namespace interact2ar::training {

// Rows [begin, begin + count) of a batch of `batch` rows that shard `k` of `shards` computes:
// contiguous slices whose sizes differ by at most one.
struct ShardRows {
  int64_t begin = 0, count = 0;
};
INTERACT2AR_API ShardRows shard_rows(int64_t batch, int64_t shards, int64_t k);

// Runs run(k) for every k in [0, shards): inline on the caller's threads when shards is 1, else
// at once on one thread each with one torch thread (torch's pool is per thread, and so are the
// grad mode and autocast: run() must open whatever scope it needs itself). Returns when all have
// finished; rethrows the first shard's exception after every thread has joined.
INTERACT2AR_API void run_shards(int64_t shards, const std::function<void(int64_t k)>& run);

}  // namespace interact2ar::training
