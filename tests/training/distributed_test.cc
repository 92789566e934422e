// training/distributed.h between two processes on localhost (distributed_worker.cc).
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "../framework/test_util.h"

namespace interact2ar {
namespace {

TEST(DistributedGroup, TwoRanksSumBroadcastAndCompareAcrossBuckets) {
  const std::string worker = DISTRIBUTED_WORKER;
  const testing::TempDir dir;
  const std::string rank1 = (dir.path() / "rank1.json").string();
  std::string output;
  const int status = testing::run_shell("export WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=29581 INTERACT2AR_DIST_TIMEOUT_S=60; "
                                        "RANK=1 " + worker + " > " + rank1 + " & RANK=0 " + worker + " && wait $! && cat " + rank1,
                                        output);
  ASSERT_EQ(status, 0) << output;
  const size_t split = output.find('\n');
  for (const std::string& line : {output.substr(0, split), output.substr(split + 1)}) {
    const nlohmann::json r = nlohmann::json::parse(line);
    // Rank r gave r + 1 (12 values), (r + 1) * arange(10), 10 r (2 values), -r (5 values).
    EXPECT_EQ(r["sums"], nlohmann::json({12.0 * 3, 45.0 * 3, 20.0, -5.0})) << line;
    EXPECT_EQ(r["broadcast"], nlohmann::json({28.0, 0.0})) << line;  // rank 0's: 4 x 7, 4 x 0
    EXPECT_EQ(r["sum"], 2.0) << line;
    EXPECT_EQ(r["differ"], "distributed: the parameters differ between rank 0 and rank(s) 1") << line;
  }
}

}  // namespace
}  // namespace interact2ar
