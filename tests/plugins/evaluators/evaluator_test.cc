// The four evaluator plugins from their libraries: what each looks at, padding, the fitted
// normalisation, bad input; then contrastive training (job "train_evaluator") and the evaluation
// protocol (job "evaluate") on a small synthetic Inter-X.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "framework/test_util.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluation/evaluator_checkpoint.h"
#include "interact2ar/evaluator.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/statistics.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/text/glove.h"

namespace interact2ar {
namespace {

using testing::TempDir;
using nlohmann::json;

PluginRegistry& registry() {
  static PluginRegistry* r = [] {
    auto* reg = new PluginRegistry;
    for (const char* lib : {EVALUATOR_POSITIONS_FULL_PLUGIN, EVALUATOR_POSITIONS_BODY_PLUGIN, EVALUATOR_POSITIONS_HANDS_PLUGIN,
                            EVALUATOR_ROTATIONS_PLUGIN}) {
      reg->load_library(lib);
    }
    return reg;
  }();
  return *r;
}

// A GloVe cache with a random 8-d vector for every word of `words` (and a few extra).
std::string glove_cache(const TempDir& dir, std::set<std::string> words) {
  words.insert({"two", "people", "shake", "hands"});
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  std::ostringstream j;
  j << R"({"dimensions":8,"words":[)";
  bool first = true;
  for (const auto& w : words) {
    j << (first ? "" : ",") << '"' << w << '"';
    first = false;
  }
  j << R"(],"vectors":{)";
  int index = 0;
  for (const auto& w : words) {
    j << (index ? "," : "") << '"' << w << "\":[";
    for (int k = 0; k < 8; ++k) j << normal(rng) << ",";
    j << "1," << index++ << "]";
  }
  j << "}}";
  const auto json_file = dir.write("wink.json", j.str());
  const std::string cache = (dir.path() / "glove.bin").string();
  text::convert_wink_embeddings(json_file, cache);
  return cache;
}

json tiny_evaluator(const std::string& type, const std::string& cache) {
  return {{"type", type}, {"cache", cache}, {"movement_channels", 16}, {"motion_hidden", 16}, {"text_hidden", 16}, {"embedding", 24}, {"dropout", 0.0}};
}

torch::Tensor random_motion(int64_t B, int64_t T) {
  torch::manual_seed(3);
  torch::Tensor x = torch::randn({B, T, 2, motion::kFeatures}) * 0.3;
  x.narrow(3, 0, 3) = x.narrow(3, 0, 3) * 3;
  return x;
}

struct Fixture {
  TempDir dir;
  std::string cache = glove_cache(dir, {"a", "person", "waves", "hug"});
};

TEST(Evaluators, EmbeddingsAreUnitVectorsOfTheConfiguredWidth) {
  Fixture f;
  for (const char* type : {"evaluator.positions_full", "evaluator.positions_body", "evaluator.positions_hands", "evaluator.rotations"}) {
    auto e = registry().create_as<Evaluator>(tiny_evaluator(type, f.cache), "/evaluator");
    e->module().eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor m = e->embed_motion(random_motion(3, 20), torch::Tensor());
    const torch::Tensor t = e->embed_text({"two people shake hands", "a person waves", ""});
    EXPECT_EQ(m.sizes(), at::IntArrayRef({3, 24})) << type;
    EXPECT_EQ(t.sizes(), at::IntArrayRef({3, 24})) << type;
    EXPECT_TRUE(torch::allclose(m.norm(2, 1), torch::ones({3}), 1e-5, 1e-5)) << type;
    EXPECT_TRUE(torch::allclose(t.norm(2, 1), torch::ones({3}), 1e-5, 1e-5)) << type;
    EXPECT_FALSE(torch::allclose(t[0], t[1])) << type;
    EXPECT_EQ(e->embedding_dims(), 24);
  }
}

// What each variant looks at: finger rotations move no body joint, and body rotations move the
// hands; moving both people moves every joint (world positions count).
TEST(Evaluators, EachVariantSeesItsOwnInput) {
  Fixture f;
  torch::NoGradGuard no_grad;
  const torch::Tensor x = random_motion(2, 16);
  torch::Tensor fingers = x.clone();
  fingers.narrow(3, motion::kHandsOffset, motion::kHandsSize) += 0.5;
  torch::Tensor trajectory = x.clone();
  trajectory.narrow(3, 0, 3) += 1.0;  // both people moved 1 m
  for (const char* type : {"evaluator.positions_full", "evaluator.positions_body", "evaluator.positions_hands", "evaluator.rotations"}) {
    auto e = registry().create_as<Evaluator>(tiny_evaluator(type, f.cache), "/evaluator");
    e->module().eval();
    const torch::Tensor base = e->embed_motion(x, {}), with_fingers = e->embed_motion(fingers, {}), moved = e->embed_motion(trajectory, {});
    const bool fingers_change = !torch::allclose(base, with_fingers, 1e-6, 1e-6);
    EXPECT_EQ(fingers_change, std::string(type) != "evaluator.positions_body") << type;
    EXPECT_FALSE(torch::allclose(base, moved, 1e-6, 1e-6)) << type << ": world positions (or translation) must count";
  }
}

TEST(Evaluators, PaddedMotionEmbedsLikeTheCutOne) {
  Fixture f;
  torch::NoGradGuard no_grad;
  for (const char* type : {"evaluator.positions_full", "evaluator.rotations"}) {
    auto e = registry().create_as<Evaluator>(tiny_evaluator(type, f.cache), "/evaluator");
    e->module().eval();
    const torch::Tensor x = random_motion(2, 28);
    torch::Tensor valid = torch::zeros({2, 28}, torch::kBool);
    valid.narrow(1, 0, 16).fill_(true);
    torch::Tensor garbage = x.clone();
    garbage.narrow(1, 16, 12).fill_(50.0);  // whatever the padding holds
    const torch::Tensor padded = e->embed_motion(garbage, valid), cut = e->embed_motion(x.narrow(1, 0, 16), {});
    EXPECT_TRUE(torch::allclose(padded, cut, 1e-5, 1e-5)) << type << (padded - cut).abs().max().item<float>();
  }
}

TEST(Evaluators, FittedNormalisationStandardisesTheValidFrames) {
  Fixture f;
  auto e = registry().create_as<Evaluator>(tiny_evaluator("evaluator.rotations", f.cache), "/evaluator");
  torch::Tensor x = random_motion(4, 20);
  x.narrow(3, 0, 1) += 7.0;  // a channel far from 0
  torch::Tensor valid = torch::ones({4, 20}, torch::kBool);
  valid.narrow(1, 15, 5).fill_(false);
  torch::Tensor padded = x.clone();
  padded.narrow(1, 15, 5).fill_(1e4);  // must not enter the statistics
  e->fit_normalisation(padded, valid);
  torch::Tensor mean, std;
  for (const auto& b : e->module().named_buffers()) {
    if (b.key() == "feature_mean") mean = b.value();
    if (b.key() == "feature_std") std = b.value();
  }
  ASSERT_TRUE(mean.defined() && std.defined());
  const int64_t F = 2 * motion::kFeatures;
  const torch::Tensor rows = x.narrow(1, 0, 15).reshape({4, 15, F});
  // The differences of the valid frames (0 at frame 0), the second half of the features.
  const torch::Tensor diffs = torch::cat({torch::zeros({4, 1, F}), rows.narrow(1, 1, 14) - rows.narrow(1, 0, 14)}, 1);
  const torch::Tensor expected = torch::cat({rows, diffs}, -1).reshape({-1, 2 * F});
  ASSERT_EQ(mean.size(0), 2 * F);
  EXPECT_TRUE(torch::allclose(mean, expected.mean(0), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(std, expected.std(0), 1e-4, 1e-4));
  EXPECT_NEAR(mean[0].item<float>(), 7.0, 0.2);
}

TEST(Evaluators, BadInputIsAClearError) {
  Fixture f;
  auto e = registry().create_as<Evaluator>(tiny_evaluator("evaluator.positions_full", f.cache), "/evaluator");
  torch::NoGradGuard no_grad;
  EXPECT_THROW(e->embed_motion(torch::zeros({1, 8, 3, 315}), {}), DataError);  // three people, configured for two
  EXPECT_THROW(e->embed_motion(torch::zeros({1, 3, 2, 315}), {}), DataError);  // too short for the convolutions
  torch::Tensor holes = torch::ones({1, 8}, torch::kBool);
  holes[0][2] = false;
  EXPECT_THROW(e->embed_motion(torch::zeros({1, 8, 2, 315}), holes), DataError);
  EXPECT_THROW(e->embed_text({}), DataError);
  EXPECT_THROW(registry().create_as<Evaluator>({{"type", "evaluator.positions_full"}, {"embeding", 3}}, "/evaluator"), ConfigError);
  EXPECT_THROW(registry().create_as<Evaluator>({{"type", "evaluator.positions_full"}, {"cache", (f.dir.path() / "none.bin").string()}}, "/evaluator"),
               DataError);
}

// A small synthetic dataset, a word-vector cache covering its texts, and experiment files.
struct Protocol {
  TempDir dir;
  std::string root = (dir.path() / "data").string();
  std::string cache;
  Protocol() {
    synth::SynthDatasetOptions o;
    o.out = root;
    o.preset = "custom";
    o.sequences = 80;
    o.seed = 3;
    synth::write_synthetic_interx(o);
    std::set<std::string> words;
    for (const auto& entry : std::filesystem::directory_iterator(root + "/texts")) {
      std::istringstream in(read_text_file(entry.path()));
      std::string w;
      while (in >> w) {
        std::string clean;
        for (char c : w)
          if (std::isalpha(static_cast<unsigned char>(c))) clean += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (!clean.empty()) words.insert(clean);
      }
    }
    cache = glove_cache(dir, words);
  }
  json data() const { return {{"root", root}, {"cache_dir", (dir.path() / "cache").string()}}; }
  std::string write(const std::string& name, const json& j) const { return dir.write(name, j.dump(2)).string(); }
};

double train_split_r_precision(Evaluator& e, const data::InterXDataset& ds, int64_t frames) {
  torch::NoGradGuard no_grad;
  e.module().eval();
  const auto& seqs = ds.splits.at("train").sequences;
  const auto N = static_cast<int64_t>(seqs.size());
  torch::Tensor x = torch::zeros({N, frames, 2, 315}), valid = torch::zeros({N, frames}, torch::kBool);
  std::vector<std::string> texts;
  for (int64_t i = 0; i < N; ++i) {
    const auto& s = seqs[static_cast<size_t>(i)];
    const int64_t n = std::min(frames, s.motion.size(0));
    x[i].narrow(0, 0, n).copy_(s.motion.narrow(0, 0, n).narrow(1, 0, 2));
    valid[i].narrow(0, 0, n).fill_(true);
    texts.push_back(s.texts.front());
  }
  at::Generator gen = at::detail::createCPUGenerator(5);
  const data::PaddedCrops crops = data::in_first_ground_frame({x, valid});  // as the evaluator was trained
  return evaluation::r_precision(e.embed_text(texts), e.embed_motion(crops.motion, crops.valid), evaluation::caption_ids(texts), 8, 1, gen)[0];
}

// Contrastive training teaches the evaluator to find each motion's text (top-1 of 8 far above
// chance, and far above the untrained network), and the checkpoint reloads to the same numbers.
TEST(EvaluatorTraining, LearnsToMatchMotionsAndTextsAndReloads) {
  Protocol p;
  json ev = tiny_evaluator("evaluator.positions_full", p.cache);
  const json experiment = {{"name", "ev"}, {"seed", 1}, {"job", "train_evaluator"}, {"output_dir", (p.dir.path() / "ev").string()},
                           {"data", p.data()}, {"evaluator", ev},
                           {"training", {{"steps", 400}, {"batch_size", 16}, {"crop_frames", 32}, {"learning_rate", 3e-3},
                                         {"negatives", "all"}, {"log_every", 10}, {"checkpoint_every", 50}}}};
  const ExperimentResult r = run_experiment(p.write("ev.json", experiment), registry(), {});
  ASSERT_EQ(r.summaries.size(), 1u);
  const std::string ckpt = (p.dir.path() / "ev" / "evaluator.pt").string();
  ASSERT_TRUE(std::filesystem::exists(ckpt));
  EXPECT_TRUE(std::filesystem::exists(p.dir.path() / "ev" / "loss_curve.png"));
  data::InterXOptions o;
  o.root = p.root;
  o.cache_dir = (p.dir.path() / "cache").string();
  const data::InterXDataset ds = data::load_interx(o);
  TrainedEvaluator trained = load_trained_evaluator(ckpt, registry());
  EXPECT_EQ(trained.frames, 32);
  EXPECT_EQ(trained.step, 400);
  const double after = train_split_r_precision(*trained.evaluator, ds, 32);
  torch::manual_seed(1);
  auto untrained = registry().create_as<Evaluator>(ev, "/evaluator");
  const double before = train_split_r_precision(*untrained, ds, 32);
  EXPECT_GT(after, 0.35) << "untrained " << before;  // chance: 1/8 (measured: 0.48 after, 0.125 before)
  EXPECT_GT(after, before + 0.2);
  // The first and last logged losses: it went down.
  std::istringstream log(read_text_file(p.dir.path() / "ev" / "train_log.jsonl"));
  std::string line, first_line, last_line;
  while (std::getline(log, line)) {
    if (first_line.empty()) first_line = line;
    last_line = line;
  }
  EXPECT_LT(json::parse(last_line).at("loss").get<double>(), json::parse(first_line).at("loss").get<double>());
  // Job "evaluate" on the ground truth rows: the reference row is the best-placed, a zero-noise
  // row equals it to the digit, heavy noise and swapped trajectories raise FID.
  const json evaluate = {
      {"name", "table1"}, {"seed", 2}, {"job", "evaluate"}, {"output_dir", (p.dir.path() / "table").string()}, {"data", p.data()},
      {"evaluators", {{{"name", "full"}, {"checkpoint", ckpt}}}},
      {"methods", {{{"name", "GT"}, {"type", "ground_truth"}},
                   {{"name", "GT+0"}, {"type", "ground_truth"}, {"perturbation", "noise"}, {"scale", 0.0}},
                   {{"name", "GT+noise"}, {"type", "ground_truth"}, {"perturbation", "noise"}, {"scale", 1.0}},
                   {{"name", "swapped"}, {"type", "ground_truth"}, {"perturbation", "swap_trajectories"}},
                   {{"name", "elsewhere"}, {"type", "ground_truth"}, {"perturbation", "move_and_turn"}}}},
      {"protocol", {{"batch_size", 4}, {"replications", 5}, {"diversity_pairs", 20}}}};
  run_experiment(p.write("table1.json", evaluate), registry(), {});
  const json results = read_json_file(p.dir.path() / "table" / "results.json").at("results");
  EXPECT_EQ(results.at("GT").dump(), results.at("GT+0").dump());
  // Every set is put in one frame before the evaluator sees it: moving and turning each motion in
  // the room changes no number (beyond float rounding).
  for (const auto& [metric, value] : results.at("GT").at("full").items()) {
    const json& moved = results.at("elsewhere").at("full").at(metric).at("values");
    for (size_t r = 0; r < moved.size(); ++r) {
      EXPECT_NEAR(moved[r].get<double>(), value.at("values")[r].get<double>(), 1e-4 * (1 + std::abs(value.at("values")[r].get<double>()))) << metric;
    }
  }
  // Motion statistics beside the data's: the ground truth moves like the data (other crops of the
  // same sequences), noise on the representation shakes it (acceleration up several times), and
  // moving the sets in the room changes none of it (beyond the rounding that third differences of
  // float32 positions amplify).
  auto statistic = [&](const std::string& row, const std::string& key) { return results.at(row).at("motion").at(key).at("mean").get<double>(); };
  const double data_speed = statistic("Data (real crops)", "mean_speed_m_per_s");
  EXPECT_NEAR(statistic("GT", "mean_speed_m_per_s"), data_speed, 0.3 * data_speed);
  EXPECT_GT(statistic("GT+noise", "mean_acceleration_m_per_s2"), 3 * statistic("GT", "mean_acceleration_m_per_s2"));
  for (const std::string& key : motion::statistics_keys()) {
    EXPECT_NEAR(statistic("elsewhere", key), statistic("GT", key), 1e-6 + 1e-4 * statistic("GT", key)) << key;
  }
  const json per_action = read_json_file(p.dir.path() / "table" / "results.json").at("motion_per_action");
  int64_t motions = 0;
  for (const auto& [action, stats] : per_action.at("GT").items()) motions += stats.at("motions").get<int64_t>();
  EXPECT_EQ(motions, 5 * read_json_file(p.dir.path() / "table" / "results.json").at("sequences").get<int64_t>());  // every motion of every replication
  EXPECT_TRUE(std::filesystem::exists(p.dir.path() / "table" / "motion_statistics" / "mean_speed_m_per_s.png"));
  const double gt = results.at("GT").at("full").at("fid").at("mean").get<double>();
  EXPECT_GT(results.at("GT+noise").at("full").at("fid").at("mean").get<double>(), gt);
  EXPECT_GT(results.at("GT").at("full").at("fid").at("ci95").get<double>(), 0.0);  // fresh crops per replication
  const std::string md = read_text_file(p.dir.path() / "table" / "table.md");
  EXPECT_NE(md.find("| GT+noise |"), std::string::npos) << md;
  EXPECT_NE(md.find("R-Prec. Top-1"), std::string::npos) << md;
  EXPECT_NE(md.find("## Motion statistics"), std::string::npos) << md;
  EXPECT_NE(md.find("| Data (real crops) |"), std::string::npos) << md;
  const std::string csv = read_text_file(p.dir.path() / "table" / "table.csv");
  EXPECT_NE(csv.find("\"swapped\",full,fid,"), std::string::npos) << csv;
  EXPECT_TRUE(std::filesystem::exists(p.dir.path() / "table" / "config.resolved.json"));

  // protocol.min_sequence_frames keeps only the test sequences at least that long (here the
  // median length, so some are left out), and says so; longer than all of them is a clear error.
  std::vector<int64_t> lengths;
  for (const auto& s : ds.splits.at("test").sequences) lengths.push_back(s.motion.size(0));
  std::sort(lengths.begin(), lengths.end());
  const int64_t median = lengths[lengths.size() / 2];
  const auto long_enough = std::count_if(lengths.begin(), lengths.end(), [&](int64_t n) { return n >= median; });
  ASSERT_LT(long_enough, static_cast<int64_t>(lengths.size()));
  json only_long = evaluate;
  only_long["output_dir"] = (p.dir.path() / "long").string();
  only_long["methods"] = {{{"name", "GT"}, {"type", "ground_truth"}}};
  only_long["protocol"] = {{"batch_size", 4}, {"replications", 2}, {"diversity_pairs", 20}, {"frames", 16}, {"min_sequence_frames", median}};
  run_experiment(p.write("long.json", only_long), registry(), {});
  EXPECT_EQ(read_json_file(p.dir.path() / "long" / "results.json").at("sequences").get<int64_t>(), long_enough);
  EXPECT_NE(read_text_file(p.dir.path() / "long" / "table.md").find("(those of at least " + std::to_string(median) + " frames)"), std::string::npos);
  only_long["protocol"]["min_sequence_frames"] = lengths.back() + 1;
  try {
    run_experiment(p.write("too_long.json", only_long), registry(), {});
    ADD_FAILURE() << "no error for min_sequence_frames beyond every sequence";
  } catch (const DataError& err) {
    EXPECT_NE(std::string(err.what()).find("protocol.min_sequence_frames"), std::string::npos) << err.what();
  }
}

TEST(EvaluatorTraining, BadExperimentsFailBeforeAnythingRuns) {
  Protocol p;
  const std::string not_yet_read = p.dir.write("evaluator.pt", "checked when the job runs").string();
  const json base = {{"name", "e"}, {"seed", 1}, {"job", "evaluate"}, {"output_dir", (p.dir.path() / "x").string()}, {"data", p.data()},
                     {"evaluators", {{{"name", "full"}, {"checkpoint", not_yet_read}}}},
                     {"methods", {{{"name", "GT"}, {"type", "ground_truth"}}}}};
  auto fails_with = [&](const json& e, const std::string& what) {
    try {
      run_experiment(p.write("bad.json", e), registry(), {});
      ADD_FAILURE() << "no error for " << what;
    } catch (const ConfigError& err) {
      EXPECT_NE(std::string(err.what()).find(what), std::string::npos) << err.what();
    }
  };
  json e = base;
  e["evaluators"][0]["checkpoint"] = (p.dir.path() / "missing.pt").string();
  fails_with(e, "no evaluator checkpoint");
  e = base;
  e["methods"][0]["perturbation"] = "blur";
  fails_with(e, "/methods/0/perturbation");
  e = base;
  e["methods"] = {{{"name", "M"}, {"type", "checkpoint"}, {"checkpoint", "nope.pt"}}};
  fails_with(e, "no checkpoint at nope.pt");
  e = base;
  e["methods"][0]["name"] = "Data (real crops)";
  fails_with(e, "motion statistics' data row");
  e = base;
  e["protocol"] = {{"replication", 3}};
  fails_with(e, "did you mean 'replications'");
  EXPECT_FALSE(std::filesystem::exists(p.dir.path() / "x" / "results.json"));
}

}  // namespace
}  // namespace interact2ar
