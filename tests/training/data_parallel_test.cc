// Data-parallel training (training/data_parallel.h) through the command line: ranks started by
// `interact2ar launch` on localhost against one process with the whole batch.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <chrono>
#include <string>

#include "interact2ar/checkpoint.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/evaluation/evaluator_checkpoint.h"
#include "interact2ar/evaluator.h"
#include "interact2ar/files.h"
#include "interact2ar/text_encoder.h"
#include "tiny_training.h"

namespace interact2ar {
namespace {

using nlohmann::json;
using testing::TinyTraining;

// Float rounding only (summation order): 4 steps differ by about 1e-8. Adam's step is nearly
// blind to the gradient's scale, so this must stay tight: ranks that each normalised by their
// own counts instead of the whole batch's end about 1e-5 apart.
constexpr double kParameterTolerance = 1e-6;
constexpr double kLossTolerance = 1e-5;  // relative, per logged term

// A tiny training without dropout (each rank would draw its own masks) on an odd batch, so the
// two ranks' rows differ in number and in their masks' counts.
class DataParallelTraining : public ::testing::Test {
 protected:
  DataParallelTraining() {
    json& e = t_.experiment();
    e["model"]["denoiser"]["dropout"] = 0.0;
    e["model"]["text_encoder"]["dropout"] = 0.0;
    e["training"]["batch_size"] = 5;
    e["training"]["steps"] = 4;
    e["training"]["checkpoint_every"] = 2;
    file_ = t_.dir().write("exp.json", e.dump(2));
  }

  // `interact2ar train` (prefixed by `launch ... --` when ranks > 1) into out(run); its exit code.
  int train(const std::string& run, int ranks, int port, const std::string& extra = "", const std::string& command_name = "train",
            const std::filesystem::path& experiment = {}, const std::string& environment = "") const {
    std::string command = quote(INTERACT2AR_EXE) + " --plugin-dir " + quote(PLUGIN_DIR) + " ";
    if (ranks > 1) command += "launch --nproc-per-node " + std::to_string(ranks) + " --master 127.0.0.1:" + std::to_string(port) + " -- ";
    command += command_name + " " + quote((experiment.empty() ? file_ : experiment).string()) + " --output-dir " + quote(t_.out(run).string()) + " " +
               extra + " 2>&1";
    std::string output;
    const int status = testing::run_shell("INTERACT2AR_DIST_TIMEOUT_S=60 " + environment + " " + command, output);
    last_output_ = output;
    return status;
  }

  static std::string quote(const std::string& s) { return "'" + s + "'"; }

  std::vector<torch::Tensor> parameters(const std::string& run, bool ema) const {
    const TrainedModel m = load_trained_model(t_.out(run) / "checkpoint.pt", t_.registry(), ema);
    return checkpoint_parameters(*m.text, *m.denoiser);
  }

  double max_parameter_difference(const std::string& a, const std::string& b, bool ema) const {
    const auto pa = parameters(a, ema), pb = parameters(b, ema);
    EXPECT_EQ(pa.size(), pb.size());
    double worst = 0;
    for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>());
    return worst;
  }

  void expect_same_log(const std::string& a, const std::string& b) const {
    const auto la = t_.log(a), lb = t_.log(b);
    ASSERT_EQ(la.size(), lb.size());
    for (size_t i = 0; i < la.size(); ++i) {
      for (const auto& [key, value] : la[i].items()) {
        if (key == "grad_norm" || !value.is_number_float()) continue;
        const double x = value.get<double>(), y = lb[i].at(key).get<double>();
        EXPECT_NEAR(y, x, kLossTolerance * std::max(1.0, std::abs(x))) << key << " at line " << i;
      }
    }
  }

  TinyTraining t_;
  std::filesystem::path file_;
  mutable std::string last_output_;
};

// Two shards per rank sum the gradients after their backward passes; one shard per rank sums
// them during its backward pass (OverlappedGradientSum), or after it with
// INTERACT2AR_DIST_OVERLAP=0: all reach one process's parameters.
TEST_F(DataParallelTraining, TwoRanksWithHalfTheBatchReachOneProcesssParameters) {
  ASSERT_EQ(train("one", 1, 0), 0) << last_output_;
  ASSERT_EQ(train("two", 2, 29591, "--set training.parallel_shards=2"), 0) << last_output_;
  ASSERT_EQ(train("overlapped", 2, 29595), 0) << last_output_;
  ASSERT_EQ(train("after", 2, 29596, "", "train", {}, "INTERACT2AR_DIST_OVERLAP=0"), 0) << last_output_;
  for (const char* run : {"two", "overlapped", "after"}) {
    expect_same_log("one", run);
    EXPECT_LT(max_parameter_difference("one", run, false), kParameterTolerance) << run;
    EXPECT_LT(max_parameter_difference("one", run, true), kParameterTolerance) << run;
  }
  // Rank 0 alone wrote: one line per step, and the resolved configuration records the world.
  EXPECT_EQ(t_.log("two").size(), 4u);
  EXPECT_EQ(read_json_file(t_.out("two") / "config.resolved.json").at("world_size"), 2);
  EXPECT_EQ(read_json_file(t_.out("one") / "config.resolved.json").at("world_size"), 1);
  EXPECT_NE(read_text_file(t_.out("two") / "summary.csv").find("world_size"), std::string::npos);
}

TEST_F(DataParallelTraining, AOneProcessRunResumesOnTwoRanks) {
  ASSERT_EQ(train("one", 1, 0), 0) << last_output_;
  ASSERT_EQ(train("split", 1, 0, "--set training.steps=2"), 0) << last_output_;
  // Rank 1 reads the checkpoint from rank 0, not from the folder.
  ASSERT_EQ(train("split", 2, 29592, "--resume"), 0) << last_output_;
  expect_same_log("one", "split");
  EXPECT_LT(max_parameter_difference("one", "split", true), kParameterTolerance);
}

// The contrastive loss needs every rank's embeddings: the ranks exchange them, and the evaluator
// trained on two ranks is the one trained in one process.
TEST_F(DataParallelTraining, AnEvaluatorTrainedOnTwoRanksIsTheOneProcesssEvaluator) {
  const json& tiny = t_.experiment();
  const json ev = {{"name", "ev"}, {"seed", 1}, {"job", "train_evaluator"}, {"data", tiny.at("data")},
                   {"evaluator", {{"type", "evaluator.positions_full"}, {"cache", tiny["model"]["text_encoder"]["cache"]}, {"movement_channels", 8},
                                  {"motion_hidden", 8}, {"text_hidden", 8}, {"embedding", 8}, {"dropout", 0.0}}},
                   {"training", {{"steps", 4}, {"batch_size", 7}, {"crop_frames", 16}, {"log_every", 1}, {"checkpoint_every", 2}}}};
  const std::filesystem::path file = t_.dir().write("ev.json", ev.dump(2));
  ASSERT_EQ(train("ev_one", 1, 0, "", "train-evaluator", file), 0) << last_output_;
  ASSERT_EQ(train("ev_two", 2, 29594, "", "train-evaluator", file), 0) << last_output_;
  expect_same_log("ev_one", "ev_two");
  const TrainedEvaluator one = load_trained_evaluator(t_.out("ev_one") / "evaluator.pt", t_.registry());
  const TrainedEvaluator two = load_trained_evaluator(t_.out("ev_two") / "evaluator.pt", t_.registry());
  const auto pa = one.evaluator->module().parameters(), pb = two.evaluator->module().parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_LT((pa[i] - pb[i]).abs().max().item<double>(), kParameterTolerance) << "parameter " << i;
  EXPECT_EQ(read_json_file(t_.out("ev_two") / "config.resolved.json").at("world_size"), 2);
}

TEST_F(DataParallelTraining, AKilledRankStopsTheRunAndItResumesFromTheLastCheckpoint) {
  const std::string launch = quote(INTERACT2AR_EXE) + " --plugin-dir " + quote(PLUGIN_DIR) + " launch --nproc-per-node 2 --master 127.0.0.1:29593 -- train " +
                             quote(file_.string()) + " --output-dir " + quote(t_.out("killed").string()) +
                             " --set training.steps=1000000 --set training.checkpoint_every=3";
  const std::string checkpoint = quote((t_.out("killed") / "checkpoint.pt").string());
  std::string output;
  const auto start = std::chrono::steady_clock::now();
  testing::run_shell(
      "newest_child() { P=$1; for s in /proc/[0-9]*/stat; do set -- $(cat $s 2>/dev/null); "
      "[ \"$4\" = \"$P\" ] && echo $1; done | sort -n | tail -n 1; }; "
      "export INTERACT2AR_DIST_TIMEOUT_S=60; { " + launch + " & L=$!; "
      "for i in $(seq 600); do [ -e " + checkpoint + " ] && break; sleep 0.1; done; sleep 1; "
      "kill -9 $(newest_child $L); wait $L; echo \"launch exit $?\"; } 2>&1",
      output);
  EXPECT_NE(output.find("was killed by signal 9; stopping the other workers"), std::string::npos) << output;
  EXPECT_NE(output.find("launch exit 137"), std::string::npos) << output;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 90.0);
  // A restart continues from the checkpoint: a few steps past the last logged one.
  const int64_t last = t_.log("killed").back().at("step").get<int64_t>();
  const std::string steps = std::to_string(last + 2);
  std::string resumed;
  ASSERT_EQ(testing::run_shell("INTERACT2AR_DIST_TIMEOUT_S=60 " + launch + " --set training.steps=" + steps + " --resume 2>&1", resumed), 0) << resumed;
  EXPECT_NE(resumed.find("resuming"), std::string::npos) << resumed;
  EXPECT_EQ(t_.log("killed").back().at("step").get<int64_t>(), last + 2);
}

}  // namespace
}  // namespace interact2ar
