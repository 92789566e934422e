// What a denoiser's output stands for (diffusion/prediction.h): a network that outputs the true
// velocity v = sqrt(ab) eps - sqrt(1 - ab) x0, written out here from the schedule's alpha_bar,
// must come back as the true x0, at every noise level and in fp32 whatever the network's dtype.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <cmath>

#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/diffusion/prediction.h"
#include "interact2ar/errors.h"

namespace interact2ar::diffusion {
namespace {

// Returns a fixed output for every call; counts what is asked of it.
class FixedOutput final : public interact2ar::Denoiser {
 public:
  explicit FixedOutput(at::Tensor output) : output_(std::move(output)) {}
  at::Tensor forward(const DenoiserInput&) override { return output_; }
  torch::nn::Module& module() override { return module_; }
  int64_t features() const override { return 5; }
  int64_t condition_dims() const override { return 3; }
  std::shared_ptr<const MemoryCache> cache_memory(const DenoiserInput&) override {
    ++caches;
    return std::make_shared<MemoryCache>();
  }
  int caches = 0;

 private:
  at::Tensor output_;
  torch::nn::Module module_;
};

struct Noised {
  DenoiserInput input;
  at::Tensor x0, v;
};

// x_t and the true v for steps `ts`, one sample each, from alpha_bar written out per sample.
Noised noised(const std::vector<int64_t>& ts) {
  torch::manual_seed(3);
  const CosineSchedule schedule;
  const int64_t B = static_cast<int64_t>(ts.size());
  Noised n;
  n.x0 = torch::randn({B, 4, 2, 5});
  const at::Tensor eps = torch::randn({B, 4, 2, 5});
  n.input.x_t = torch::empty_like(n.x0);
  n.v = torch::empty_like(n.x0);
  for (int64_t b = 0; b < B; ++b) {
    const double a = std::sqrt(schedule.alpha_bar(ts[static_cast<size_t>(b)])), s = std::sqrt(1 - schedule.alpha_bar(ts[static_cast<size_t>(b)]));
    n.input.x_t[b] = a * n.x0[b] + s * eps[b];
    n.v[b] = a * eps[b] - s * n.x0[b];
  }
  n.input.timesteps = torch::tensor(ts, torch::kLong);
  return n;
}

TEST(Prediction, TheTrueVelocityGivesBackTheCleanMotionAtEveryNoiseLevel) {
  const Noised n = noised({0, 1, 250, 500, 900, 999});
  auto x0 = as_x0_predictor(std::make_unique<FixedOutput>(n.v), Prediction::kV);
  EXPECT_TRUE(torch::allclose(x0->forward(n.input), n.x0, 1e-4, 1e-5));
  // Read as x0 itself, the same output is the velocity, not the motion.
  auto plain = as_x0_predictor(std::make_unique<FixedOutput>(n.v), Prediction::kX0);
  EXPECT_FALSE(torch::allclose(plain->forward(n.input), n.x0, 1e-2, 1e-2));
}

TEST(Prediction, AtLowNoiseTheInputCarriesTheMotionWhateverTheNetworkSays) {
  // The point of v: at t = 0 an arbitrary output moves x0 less than a millimetre-scale step of
  // the normalised representation away from x_t (sqrt(1 - ab(0)) is about 0.006).
  const Noised n = noised({0, 999});
  auto x0 = as_x0_predictor(std::make_unique<FixedOutput>(torch::randn_like(n.x0)), Prediction::kV);
  const at::Tensor out = x0->forward(n.input);
  EXPECT_LT((out[0] - n.input.x_t[0]).abs().max().item<double>(), 0.05);
  EXPECT_GT((out[1] - n.input.x_t[1]).abs().max().item<double>(), 0.5);  // at t = 999 the output is x0
}

TEST(Prediction, Bf16OutputComesBackInTheInputsDtype) {
  const Noised n = noised({300});
  auto x0 = as_x0_predictor(std::make_unique<FixedOutput>(n.v.to(torch::kBFloat16)), Prediction::kV);
  const at::Tensor out = x0->forward(n.input);
  EXPECT_EQ(out.scalar_type(), torch::kFloat);
  EXPECT_TRUE(torch::allclose(out, n.x0, 2e-2, 2e-2));
}

TEST(Prediction, TheWrapperIsTheNetworkToEverythingButForward) {
  auto network = std::make_unique<FixedOutput>(torch::zeros({1}));
  FixedOutput* raw = network.get();
  auto x0 = as_x0_predictor(std::move(network), Prediction::kV);
  EXPECT_EQ(&x0->module(), &raw->module());  // the parameters a checkpoint saves and loads
  EXPECT_EQ(x0->features(), 5);
  EXPECT_EQ(x0->condition_dims(), 3);
  EXPECT_NE(x0->cache_memory(DenoiserInput{}), nullptr);
  EXPECT_EQ(raw->caches, 1);
  auto same = std::make_unique<FixedOutput>(torch::zeros({1}));
  FixedOutput* same_raw = same.get();
  EXPECT_EQ(as_x0_predictor(std::move(same), Prediction::kX0).get(), same_raw);
}

TEST(Prediction, NamesParseAndAnUnknownOneIsAConfigErrorNamingItsPath) {
  for (const std::string& name : prediction_names()) EXPECT_EQ(to_string(parse_prediction(name, "/p")), name);
  try {
    (void)parse_prediction("eps", "/model/prediction");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/model/prediction"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("\"eps\""), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace interact2ar::diffusion
