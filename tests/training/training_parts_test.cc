// The training loop's parts (training/*.h), each against what it must do.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <atomic>
#include <csignal>
#include <set>

#include "interact2ar/data/interx.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/training/diffusion_batch.h"
#include "interact2ar/training/diffusion_step.h"
#include "interact2ar/training/interrupt_guard.h"
#include "interact2ar/training/moving_average.h"
#include "interact2ar/training/shards.h"

namespace interact2ar::training {
namespace {

extern "C" void marker_handler(int) {}

void (*installed_handler())(int) {
  void (*current)(int) = std::signal(SIGINT, SIG_DFL);
  std::signal(SIGINT, current);
  return current;
}

TEST(InterruptGuard, CatchesSigintAndRestoresTheHandlerOnEveryWayOut) {
  std::signal(SIGINT, marker_handler);
  {
    const InterruptGuard guard;
    EXPECT_FALSE(guard.requested());
    EXPECT_NE(installed_handler(), &marker_handler);
    std::raise(SIGINT);  // would end the test process without the guard's handler
    EXPECT_TRUE(guard.requested());
  }
  EXPECT_EQ(installed_handler(), &marker_handler);
  try {
    const InterruptGuard guard;
    throw DataError("a shard failed");
  } catch (const DataError&) {
  }
  EXPECT_EQ(installed_handler(), &marker_handler);
  {
    const InterruptGuard fresh;  // the flag is per guard: a new one starts clear
    EXPECT_FALSE(fresh.requested());
  }
  std::signal(SIGINT, SIG_DFL);
}

TEST(MovingAverage, FollowsTrainableParametersAndKeepsFrozenOnes) {
  torch::Tensor trained = torch::zeros({2}).set_requires_grad(true);
  torch::Tensor frozen = torch::zeros({2});
  MovingAverage ema({trained, frozen}, 0.9);
  {
    torch::NoGradGuard no_grad;
    trained.fill_(1.0);
    frozen.fill_(5.0);
  }
  ema.update();
  EXPECT_TRUE(ema.averages()[0].allclose(torch::full({2}, 0.1)));  // 0.9 × 0 + 0.1 × 1
  EXPECT_TRUE(ema.averages()[1].equal(torch::zeros({2})));
  ema.update();
  EXPECT_TRUE(ema.averages()[0].allclose(torch::full({2}, 0.19)));  // 0.9 × 0.1 + 0.1 × 1
  EXPECT_THROW(MovingAverage({trained}, 1.5), ConfigError);
}

TEST(Shards, RowsCoverTheBatchInSlicesThatDifferByAtMostOne) {
  const ShardRows expected[] = {{0, 2}, {2, 2}, {4, 3}};  // 7 rows in 3: k·7/3 = 0, 2, 4
  for (int64_t k = 0; k < 3; ++k) {
    EXPECT_EQ(shard_rows(7, 3, k).begin, expected[k].begin) << k;
    EXPECT_EQ(shard_rows(7, 3, k).count, expected[k].count) << k;
  }
  EXPECT_EQ(shard_rows(5, 1, 0).count, 5);
  EXPECT_THROW(shard_rows(5, 2, 2), ConfigError);
}

TEST(Shards, EveryShardRunsOnceAndTheFirstErrorComesBackAfterAllJoined) {
  std::atomic<int> ran{0};
  std::set<int64_t> seen;
  std::mutex m;
  run_shards(3, [&](int64_t k) {
    ++ran;
    std::lock_guard<std::mutex> lock(m);
    seen.insert(k);
  });
  EXPECT_EQ(ran.load(), 3);
  EXPECT_EQ(seen, (std::set<int64_t>{0, 1, 2}));
  ran = 0;
  EXPECT_THROW(run_shards(3, [&](int64_t k) {
                 ++ran;
                 if (k == 1) throw DataError("shard 1");
               }),
               DataError);
  EXPECT_EQ(ran.load(), 3);
}

TEST(SequencePicker, EpochsUseEverySequenceAtMostOnceAndAResumedPickerContinues) {
  at::Generator gen = at::detail::createCPUGenerator(1);
  SequencePicker picker(10, 3, 3, 42, "test/epoch/");  // 3 batches of 3: one sequence sits out
  std::set<int64_t> epoch;
  for (int64_t step = 0; step < 3; ++step) {
    const at::Tensor pick = picker.pick(step, gen);
    for (int64_t i = 0; i < 3; ++i) epoch.insert(pick[i].item<int64_t>());
  }
  EXPECT_EQ(epoch.size(), 9u);
  const at::Tensor continued = picker.pick(4, gen);
  SequencePicker resumed(10, 3, 3, 42, "test/epoch/");
  EXPECT_TRUE(resumed.pick(4, gen).equal(continued));
  SequencePicker other_seed(10, 3, 3, 43, "test/epoch/");
  EXPECT_FALSE(other_seed.pick(4, gen).equal(continued));
}

// Sequences of known content: person p of sequence i at frame t has every feature equal to
// 100 i + 10 p + t, so a crop shows where it came from.
std::vector<data::MotionSequence> labelled_sequences(const std::vector<int64_t>& lengths) {
  std::vector<data::MotionSequence> out;
  for (size_t i = 0; i < lengths.size(); ++i) {
    data::MotionSequence s;
    s.id = "seq" + std::to_string(i);
    s.texts = {"text a of " + s.id, "text b of " + s.id};
    const at::Tensor t = torch::arange(lengths[i], torch::kFloat).view({-1, 1, 1});
    const at::Tensor p = torch::tensor({0.0f, 10.0f}).view({1, 2, 1});
    s.motion = (t + p + 100.0f * static_cast<float>(i)).expand({lengths[i], 2, motion::kFeatures}).contiguous();
    out.push_back(std::move(s));
  }
  return out;
}

TEST(DiffusionBatchSampler, CropsArePaddedAndMaskedAndCarryTheirOwnTexts) {
  const auto train = labelled_sequences({20, 8});
  DiffusionBatchOptions o;
  o.crop_frames = 12;
  o.canonical_crops = false;  // keep the labels readable
  o.condition_dropout = 0.5;
  const diffusion::CosineSchedule schedule;
  const DiffusionBatchSampler sampler(train, o, torch::zeros({motion::kFeatures}), torch::ones({motion::kFeatures}), schedule, nullptr);
  at::Generator gen = at::detail::createCPUGenerator(3);
  const DiffusionBatch batch = sampler.draw(torch::tensor({0, 1}, torch::kLong), gen);
  ASSERT_EQ(batch.x0.sizes(), (at::IntArrayRef{2, 12, 2, motion::kFeatures}));
  EXPECT_EQ(batch.valid[0].sum().item<int64_t>(), 12);
  EXPECT_EQ(batch.valid[1].sum().item<int64_t>(), 8);  // the short sequence, padded
  EXPECT_TRUE(batch.x0[1].narrow(0, 8, 4).eq(0).all().item<bool>());
  // Row 0 is 12 consecutive frames of sequence 0; person 2 is 10 above person 1.
  const at::Tensor first = batch.x0[0].select(1, 0).select(1, 0);
  EXPECT_TRUE((first.narrow(0, 1, 11) - first.narrow(0, 0, 11)).eq(1).all().item<bool>());
  EXPECT_LT(first[0].item<float>(), 100.0f);
  EXPECT_TRUE((batch.x0[0].select(1, 1) - batch.x0[0].select(1, 0)).eq(10).all().item<bool>());
  EXPECT_TRUE(batch.texts[0] == train[0].texts[0] || batch.texts[0] == train[0].texts[1]);
  EXPECT_TRUE(batch.texts[1] == train[1].texts[0] || batch.texts[1] == train[1].texts[1]);
  EXPECT_EQ(batch.timesteps.sizes(), (at::IntArrayRef{2}));
  EXPECT_FALSE(batch.memory.defined());
  EXPECT_FALSE(batch.seam_frame.defined());
  // The same generator state draws the same batch.
  at::Generator again = at::detail::createCPUGenerator(3);
  const DiffusionBatch repeat = sampler.draw(torch::tensor({0, 1}, torch::kLong), again);
  EXPECT_TRUE(repeat.x_t.equal(batch.x_t));
  EXPECT_TRUE(repeat.keep_condition.equal(batch.keep_condition));
}

// The three frames before a window, as a memory plugin would pick them.
class LastThreeFrames : public MemoryStrategy {
 public:
  std::vector<int64_t> offsets() const override { return {-3, -2, -1}; }
};

// max_timestep: every step is drawn below it; without it the draws cover the schedule.
TEST(DiffusionBatchSampler, MaxTimestepBoundsTheDrawnSteps) {
  const auto train = labelled_sequences({40});
  DiffusionBatchOptions o;
  o.crop_frames = 8;
  const diffusion::CosineSchedule schedule;
  const at::Tensor mean = torch::zeros({motion::kFeatures}), std = torch::ones({motion::kFeatures});
  const at::Tensor rows = torch::zeros({256}, torch::kLong);
  at::Generator g1 = at::detail::createCPUGenerator(2), g2 = at::detail::createCPUGenerator(2);
  const DiffusionBatch all = DiffusionBatchSampler(train, o, mean, std, schedule, nullptr).draw(rows, g1);
  EXPECT_GT(all.timesteps.max().item<int64_t>(), 900);
  o.max_timestep = 10;
  const DiffusionBatch low = DiffusionBatchSampler(train, o, mean, std, schedule, nullptr).draw(rows, g2);
  EXPECT_LT(low.timesteps.max().item<int64_t>(), 10);
  EXPECT_GT(low.timesteps.max().item<int64_t>(), 0);
  EXPECT_TRUE(low.x_t.equal(schedule.add_noise(low.x0, low.timesteps, low.noise)));
}

// memory_noise: the history that memory and seam term see gets Gaussian noise of that std; the
// window (the target) stays clean, and without it the memory is the ground truth exactly.
TEST(DiffusionBatchSampler, MemoryNoiseBlursTheHistoryNotTheWindow) {
  const auto train = labelled_sequences({40});
  DiffusionBatchOptions o;
  o.window_frames = 5;
  o.canonical_crops = false;
  o.memory_dropout = 0;
  const LastThreeFrames memory;
  const diffusion::CosineSchedule schedule;
  const at::Tensor mean = torch::zeros({motion::kFeatures}), std = torch::ones({motion::kFeatures});
  const DiffusionBatchSampler clean(train, o, mean, std, schedule, &memory);
  o.memory_noise = 0.5;
  const DiffusionBatchSampler noisy(train, o, mean, std, schedule, &memory);
  const at::Tensor rows = torch::zeros({16}, torch::kLong);
  at::Generator g1 = at::detail::createCPUGenerator(5), g2 = at::detail::createCPUGenerator(5);
  const DiffusionBatch a = clean.draw(rows, g1), b = noisy.draw(rows, g2);
  // Row 0 draws its start before any noise: the same window, clean in both.
  ASSERT_TRUE(a.memory_valid[0].all().item<bool>()) << "seed 5 should start row 0 after frame 3";
  EXPECT_TRUE(a.x0[0].equal(b.x0[0]));
  // Clean memory: frame start-1 is one below the window's first frame (labels count frames).
  EXPECT_TRUE((a.x0[0][0] - a.memory[0][2]).eq(1).all().item<bool>());
  EXPECT_TRUE(a.seam_frame[0].equal(a.memory[0][2]));
  const at::Tensor difference = b.memory[0] - a.memory[0];
  EXPECT_NEAR(difference.std().item<double>(), 0.5, 0.05);
  EXPECT_NEAR(difference.mean().item<double>(), 0.0, 0.05);
  EXPECT_TRUE(b.seam_frame[0].equal(b.memory[0][2]));  // the seam term sees the same blurred frame
}

// seam_given_frames: a window with history has its first frames clean in x_t (the rest noised);
// a window at the sequence's start has none, as the first window at sampling has none.
TEST(DiffusionBatchSampler, GivenFramesAreCleanInTheInputOfWindowsWithHistoryOnly) {
  const auto train = labelled_sequences({12});
  DiffusionBatchOptions o;
  o.window_frames = 5;
  o.canonical_crops = false;
  o.seam_given_frames = 3;
  o.seam_given_probability = 1.0;
  const diffusion::CosineSchedule schedule;
  const at::Tensor mean = torch::zeros({motion::kFeatures}), std = torch::ones({motion::kFeatures});
  const DiffusionBatchSampler sampler(train, o, mean, std, schedule, nullptr);
  at::Generator gen = at::detail::createCPUGenerator(2);
  const DiffusionBatch batch = sampler.draw(torch::zeros({64}, torch::kLong), gen);
  int64_t with_history = 0, at_start = 0;
  for (int64_t b = 0; b < 64; ++b) {
    const bool starts_sequence = batch.x0[b][0][0][0].item<float>() == 0.0f;  // labels count frames
    const at::Tensor given = batch.given[b];
    if (starts_sequence) {
      ++at_start;
      EXPECT_FALSE(given.any().item<bool>()) << b;
      continue;
    }
    ++with_history;
    EXPECT_TRUE(given.narrow(0, 0, 3).all().item<bool>()) << b;
    EXPECT_FALSE(given.narrow(0, 3, 2).any().item<bool>()) << b;
    EXPECT_TRUE(batch.x_t[b].narrow(0, 0, 3).equal(batch.x0[b].narrow(0, 0, 3))) << b;
    EXPECT_FALSE(batch.x_t[b].narrow(0, 3, 2).equal(batch.x0[b].narrow(0, 3, 2))) << b;
  }
  EXPECT_GT(with_history, 40);
  EXPECT_GT(at_start, 0) << "seed 2 should draw some windows at frame 0 (1 in 8)";
  // Probability 0: nothing given, every frame noised.
  o.seam_given_probability = 0.0;
  const DiffusionBatchSampler never(train, o, mean, std, schedule, nullptr);
  const DiffusionBatch none = never.draw(torch::zeros({16}, torch::kLong), gen);
  EXPECT_FALSE(none.given.any().item<bool>());
  // As many given frames as the window is refused.
  o.seam_given_frames = 5;
  EXPECT_THROW(DiffusionBatchSampler(train, o, mean, std, schedule, nullptr), ConfigError);
}

// x0 = a * x_t, plus `bump` on the first three frames of every row: what the model predicts for
// frames it was handed.
class ScaledDenoiser : public Denoiser {
 public:
  explicit ScaledDenoiser(double bump) : bump_(bump) { a_ = module_.register_parameter("a", torch::full({1}, 0.5)); }
  at::Tensor forward(const DenoiserInput& in) override {
    at::Tensor out = in.x_t * a_;
    if (bump_ != 0) out = out + torch::zeros({1, in.x_t.size(1), 1, 1}).index_fill_(1, torch::arange(3), bump_);
    return out;
  }
  torch::nn::Module& module() override { return module_; }
  int64_t features() const override { return motion::kFeatures; }
  int64_t condition_dims() const override { return 1; }
  at::Tensor gradient() const { return a_.grad(); }

 private:
  torch::nn::Module module_;
  at::Tensor a_;
  double bump_;
};

// Frames given clean count as predicted exactly: what the model says for them changes nothing,
// and without given frames the same prediction does.
TEST(DiffusionForwardBackward, GivenFramesCountAsPredictedExactly) {
  torch::manual_seed(4);
  DiffusionBatch batch;
  const int64_t B = 2, T = 6, P = 2, D = motion::kFeatures;
  batch.x0 = torch::randn({B, T, P, D}) * 0.3;
  batch.x_t = torch::randn({B, T, P, D});
  batch.noise = torch::randn({B, T, P, D});
  batch.valid = torch::ones({B, T}, torch::kBool);
  batch.timesteps = torch::tensor({10, 500}, torch::kLong);
  batch.keep_condition = torch::ones({B}, torch::kBool);
  batch.texts = {"a", "b"};
  batch.given = torch::zeros({B, T}, torch::kBool);
  batch.given.narrow(1, 0, 3).fill_(true);
  const std::unordered_map<std::string, at::Tensor> condition = {{"a", torch::zeros({1})}, {"b", torch::ones({1})}};
  DiffusionStepOptions options;
  options.mean = torch::zeros({D});
  options.std = torch::ones({D});
  const auto loss_of = [&](double bump, const DiffusionBatch& b) {
    ScaledDenoiser denoiser(bump);
    DiffusionStepModel model;
    model.denoiser = &denoiser;
    model.frozen_condition = &condition;
    const double total = diffusion_forward_backward(b, model, options).total.item<double>();
    EXPECT_TRUE(denoiser.gradient().defined() && denoiser.gradient().abs().item<double>() > 0);  // the new frames still train it
    return total;
  };
  EXPECT_DOUBLE_EQ(loss_of(0.0, batch), loss_of(5.0, batch));
  DiffusionBatch plain = batch;
  plain.given = at::Tensor();
  EXPECT_GT(loss_of(5.0, plain), loss_of(0.0, plain) + 1.0);
}

TEST(DiffusionBatchSampler, RefusesSequencesWithDifferentPeople) {
  auto train = labelled_sequences({10, 10});
  train[1].motion = train[1].motion.narrow(1, 0, 1).contiguous();
  const diffusion::CosineSchedule schedule;
  EXPECT_THROW(DiffusionBatchSampler(train, {}, torch::zeros({motion::kFeatures}), torch::ones({motion::kFeatures}), schedule, nullptr),
               DataError);
}

}  // namespace
}  // namespace interact2ar::training
