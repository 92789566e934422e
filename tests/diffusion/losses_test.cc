// Each loss term responds to the error it is about and to nothing else it should ignore:
// padding, feet in the air, people far apart.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>

#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/synth/gait.h"

namespace interact2ar::diffusion {
namespace {

// Two people standing face to face `gap` metres apart, as [1, T, 2, 315].
at::Tensor standing(double gap, int64_t T = 12) {
  const synth::Rig rig;
  std::vector<synth::Pose> a(static_cast<size_t>(T), synth::standing_pose(rig, 0, 0, 0));
  std::vector<synth::Pose> b(static_cast<size_t>(T), synth::standing_pose(rig, 0, gap, 3.14159265));
  return synth::poses_to_motion({a, b}).unsqueeze(0);
}

const at::Tensor kMean = at::zeros({315}), kStd = at::ones({315});

LossTerms losses(const at::Tensor& pred, const at::Tensor& target, const at::Tensor& valid = {}, LossOptions o = {}) {
  return diffusion_losses(pred, target, kMean, kStd, valid, o);
}

TEST(Losses, ZeroForAPerfectPrediction) {
  const at::Tensor x = standing(0.6);
  const LossTerms l = losses(x, x);
  for (const auto& [name, value] : l.terms) EXPECT_NEAR(value.item<double>(), 0.0, 1e-9) << name;
  EXPECT_NEAR(l.total.item<double>(), 0.0, 1e-9);
  EXPECT_EQ(l.terms.size(), 7u);
}

TEST(Losses, TranslationErrorsMoveJointsButNotTheRootOrientation) {
  const at::Tensor x = standing(3.0);
  at::Tensor p = x.clone();
  p.narrow(-1, 0, 3).add_(at::tensor({0.1f, 0.0f, 0.0f}));
  const LossTerms l = losses(p, x);
  EXPECT_NEAR(l.terms.at("joints").item<double>(), 0.01 / 3, 1e-6);  // 10 cm on x, averaged over xyz
  EXPECT_NEAR(l.terms.at("root_orientation").item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(l.terms.at("velocity").item<double>(), 0.0, 1e-9);     // a constant offset has no velocity
  EXPECT_GT(l.terms.at("repr").item<double>(), 0.0);
}

TEST(Losses, SlidingFeetArePenalisedOnlyWhereTheGroundTruthFootIsPlanted) {
  const at::Tensor x = standing(3.0);
  at::Tensor slide = x.clone();
  slide.select(2, 0).narrow(-1, 0, 1).add_(at::arange(12, at::kFloat).view({1, 12, 1}) * 0.02f);  // person 0 glides 0.6 m/s
  EXPECT_GT(losses(slide, x).terms.at("foot_contact").item<double>(), 1e-5);
  // The same glide when the ground truth floats 20 cm up: no contact, no foot term.
  at::Tensor up = x.clone();
  up.narrow(-1, 1, 1).add_(0.2f);
  at::Tensor slide_up = slide.clone();
  slide_up.narrow(-1, 1, 1).add_(0.2f);
  EXPECT_NEAR(losses(slide_up, up).terms.at("foot_contact").item<double>(), 0.0, 1e-12);
  EXPECT_GT(losses(slide_up, up).terms.at("velocity").item<double>(), 1e-5);
}

TEST(Losses, DistanceMapCountsOnlyPairsCloseInTheGroundTruth) {
  LossOptions o;
  o.distance_threshold = 0.5;
  const at::Tensor far = standing(3.0);
  at::Tensor moved = far.clone();
  moved.select(2, 1).narrow(-1, 2, 1).add_(-0.3f);  // person 1 steps 30 cm closer
  EXPECT_NEAR(losses(moved, far, {}, o).terms.at("distance_map").item<double>(), 0.0, 1e-12);
  const at::Tensor close = standing(0.45);
  at::Tensor apart = close.clone();
  apart.select(2, 1).narrow(-1, 2, 1).add_(0.2f);
  EXPECT_GT(losses(apart, close, {}, o).terms.at("distance_map").item<double>(), 1e-3);
}

// Unlike the distance map, the affinity term is not zero at a perfect prediction: it pulls pairs
// that touch in the ground truth towards each other, and ignores pairs that do not touch.
TEST(Losses, JointAffinityPullsTouchingPairsTogetherAndIgnoresTheRest) {
  LossOptions o;
  o.joint_affinity = 1.0;
  const at::Tensor far = standing(3.0);
  at::Tensor nearer = far.clone();
  nearer.select(2, 1).narrow(-1, 2, 1).add_(-1.0f);
  EXPECT_NEAR(losses(nearer, far, {}, o).terms.at("joint_affinity").item<double>(), 0.0, 1e-12);
  const at::Tensor touching = standing(0.2);  // face to face 20 cm apart: some joints within 0.1 m
  const double exact = losses(touching, touching, {}, o).terms.at("joint_affinity").item<double>();
  EXPECT_GT(exact, 1e-4);
  at::Tensor closer = touching.clone();
  closer.select(2, 1).narrow(-1, 2, 1).add_(-0.05f);  // person 1 steps 5 cm in
  const LossTerms l = losses(closer, touching, {}, o);
  EXPECT_LT(l.terms.at("joint_affinity").item<double>(), exact);
  EXPECT_GT(l.terms.at("distance_map").item<double>(), 0.0);  // which the distance map penalises
  // Off by default: the term is reported but not added.
  const LossTerms off = losses(touching, touching);
  EXPECT_NEAR(off.total.item<double>(), 0.0, 1e-9);
  EXPECT_NEAR(off.terms.at("joint_affinity").item<double>(), exact, 1e-9);
}

TEST(Losses, KinematicTermsSkipSamplesNoisedPastTheLimit) {
  const at::Tensor x = standing(3.0);
  const at::Tensor target = at::cat({x, x});
  at::Tensor p = target.clone();
  p.select(0, 0).narrow(-1, 0, 1).add_(0.1f);  // sample 0: 10 cm off on x
  p.select(0, 1).narrow(-1, 0, 1).add_(0.3f);  // sample 1: 30 cm off
  LossOptions o;
  o.kinematic_max_timestep = 500;
  const at::Tensor t = at::tensor({100, 900}, at::kLong);
  const LossTerms both = diffusion_losses(p, target, kMean, kStd, {}, o);  // no timesteps: all count
  const LossTerms low = diffusion_losses(p, target, kMean, kStd, {}, o, t);
  EXPECT_NEAR(both.terms.at("joints").item<double>(), (0.01 + 0.09) / 2 / 3, 1e-6);
  EXPECT_NEAR(low.terms.at("joints").item<double>(), 0.01 / 3, 1e-6);  // only sample 0 (t = 100)
  EXPECT_NEAR(low.terms.at("repr").item<double>(), both.terms.at("repr").item<double>(), 1e-9);
  const LossTerms none = diffusion_losses(p, target, kMean, kStd, {}, o, at::tensor({600, 900}, at::kLong));
  EXPECT_NEAR(none.terms.at("joints").item<double>(), 0.0, 1e-12);
  EXPECT_GT(none.terms.at("repr").item<double>(), 0.0);
  o.kinematic_max_timestep = 1000;  // the default: every step counts
  EXPECT_NEAR(diffusion_losses(p, target, kMean, kStd, {}, o, t).terms.at("joints").item<double>(),
              both.terms.at("joints").item<double>(), 1e-9);
  EXPECT_THROW(diffusion_losses(p, target, kMean, kStd, {}, o, at::tensor({1, 2, 3}, at::kLong)), DataError);
}

// Min-SNR weighting of the representation term: a sample's weight is min(SNR(t), gamma) / its
// mean over the schedule, with SNR = alpha_bar / (1 - alpha_bar) of the cosine schedule computed
// here from its closed form (Nichol & Dhariwal's f): near 0 at the top, gamma / mean at the bottom.
TEST(Losses, MinSnrWeightsTheRepresentationTermByTheStepsSignalToNoise) {
  LossOptions o;
  o.timestep_weighting = "min_snr";
  const at::Tensor all = at::arange(1000, at::kLong);
  const at::Tensor w = timestep_weights(all, o);
  EXPECT_NEAR(w.mean().item<double>(), 1.0, 1e-5);
  auto snr = [](double t) {
    auto f = [](double u) { return std::pow(std::cos((u / 1000.0 + 0.008) / 1.008 * M_PI / 2), 2.0); };
    const double ab = f(t + 1) / f(0);  // alpha_bar after step t (its betas are clipped at 0.999 only at the very end)
    return ab / (1 - ab);
  };
  double mean = 0;
  for (int t = 0; t < 1000; ++t) mean += std::min(snr(t), 5.0) / 1000;
  EXPECT_NEAR(w[500].item<double>(), std::min(snr(500), 5.0) / mean, 1e-3);
  EXPECT_NEAR(w[0].item<double>(), 5.0 / mean, 1e-4);
  EXPECT_LT(w[990].item<double>(), 0.01);
  // The same error weighs less at a high-noise step than at a low one; uniform weighs them alike.
  const at::Tensor x = standing(3.0);
  const at::Tensor target = at::cat({x, x});
  at::Tensor p = target.clone();
  p.select(0, 0).narrow(-1, 0, 1).add_(0.1f);
  const at::Tensor high = at::tensor({900, 100}, at::kLong), low = at::tensor({100, 900}, at::kLong);
  const double at_high = diffusion_losses(p, target, kMean, kStd, {}, o, high).terms.at("repr").item<double>();
  const double at_low = diffusion_losses(p, target, kMean, kStd, {}, o, low).terms.at("repr").item<double>();
  EXPECT_NEAR(at_low / at_high, std::min(snr(100), 5.0) / std::min(snr(900), 5.0), 1e-3 * at_low / at_high);
  o.timestep_weighting = "uniform";
  EXPECT_NEAR(diffusion_losses(p, target, kMean, kStd, {}, o, high).terms.at("repr").item<double>(),
              diffusion_losses(p, target, kMean, kStd, {}, o, low).terms.at("repr").item<double>(), 1e-9);
}

// snr_plus_one on a v model's x0 (x0 = sqrt(ab) x_t - sqrt(1 - ab) v_hat) is the plain MSE on v,
// at any step: the x0 error is sqrt(1 - ab) times the v error, and SNR + 1 = 1 / (1 - ab).
TEST(Losses, SnrPlusOneMakesTheRepresentationTermTheMseOnVelocity) {
  LossOptions o;
  o.timestep_weighting = "snr_plus_one";
  const CosineSchedule schedule;
  const at::Tensor x0 = standing(3.0, 6).repeat({3, 1, 1, 1});
  at::manual_seed(2);
  const at::Tensor eps = at::randn_like(x0), v_hat = at::randn_like(x0);
  const std::vector<int64_t> steps = {0, 400, 990};
  for (size_t k = 0; k < steps.size(); ++k) {
    const at::Tensor t = at::full({3}, steps[k], at::kLong);
    const double a = std::sqrt(schedule.alpha_bar(steps[k])), s = std::sqrt(1 - schedule.alpha_bar(steps[k]));
    const at::Tensor x_t = a * x0 + s * eps, v = a * eps - s * x0;
    const at::Tensor predicted = a * x_t - s * v_hat;
    const double repr = diffusion_losses(predicted, x0, kMean, kStd, {}, o, t).terms.at("repr").item<double>();
    const double v_mse = (v_hat - v).square().mean().item<double>();
    EXPECT_NEAR(repr, v_mse, 1e-3 * v_mse) << "t = " << steps[k];
  }
}

TEST(Losses, PaddingFramesAreIgnoredAndWeightsScaleTerms) {
  const at::Tensor x = standing(0.5);
  at::Tensor valid = at::ones({1, 12}, at::kBool);
  valid.narrow(1, 8, 4).fill_(false);
  at::Tensor p = x.clone();
  p.narrow(1, 8, 4).normal_();  // garbage in the padding
  const LossTerms l = losses(p, x, valid);
  EXPECT_NEAR(l.total.item<double>(), 0.0, 1e-9);
  at::Tensor q = x.clone();
  q.narrow(-1, 0, 3).add_(0.05f);
  LossOptions o;
  const double base = losses(q, x, {}, o).total.item<double>();
  o.joints *= 2;
  const LossTerms doubled = losses(q, x, {}, o);
  EXPECT_NEAR(doubled.total.item<double>() - base, doubled.terms.at("joints").item<double>(), 1e-7);
}

TEST(Losses, DenormalisesForKinematicsAndGradientsAreFinite) {
  const at::Tensor x = standing(0.5);
  const at::Tensor mean = at::rand({315}) * 0.1, std = at::rand({315}) + 0.5;
  const at::Tensor xn = (x - mean) / std;
  at::Tensor p = xn.clone();
  p.narrow(-1, 0, 3).add_(0.1f);
  p.set_requires_grad(true);
  const LossTerms l = diffusion_losses(p, xn, mean, std, {}, LossOptions{});
  EXPECT_GT(l.terms.at("joints").item<double>(), 0.0);
  l.total.backward();
  EXPECT_TRUE(p.grad().isfinite().all().item<bool>());
  EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0);
  // Two people at the same spot (joints coincide): still finite.
  const at::Tensor same = standing(0.0);
  at::Tensor q = same.clone().set_requires_grad(true);
  diffusion_losses(q, same, kMean, kStd, {}, LossOptions{}).total.backward();
  EXPECT_TRUE(q.grad().isfinite().all().item<bool>());
}

}  // namespace
}  // namespace interact2ar::diffusion
