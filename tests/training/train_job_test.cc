// The train job's semantics, in-process through the jobs library (tests/cli keeps what the
// command line adds: exit codes, one-line messages, help).
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <cmath>

#include "interact2ar/checkpoint.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/threads.h"
#include "tiny_training.h"

namespace interact2ar {
namespace {

using nlohmann::json;
using testing::TinyTraining;
using testing::error_of;

json first_line(const TinyTraining& t, const std::string& run) { return t.log(run).front(); }
json last_line(const TinyTraining& t, const std::string& run) { return t.log(run).back(); }


TEST(TrainJob, WritesItsOutputsWithEveryDefaultResolved) {
  TinyTraining t;
  t.train("full");
  for (const char* f : {"checkpoint.pt", "train_log.jsonl", "loss_curve.png", "config.resolved.json"}) {
    EXPECT_TRUE(std::filesystem::exists(t.out("full") / f)) << f;
  }
  const json last = last_line(t, "full");
  EXPECT_EQ(last.at("step"), 6);
  for (const char* term : {"repr", "root_orientation", "joints", "velocity", "foot_contact", "distance_map", "joint_affinity", "total", "lr", "grad_norm"}) {
    EXPECT_TRUE(last.contains(term)) << term;
  }
  const json resolved = read_json_file(t.out("full") / "config.resolved.json");
  EXPECT_EQ(resolved.at("training").at("learning_rate"), 1e-4);
  EXPECT_EQ(resolved.at("model").at("denoiser").at("dropout"), 0.1);
}

TEST(TrainJob, ResumedRunLogsWhatAnUninterruptedOneDoes) {
  TinyTraining t;
  t.train("full");
  t.train("split", {"training.steps=3"});
  t.train("split", {}, /*resume=*/true);
  EXPECT_EQ(last_line(t, "split").dump(), last_line(t, "full").dump());
}

TEST(TrainJob, StopsOnADivergedLossAndKeepsTheLastGoodCheckpoint) {
  TinyTraining t;
  t.train("run", {"training.steps=3"});
  const std::string before = read_text_file(t.out("run") / "checkpoint.pt");
  const std::string message = error_of<DataError>([&] {
    t.train("run", {"training.steps=12", "training.learning_rate=1e12", "training.warmup_steps=0", "training.checkpoint_every=100"}, true);
  });
  EXPECT_NE(message.find("training diverged"), std::string::npos) << message;
  EXPECT_EQ(read_text_file(t.out("run") / "checkpoint.pt"), before);
}

TEST(TrainJob, ResumeWithoutACheckpointIsAnIoError) {
  TinyTraining t;
  EXPECT_NE(error_of<IoError>([&] { t.train("none", {}, true); }).find("no checkpoint"), std::string::npos);
}

// One byte of a weight changed on disk: torch's loader would read it as a silently different
// weight (other bytes can crash its type parser, as the checkpoint fuzz target found); the CRC
// check refuses it.
TEST(TrainJob, ACheckpointWithAByteChangedIsRefusedNamingTheFile) {
  TinyTraining t;
  t.train("run", {"training.steps=2"});
  const std::filesystem::path file = t.out("run") / "checkpoint.pt";
  std::string bytes = read_text_file(file);
  // A byte of the first tensor's data: after its zip local header (30 bytes, then the name and
  // the extra field, whose lengths sit at offsets 26 and 28), where torch would read it unchecked.
  const size_t name = bytes.find("/data/0");
  ASSERT_NE(name, std::string::npos);
  const size_t header = bytes.rfind("PK\x03\x04", name);
  ASSERT_NE(header, std::string::npos);
  auto u16 = [&](size_t at) { return static_cast<size_t>(static_cast<unsigned char>(bytes[at])) | (static_cast<size_t>(static_cast<unsigned char>(bytes[at + 1])) << 8); };
  const size_t data = header + 30 + u16(header + 26) + u16(header + 28);
  ASSERT_LT(data + 1, bytes.size());
  bytes[data + 1] = static_cast<char>(bytes[data + 1] ^ 0x10);
  const std::filesystem::path damaged = t.out("run") / "damaged.pt";
  write_file_atomic(damaged, bytes);
  const std::string message = error_of<IoError>([&] { (void)load_trained_model(damaged, t.registry()); });
  EXPECT_NE(message.find("damaged checkpoint"), std::string::npos) << message;
  EXPECT_NE(message.find(damaged.string()), std::string::npos) << message;
  EXPECT_NO_THROW((void)load_trained_model(file, t.registry()));
}

// Epochs: floor(sequences / batch) steps each, every line labelled with its epoch; one epoch
// resumed to two ends where two in one go end (each epoch's shuffle comes from the seed and the
// epoch alone).
TEST(TrainJob, EpochsCutTheSplitIntoBatchesAndResumeContinuesTheirOrder) {
  TinyTraining t;
  t.experiment()["training"].erase("steps");
  t.experiment()["training"]["epochs"] = 2;
  t.experiment()["training"]["batch_size"] = 8;
  t.train("full");
  std::istringstream split(read_text_file(t.experiment().at("data").at("root").get<std::string>() + "/splits/train.txt"));
  int64_t sequences = 0;
  for (std::string id; std::getline(split, id);) sequences += id.empty() ? 0 : 1;
  const int64_t per_epoch = sequences / 8;
  const std::vector<json> lines = t.log("full");
  ASSERT_EQ(static_cast<int64_t>(lines.size()), 2 * per_epoch);
  for (const json& l : lines) EXPECT_EQ(l.at("epoch"), (l.at("step").get<int64_t>() - 1) / per_epoch + 1) << l.dump();
  EXPECT_FALSE(read_json_file(t.out("full") / "config.resolved.json").at("training").contains("steps"));
  t.train("split", {"training.epochs=1"});
  t.train("split", {}, true);
  EXPECT_EQ(last_line(t, "split").dump(), last_line(t, "full").dump());
}

// training.threads fixes the job's torch threads, so the log does not depend on the process's
// count; the tiny run is sensitive to it (its reductions split among threads), so the test can fail.
TEST(TrainJob, FixedThreadsGiveTheSameLogWhateverTheProcessThreads) {
  TinyTraining t;
  const int before = configured_threads();
  configure_threads(1);
  t.train("one", {"training.steps=3", "training.threads=2"});
  configure_threads(3);
  t.train("three", {"training.steps=3", "training.threads=2"});
  t.train("default", {"training.steps=3"});
  configure_threads(before);
  EXPECT_EQ(read_text_file(t.out("one") / "train_log.jsonl"), read_text_file(t.out("three") / "train_log.jsonl"));
  EXPECT_EQ(read_json_file(t.out("default") / "config.resolved.json").at("training").at("threads"), 3);
}

// Linear warm-up, then a cosine decay that ends at final_lr_fraction on the last step.
TEST(TrainJob, CosineScheduleDecaysToTheFinalFraction) {
  TinyTraining t;
  t.train("cos", {"training.lr_schedule=cosine", "training.warmup_steps=2", "training.learning_rate=0.001", "training.final_lr_fraction=0.2"});
  std::vector<double> lr;
  for (const json& l : t.log("cos")) lr.push_back(l.at("lr").get<double>());
  ASSERT_EQ(lr.size(), 6u);
  EXPECT_DOUBLE_EQ(lr[0], 0.0005);  // warm-up: step 1 of 2
  EXPECT_DOUBLE_EQ(lr[1], 0.001);   // the peak, where the decay starts
  // Steps 3..6 of a 4-step decay: lr = 0.001 × (0.2 + 0.8 × (1 + cos(πk/4)) / 2).
  for (int k = 1; k <= 4; ++k) EXPECT_NEAR(lr[static_cast<size_t>(k + 1)], 0.001 * (0.2 + 0.4 * (1 + std::cos(M_PI * k / 4))), 1e-12) << k;
  EXPECT_DOUBLE_EQ(lr[5], 0.0002);
}

// Two shards compute the whole batch's step, every term (each shard's means are re-weighed by the
// whole batch's counts, masks included), and they are reproducible.
TEST(TrainJob, ShardsComputeTheWholeBatchsStep) {
  TinyTraining t;
  const std::vector<std::string> no_dropout = {"model.denoiser.dropout=0", "model.text_encoder.dropout=0", "training.steps=2"};
  auto train = [&](const std::string& name, const std::string& shards) {
    std::vector<std::string> sets = no_dropout;
    sets.push_back("training.parallel_shards=" + shards);
    t.train(name, sets);
    return first_line(t, name);
  };
  const json one = train("one", "1"), two = train("two", "2"), again = train("again", "2");
  for (const char* term : {"total", "repr", "joints", "velocity", "foot_contact", "distance_map", "joint_affinity"}) {
    EXPECT_NEAR(two.at(term).get<double>(), one.at(term).get<double>(), 1e-5 * std::max(1e-3, one.at(term).get<double>())) << term;
  }
  EXPECT_EQ(again.dump(), two.dump());
}

// bf16 autocast reaches the shard threads: the first gradient is close to fp32's but not equal.
TEST(TrainJob, Bf16IsCloseToFp32) {
  TinyTraining t;
  auto first_grad_norm = [&](const std::string& name, const std::string& precision) {
    t.train(name, {"training.steps=2", "training.parallel_shards=2", "training.precision=" + precision, "model.denoiser.dropout=0",
                   "model.text_encoder.dropout=0"});
    return first_line(t, name).at("grad_norm").get<double>();
  };
  const double fp32 = first_grad_norm("fp32", "fp32"), bf16 = first_grad_norm("bf16", "bf16");
  EXPECT_TRUE(std::isfinite(bf16));
  EXPECT_NE(bf16, fp32);
  EXPECT_NEAR(bf16, fp32, 0.05 * fp32);
}

// The normalisation fitted on ground-frame crops spreads the root translation less than the
// stored frame's (where people stand all over the room); the checkpoint says which it was.
TEST(TrainJob, ClosestApproachCropsTrainInTheGroundFrame) {
  TinyTraining t;
  t.train("closest", {"training.closest_approach_crops=1", "training.steps=2"});
  t.train("stored", {"training.canonical_crops=false", "training.steps=2"});
  const TrainedModel ground = load_trained_model(t.out("closest") / "checkpoint.pt", t.registry());
  const TrainedModel as_stored = load_trained_model(t.out("stored") / "checkpoint.pt", t.registry());
  EXPECT_TRUE(ground.canonical_crops);
  EXPECT_FALSE(as_stored.canonical_crops);
  EXPECT_EQ(ground.persons, 2);
  EXPECT_LT(ground.std[0].item<double>() + ground.std[2].item<double>(), as_stored.std[0].item<double>() + as_stored.std[2].item<double>());
}

bool same_parameters(torch::nn::Module& a, torch::nn::Module& b) {
  const auto pa = a.parameters(), pb = b.parameters();
  for (size_t i = 0; i < pa.size(); ++i)
    if (!pa[i].equal(pb[i])) return false;
  return true;
}

// Contrastive pretraining, then a frozen encoder: logged; the encoder's raw weights equal their
// moving average while the denoiser's do not; fine-tuned (freeze false) they move; a resumed run
// does not pretrain again and ends where one in one go ends.
TEST(TrainJob, PretrainedTextEncoderStaysFrozenAndResumes) {
  TinyTraining t;
  const std::vector<std::string> pretrain = {"training.text_pretraining.steps=12", "training.text_pretraining.batch_size=8",
                                             "training.text_pretraining.log_every=4"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.end(), pretrain.begin(), pretrain.end());
    return extra;
  };
  t.train("frozen", with({}));
  int64_t text_lines = 0;
  std::istringstream in(read_text_file(t.out("frozen") / "train_log.jsonl"));
  for (std::string line; std::getline(in, line);) text_lines += json::parse(line).contains("text_step") ? 1 : 0;
  EXPECT_EQ(text_lines, 3);
  {
    const TrainedModel raw = load_trained_model(t.out("frozen") / "checkpoint.pt", t.registry(), false);
    const TrainedModel ema = load_trained_model(t.out("frozen") / "checkpoint.pt", t.registry(), true);
    EXPECT_TRUE(same_parameters(raw.text->module(), ema.text->module()));
    EXPECT_FALSE(same_parameters(raw.denoiser->module(), ema.denoiser->module()));
  }
  t.train("tuned", with({"training.text_pretraining.freeze=false"}));
  {
    const TrainedModel raw = load_trained_model(t.out("tuned") / "checkpoint.pt", t.registry(), false);
    const TrainedModel ema = load_trained_model(t.out("tuned") / "checkpoint.pt", t.registry(), true);
    EXPECT_FALSE(same_parameters(raw.text->module(), ema.text->module()));
  }
  t.train("split", with({"training.steps=3"}));
  t.train("split", with({}), true);
  EXPECT_EQ(last_line(t, "split").dump(), last_line(t, "frozen").dump());
}

// Windows with memory train the seam term too.
TEST(TrainJob, WindowsTrainWithMemoryAndTheSeamTerm) {
  TinyTraining t;
  t.train("ar", {"training.window_frames=10", R"(training.memory={"type": "memory.mixed", "short_frames": 3, "long_frames": 4, "stride": 2})",
                 "training.steps=2"});
  const json line = last_line(t, "ar");
  ASSERT_TRUE(line.contains("seam_velocity"));
  EXPECT_TRUE(std::isfinite(line.at("seam_velocity").get<double>()));
  EXPECT_EQ(read_json_file(t.out("ar") / "config.resolved.json").at("training").at("memory").at("type"), "memory.mixed");
}


// model.prediction = v: the checkpoint records it, and the loaded denoiser is an x0 predictor
// that, at the lowest noise, gives back its input whatever its barely trained network says.
TEST(TrainJob, VelocityPredictionLoadsAsAnX0PredictorThatReadsItsInput) {
  TinyTraining t;
  t.train("x0", {"training.steps=2"});
  t.train("v", {"training.steps=2", "model.prediction=v"});
  EXPECT_EQ(read_json_file(t.out("x0") / "config.resolved.json").at("model").at("prediction"), "x0");
  EXPECT_EQ(read_json_file(t.out("v") / "config.resolved.json").at("model").at("prediction"), "v");
  const TrainedModel x0 = load_trained_model(t.out("x0") / "checkpoint.pt", t.registry());
  const TrainedModel v = load_trained_model(t.out("v") / "checkpoint.pt", t.registry());
  // The same initial weights and batch: the first step's loss differs only if training turned v into x0.
  EXPECT_NE(first_line(t, "x0").at("total").get<double>(), first_line(t, "v").at("total").get<double>());
  EXPECT_EQ(x0.prediction, diffusion::Prediction::kX0);
  EXPECT_EQ(v.prediction, diffusion::Prediction::kV);
  torch::manual_seed(5);
  DenoiserInput in;
  in.x_t = torch::randn({2, 12, 2, v.denoiser->features()});
  in.timesteps = torch::zeros({2}, torch::kLong);
  in.condition = torch::randn({2, v.denoiser->condition_dims()});
  torch::NoGradGuard no_grad;
  EXPECT_LT((v.denoiser->forward(in) - in.x_t).abs().max().item<double>(), 0.05);
  EXPECT_GT((x0.denoiser->forward(in) - in.x_t).abs().max().item<double>(), 0.5);
  EXPECT_NE(error_of<ConfigError>([&] { t.train("eps", {"model.prediction=eps"}); }).find("/model/prediction"), std::string::npos);
}

}  // namespace
}  // namespace interact2ar
