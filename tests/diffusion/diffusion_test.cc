// The cosine schedule, noising, and DDIM with guidance: checked against closed forms and
// against data whose optimal x0 predictor is known (a Gaussian), not against themselves.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <atomic>
#include <cmath>

#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/paired_calls.h"

namespace interact2ar::diffusion {
namespace {

TEST(Diffusion, CosineScheduleGoesFromCleanToNoise) {
  const CosineSchedule s(1000);
  EXPECT_EQ(s.steps(), 1000);
  EXPECT_GT(s.alpha_bar(0), 0.9999);
  EXPECT_LT(s.alpha_bar(999), 1e-4);
  EXPECT_DOUBLE_EQ(s.alpha_bar(-1), 1.0);
  // The closed form away from the clipped end: abar(t) = f(t+1)/f(0).
  const double f0 = std::pow(std::cos(0.008 / 1.008 * M_PI / 2), 2);
  for (int64_t t : {0, 10, 250, 500, 900}) {
    const double ft = std::pow(std::cos(((t + 1) / 1000.0 + 0.008) / 1.008 * M_PI / 2), 2);
    EXPECT_NEAR(s.alpha_bar(t), ft / f0, 1e-9) << t;
  }
  for (int64_t t = 1; t < 1000; ++t) {
    EXPECT_LT(s.alpha_bar(t), s.alpha_bar(t - 1));
    EXPECT_LE(s.beta(t), 0.999);
  }
  EXPECT_THROW(s.alpha_bar(1000), DataError);
  EXPECT_THROW(CosineSchedule(0), ConfigError);
}

TEST(Diffusion, AddNoiseAndImpliedNoiseAreInverse) {
  const CosineSchedule s;
  at::Generator g = at::detail::createCPUGenerator(1);
  const at::Tensor x0 = at::randn({4, 30, 2, 315}, g), noise = at::randn({4, 30, 2, 315}, g);
  const at::Tensor t = at::tensor({0, 100, 500, 999}, at::kLong);
  const at::Tensor xt = s.add_noise(x0, t, noise);
  EXPECT_TRUE(at::allclose(s.implied_noise(xt, x0, t), noise, 1e-3, 1e-3));
  // Per sample: sample 2 is sqrt(abar(500)) x0 + sqrt(1 - abar(500)) noise.
  const double ab = s.alpha_bar(500);
  EXPECT_TRUE(at::allclose(xt[2], std::sqrt(ab) * x0[2] + std::sqrt(1 - ab) * noise[2], 1e-5, 1e-5));
}

TEST(Diffusion, DdimTimestepsSpanTheScheduleDownToZero) {
  EXPECT_EQ(ddim_timesteps(1000, 1), std::vector<int64_t>{999});
  EXPECT_EQ(ddim_timesteps(1000, 2), (std::vector<int64_t>{999, 0}));
  const auto ten = ddim_timesteps(1000, 10);
  ASSERT_EQ(ten.size(), 10u);
  EXPECT_EQ(ten.front(), 999);
  EXPECT_EQ(ten.back(), 0);
  for (size_t i = 1; i < ten.size(); ++i) EXPECT_LT(ten[i], ten[i - 1]);
  EXPECT_THROW(ddim_timesteps(1000, 0), ConfigError);
  EXPECT_THROW(ddim_timesteps(1000, 1001), ConfigError);
}

TEST(Diffusion, DdimWithAnExactDenoiserReturnsItsTarget) {
  const CosineSchedule s;
  const at::Tensor target = at::linspace(-2, 2, 2 * 5 * 3).view({2, 5, 3});
  for (int64_t steps : {1, 10, 50}) {
    at::Generator g = at::detail::createCPUGenerator(3);
    DdimOptions o;
    o.steps = steps;
    const at::Tensor out = ddim_sample(s, [&](const at::Tensor&, const at::Tensor&, const at::Tensor&) { return target; }, {2, 5, 3}, o, g);
    EXPECT_TRUE(at::allclose(out, target, 1e-5, 1e-5)) << steps;
  }
}

// Data x ~ N(mu, sd^2) per coordinate: the optimal x0 predictor is the posterior mean
// E[x0 | x_t] = mu + sqrt(ab) sd^2 (x_t - sqrt(ab) mu) / (ab sd^2 + 1 - ab). DDIM from it must
// reproduce the data distribution.
TEST(Diffusion, DdimSamplesTheDataDistributionWithTheOptimalDenoiser) {
  const CosineSchedule s;
  const double mu = 1.5, sd = 0.4;
  const Denoiser optimal = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor&) {
    const at::Tensor ab = at::tensor(s.alpha_bars(), at::kDouble).index_select(0, t).to(at::kFloat).view({-1, 1});
    return mu + ab.sqrt() * (sd * sd) * (x - ab.sqrt() * mu) / (ab * (sd * sd) + 1 - ab);
  };
  // Deterministic DDIM at 50 steps; eta = 1 (DDPM-like) needs fine steps to keep the variance.
  for (const auto& [eta, steps] : {std::pair<double, int64_t>{0.0, 50}, {1.0, 1000}}) {
    at::Generator g = at::detail::createCPUGenerator(11);
    DdimOptions o;
    o.steps = steps;
    o.eta = eta;
    const at::Tensor x = ddim_sample(s, optimal, {4000, 8}, o, g);
    EXPECT_NEAR(x.mean().item<double>(), mu, 0.02) << "eta " << eta;
    EXPECT_NEAR(x.std().item<double>(), sd, 0.02) << "eta " << eta;
  }
}

TEST(Diffusion, GuidanceIsOneBatchedCallPerStepMixingConditionalAndUnconditional) {
  const CosineSchedule s;
  int calls = 0;
  const Denoiser d = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    ++calls;
    EXPECT_EQ(x.size(0), 6);
    EXPECT_EQ(t.size(0), 6);
    EXPECT_EQ(keep.sum().item<int64_t>(), 3);  // first half conditional
    EXPECT_TRUE(keep[0].item<bool>());
    EXPECT_FALSE(keep[5].item<bool>());
    // conditional predicts 1, unconditional 0.
    return keep.to(at::kFloat).view({-1, 1}).expand({x.size(0), x.size(1)}).clone();
  };
  at::Generator g = at::detail::createCPUGenerator(5);
  DdimOptions o;
  o.steps = 7;
  o.guidance = 2.5;
  const at::Tensor out = ddim_sample(s, d, {3, 4}, o, g);
  EXPECT_EQ(calls, 7);
  EXPECT_TRUE(at::allclose(out, at::full({3, 4}, 2.5f), 1e-5, 1e-5));  // 0 + 2.5 * (1 - 0)
}

// Paired halves: two calls of B rows per step, the conditional one and the unconditional one, and
// the same samples as one doubled batch (a denoiser whose rows depend on x, t and the condition).
TEST(Diffusion, PairedHalvesAreTwoCallsOfTheBatchWithTheDoubledBatchsSamples) {
  const CosineSchedule s;
  const at::Tensor w = at::randn({4, 4}) * 0.3;
  std::atomic<int> calls{0}, conditional{0};
  const Denoiser d = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    ++calls;
    if (x.size(0) == 3 && keep.all().item<bool>()) ++conditional;
    const at::Tensor c = keep.to(at::kFloat).view({-1, 1}) + 0.001 * t.to(at::kFloat).view({-1, 1});
    return at::tanh(x.matmul(w) + c);
  };
  DdimOptions o;
  o.steps = 7;
  o.guidance = 2.5;
  EXPECT_EQ(denoiser_batch(o, 3), 6);
  at::Generator g1 = at::detail::createCPUGenerator(5);
  const at::Tensor batched = ddim_sample(s, d, {3, 4}, o, g1);
  EXPECT_EQ(calls.exchange(0), 7);
  o.halves = std::make_shared<PairedCalls>(2);
  ASSERT_TRUE(o.halves->parallel());
  EXPECT_EQ(denoiser_batch(o, 3), 3);
  at::Generator g2 = at::detail::createCPUGenerator(5);
  const at::Tensor paired = ddim_sample(s, d, {3, 4}, o, g2);
  EXPECT_EQ(calls.load(), 14);
  EXPECT_EQ(conditional.load(), 7);
  EXPECT_TRUE(at::allclose(paired, batched, 1e-6, 1e-6));
  o.guidance = 1.0;  // no guidance: one call of B rows, paired or not
  EXPECT_EQ(denoiser_batch(o, 3), 3);
}

TEST(Diffusion, ConstrainImposesKnownValuesOnEveryPrediction) {
  const CosineSchedule s;
  at::Generator g = at::detail::createCPUGenerator(8);
  DdimOptions o;
  o.steps = 10;
  int seen = 0;
  o.constrain = [&](at::Tensor& x0, int64_t step) {
    EXPECT_EQ(step, seen++);
    x0.narrow(1, 0, 2).fill_(7.0f);  // the first two frames are known
  };
  const at::Tensor out = ddim_sample(s, [](const at::Tensor& x, const at::Tensor&, const at::Tensor&) { return at::zeros_like(x); },
                                     {2, 5}, o, g);
  EXPECT_EQ(seen, 10);
  EXPECT_TRUE(at::allclose(out.narrow(1, 0, 2), at::full({2, 2}, 7.0f)));
  EXPECT_TRUE(at::allclose(out.narrow(1, 2, 3), at::zeros({2, 3})));
}

}  // namespace
}  // namespace interact2ar::diffusion
