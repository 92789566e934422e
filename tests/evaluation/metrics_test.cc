// The metrics of evaluation/metrics.h against values worked out by hand.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>

#include "interact2ar/errors.h"
#include "interact2ar/evaluation/metrics.h"

namespace interact2ar::evaluation {
namespace {

at::Generator generator(uint64_t seed = 1) { return at::detail::createCPUGenerator(seed); }

TEST(Metrics, ConfidenceIntervalIsMeanAndPopulationStd) {
  const Interval i = confidence_interval({1, 2, 3});
  EXPECT_DOUBLE_EQ(i.mean, 2.0);
  EXPECT_NEAR(i.half_width, 1.96 * std::sqrt(2.0 / 3.0) / std::sqrt(3.0), 1e-12);
  EXPECT_EQ(i.repeats, 3);
  EXPECT_DOUBLE_EQ(confidence_interval({5}).half_width, 0.0);
  EXPECT_THROW(confidence_interval({}), DataError);
}

TEST(Metrics, EuclideanDistancesMatchTheDefinition) {
  const at::Tensor a = at::randn({5, 7}, at::kDouble), b = at::randn({4, 7}, at::kDouble);
  const at::Tensor d = euclidean_distances(a, b);
  for (int64_t i = 0; i < 5; ++i)
    for (int64_t j = 0; j < 4; ++j) EXPECT_NEAR(d[i][j].item<double>(), (a[i] - b[j]).norm().item<double>(), 1e-9);
  EXPECT_THROW(euclidean_distances(a, at::randn({4, 6})), DataError);
}

TEST(Metrics, RPrecisionRanksEachMotionsOwnText) {
  // Texts on a line at 0, 1, ..., 31; motion i sits at i + 0.6, nearer text i+1 than its own:
  // its own text is second for every motion but the last (no text i+1), which has it first.
  const int64_t N = 32;
  const at::Tensor text = at::arange(N, at::kDouble).unsqueeze(1);
  const at::Tensor motion = text + 0.6;
  at::Generator gen = generator();
  const std::vector<double> rp = r_precision(text, motion, N, 3, gen);
  ASSERT_EQ(rp.size(), 3u);
  EXPECT_DOUBLE_EQ(rp[0], 1.0 / N);
  EXPECT_DOUBLE_EQ(rp[1], 1.0);
  EXPECT_DOUBLE_EQ(rp[2], 1.0);
  // Matching features: every motion finds its text first.
  EXPECT_DOUBLE_EQ(r_precision(text, text, 8, 1, gen)[0], 1.0);
  EXPECT_THROW(r_precision(text.narrow(0, 0, 10), text.narrow(0, 0, 10), 32, 3, gen), DataError);
}

TEST(Metrics, RPrecisionOfUnrelatedFeaturesIsChance) {
  at::Generator gen = generator(3);
  const at::Tensor text = at::randn({3200, 16}, gen, at::kDouble), motion = at::randn({3200, 16}, gen, at::kDouble);
  const std::vector<double> rp = r_precision(text, motion, 32, 3, gen);
  EXPECT_NEAR(rp[0], 1.0 / 32, 0.012);
  EXPECT_NEAR(rp[2], 3.0 / 32, 0.02);
}

TEST(Metrics, MmDistIsTheMeanMatchingDistance) {
  const at::Tensor text = at::zeros({2, 2}, at::kDouble);
  const at::Tensor motion = at::tensor({3.0, 4.0, 0.0, 1.0}, at::kDouble).view({2, 2});
  EXPECT_DOUBLE_EQ(mm_dist(text, motion), 3.0);
}

TEST(Metrics, FidOfGaussiansWorkedOutByHand) {
  // The four points (+-1, +-2): mean 0, unbiased covariance diag(4/3, 16/3). Scaling by 3 and
  // shifting by (5, 5): FID = |(5,5)|^2 + tr(C + 9C - 2 * 3C) = 50 + 4 * 20/3.
  const at::Tensor real = at::tensor({1.0, 2.0, 1.0, -2.0, -1.0, 2.0, -1.0, -2.0}, at::kDouble).view({4, 2});
  const at::Tensor generated = real * 3 + 5;
  EXPECT_NEAR(fid(real, generated), 50.0 + 80.0 / 3.0, 1e-9);
  EXPECT_NEAR(fid(real, real), 0.0, 1e-9);
  // Invariant under the same rotation of both sets (covariances no longer diagonal).
  const double c = std::cos(0.7), s = std::sin(0.7);
  const at::Tensor rot = at::tensor({c, -s, s, c}, at::kDouble).view({2, 2});
  EXPECT_NEAR(fid(real.matmul(rot), generated.matmul(rot)), 50.0 + 80.0 / 3.0, 1e-9);
  EXPECT_THROW(fid(real.narrow(0, 0, 1), generated), DataError);
}

TEST(Metrics, FidGrowsWithTheGap) {
  at::Generator gen = generator(5);
  const at::Tensor a = at::randn({10000, 8}, gen, at::kDouble), b = at::randn({10000, 8}, gen, at::kDouble);
  const double same = fid(a, b), shifted = fid(a, b + 0.5), wider = fid(a, b * 2);
  EXPECT_LT(same, 0.02);
  EXPECT_NEAR(shifted, 8 * 0.25, 0.15);  // sampling error of the means: about 0.04
  EXPECT_NEAR(wider, 8.0, 0.4);  // 8 dims x (1 - 2)^2
}

TEST(Metrics, DiversityAndMultiModalityPickDistinctRows) {
  at::Generator gen = generator();
  const at::Tensor two = at::tensor({0.0, 0.0, 3.0, 0.0}, at::kDouble).view({2, 2});
  EXPECT_DOUBLE_EQ(diversity(two, 300, gen), 3.0);
  EXPECT_THROW(diversity(two.narrow(0, 0, 1), 10, gen), DataError);
  const at::Tensor samples = at::stack({two, two * 2});  // text 0: distance 3, text 1: distance 6
  EXPECT_DOUBLE_EQ(multimodality(samples, 10, gen), 4.5);
  EXPECT_THROW(multimodality(two.unsqueeze(1), 10, gen), DataError);
}

TEST(Metrics, JerkOfACubicIsSix) {
  // x(t) = t^3 (seconds) for one joint: the third difference times fps^3 is 6 m/s^3 exactly;
  // a second person standing still does not change the maximum.
  const double fps = 30;
  at::Tensor p = at::zeros({10, 2, 55, 3}, at::kDouble);
  for (int64_t t = 0; t < 10; ++t) p[t][0][4][0] = std::pow(t / fps, 3);
  const at::Tensor curve = jerk_curve(p, fps);
  ASSERT_EQ(curve.size(0), 7);
  EXPECT_NEAR(curve.min().item<double>(), 6.0, 1e-6);
  EXPECT_NEAR(curve.max().item<double>(), 6.0, 1e-6);
}

TEST(Metrics, PeakAndAreaUnderJerk) {
  // Two sequences, window of 3: mean curve (2, 6, 4); reference 3: area |2-3|+|6-3|+|4-3| = 5.
  const at::Tensor curves = at::tensor({1.0, 8.0, 4.0, 3.0, 4.0, 4.0}, at::kDouble).view({2, 3});
  const JerkMetrics j = jerk_metrics(curves, 3.0);
  EXPECT_DOUBLE_EQ(j.peak, 6.0);
  EXPECT_DOUBLE_EQ(j.area, 5.0);
}

TEST(Metrics, DistributionMetricsRepeatWithDifferentDraws) {
  at::Generator gen = generator(9);
  const at::Tensor text = at::randn({64, 4}, gen, at::kDouble);
  const at::Tensor motion = text + 0.3 * at::randn({64, 4}, gen, at::kDouble);
  MetricOptions o;
  o.repeats = 5;
  o.diversity_pairs = 20;
  const DistributionMetrics m = distribution_metrics({motion}, {text}, motion, at::stack({motion, text}, 1), o);
  ASSERT_EQ(m.r_precision.size(), 3u);
  EXPECT_GT(m.r_precision[0].mean, 0.3);  // well above chance (1/32)
  EXPECT_GE(m.r_precision[2].mean, m.r_precision[0].mean);
  EXPECT_GT(m.diversity->half_width, 0.0);  // the pairs differ between repeats
  EXPECT_NEAR(m.fid->mean, 0.0, 1e-9);      // the same set
  EXPECT_DOUBLE_EQ(m.mm_dist->half_width, 0.0);  // no randomness in MM Dist of one set
  EXPECT_TRUE(m.multimodality.has_value());
  const nlohmann::json j = m.to_json();
  EXPECT_TRUE(j.contains("r_precision_top3") && j.contains("fid") && j.contains("multimodality"));
  // Without texts: no R-Precision, no MM Dist.
  const DistributionMetrics n = distribution_metrics({motion}, {}, at::Tensor(), at::Tensor(), o);
  EXPECT_TRUE(n.r_precision.empty());
  EXPECT_FALSE(n.fid.has_value() || n.mm_dist.has_value() || n.multimodality.has_value());
  EXPECT_THROW(distribution_metrics({motion}, {text.narrow(0, 0, 10)}, at::Tensor(), at::Tensor(), o), DataError);
}

}  // namespace
}  // namespace interact2ar::evaluation
