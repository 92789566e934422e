// The metrics of evaluation/metrics.h against values worked out by hand.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>
#include <set>

#include "interact2ar/errors.h"
#include "interact2ar/evaluation/metrics.h"

namespace interact2ar::evaluation {
namespace {

at::Generator generator(uint64_t seed = 1) { return at::detail::createCPUGenerator(seed); }

TEST(Metrics, ConfidenceIntervalIsMeanAndSampleStd) {
  const Interval i = confidence_interval({1, 2, 3});
  EXPECT_DOUBLE_EQ(i.mean, 2.0);
  EXPECT_NEAR(i.half_width, 1.96 * 1.0 / std::sqrt(3.0), 1e-12);  // s = 1 with R - 1 = 2
  EXPECT_EQ(i.replications(), 3);
  EXPECT_DOUBLE_EQ(confidence_interval({5}).half_width, 0.0);
  EXPECT_THROW(confidence_interval({}), DataError);
  const Interval back = Interval::from_json(i.to_json(), "test");
  EXPECT_EQ(back.values, i.values);
  EXPECT_DOUBLE_EQ(back.half_width, i.half_width);
}

TEST(Metrics, IntervalsCoverTheTrueMeanNinetyFivePercentOfTheTime) {
  // A simulated metric with known mean and variance, R = 20 replications per experiment: the
  // interval must hold the true mean in about 95% of experiments (1.96 against t(19)'s 2.09: 93.5%
  // expected). Dividing a spread by sqrt(R) twice, or not at all, lands far outside.
  at::Generator gen = generator(11);
  const int experiments = 4000, R = 20;
  const double mu = 3.0, sigma = 0.5;
  const at::Tensor draws = at::randn({experiments, R}, gen, at::kDouble) * sigma + mu;
  int covered = 0;
  double width = 0;
  for (int e = 0; e < experiments; ++e) {
    std::vector<double> v(static_cast<size_t>(R));
    for (int r = 0; r < R; ++r) v[static_cast<size_t>(r)] = draws[e][r].item<double>();
    const Interval i = confidence_interval(v);
    covered += std::abs(i.mean - mu) <= i.half_width;
    width += i.half_width / experiments;
  }
  EXPECT_NEAR(covered / static_cast<double>(experiments), 0.935, 0.015);
  EXPECT_NEAR(width, 1.96 * sigma / std::sqrt(R), 0.02);
}

TEST(Metrics, StudentTTailsMatchTheTables) {
  // Two-sided 5% points of Student's t (any statistics table) and the Cauchy case df = 1.
  EXPECT_NEAR(student_t_two_sided_p(2.093, 19), 0.05, 2e-4);
  EXPECT_NEAR(student_t_two_sided_p(2.228, 10), 0.05, 2e-4);
  EXPECT_NEAR(student_t_two_sided_p(12.706, 1), 0.05, 2e-4);
  EXPECT_NEAR(student_t_two_sided_p(1.0, 1), 0.5, 1e-12);  // P(|Cauchy| >= 1) = 1/2
  EXPECT_NEAR(student_t_two_sided_p(-2.576, 1e7), 0.01, 1e-4);  // the normal limit
  EXPECT_DOUBLE_EQ(student_t_two_sided_p(0.0, 5), 1.0);
  EXPECT_THROW(student_t_two_sided_p(1.0, 0), DataError);
}

TEST(Metrics, WelchTestWorkedOutByHand) {
  // a: mean 2.5, s^2 5/3; b: mean 5, s^2 20/3 (n = 4 each): t = -2.5 / sqrt(5/12 + 20/12),
  // df = (25/12)^2 / ((5/12)^2 / 3 + (20/12)^2 / 3) = 4.4118.
  const WelchTest w = welch_test({1, 2, 3, 4}, {2, 4, 6, 8});
  EXPECT_NEAR(w.t, -2.5 / std::sqrt(25.0 / 12.0), 1e-12);
  EXPECT_NEAR(w.df, (625.0 / 144.0) / ((25.0 / 144.0 + 400.0 / 144.0) / 3.0), 1e-9);
  EXPECT_NEAR(w.p, student_t_two_sided_p(w.t, w.df), 1e-15);
  EXPECT_GT(w.p, 0.05);
  EXPECT_LT(welch_test({1, 1.1, 0.9, 1.05}, {2, 2.1, 1.9, 2.05}).p, 1e-4);
  EXPECT_DOUBLE_EQ(welch_test({1, 1}, {1, 1}).p, 1.0);
  EXPECT_DOUBLE_EQ(welch_test({1, 1}, {2, 2}).p, 0.0);
  EXPECT_THROW(welch_test({1}, {1, 2}), DataError);
}

TEST(Metrics, EuclideanDistancesMatchTheDefinition) {
  const at::Tensor a = at::randn({5, 7}, at::kDouble), b = at::randn({4, 7}, at::kDouble);
  const at::Tensor d = euclidean_distances(a, b);
  for (int64_t i = 0; i < 5; ++i)
    for (int64_t j = 0; j < 4; ++j) EXPECT_NEAR(d[i][j].item<double>(), (a[i] - b[j]).norm().item<double>(), 1e-9);
  EXPECT_THROW(euclidean_distances(a, at::randn({4, 6})), DataError);
}

std::vector<int64_t> distinct(int64_t n) {
  std::vector<int64_t> ids;
  for (int64_t i = 0; i < n; ++i) ids.push_back(i);
  return ids;
}

TEST(Metrics, RPrecisionRanksTheMotionsForEachText) {
  // Texts 10 e_i; motion 0 (a hub) at the origin, 10 from every text; motion i >= 1 at
  // 10 e_i + 11 u_i, 11 from its own text and 17.9 from any other. Each text i >= 1 finds the hub
  // first and its own motion second, so top-1 is 1/N; ranking texts for each motion instead would
  // find every motion's own text first (top-1 = 1).
  const int64_t N = 32;
  at::Tensor text = at::zeros({N, 2 * N}, at::kDouble), motion = at::zeros({N, 2 * N}, at::kDouble);
  for (int64_t i = 0; i < N; ++i) {
    text[i][i] = 10;
    if (i > 0) {
      motion[i][i] = 10;
      motion[i][N + i] = 11;
    }
  }
  at::Generator gen = generator();
  const std::vector<double> rp = r_precision(text, motion, distinct(N), N, 3, gen);
  ASSERT_EQ(rp.size(), 3u);
  EXPECT_DOUBLE_EQ(rp[0], 1.0 / N);
  EXPECT_DOUBLE_EQ(rp[1], 1.0);
  EXPECT_DOUBLE_EQ(rp[2], 1.0);
  EXPECT_DOUBLE_EQ(r_precision(text, text, distinct(N), 8, 1, gen)[0], 1.0);
  EXPECT_THROW(r_precision(text.narrow(0, 0, 10), text.narrow(0, 0, 10), distinct(10), 32, 3, gen), DataError);
}

TEST(Metrics, CaptionBatchesHoldNoCaptionTwice) {
  // 96 rows, caption i / 3 (each caption three times): every batch of 32 is full, distinct in
  // captions, and no row is used twice.
  std::vector<int64_t> captions;
  for (int64_t i = 0; i < 96; ++i) captions.push_back(i / 3);
  at::Generator gen = generator(4);
  const auto batches = caption_batches(captions, 32, gen);
  ASSERT_EQ(batches.size(), 3u);
  std::set<int64_t> used;
  for (const auto& b : batches) {
    ASSERT_EQ(b.size(), 32u);
    std::set<int64_t> seen;
    for (int64_t row : b) {
      EXPECT_TRUE(seen.insert(captions[static_cast<size_t>(row)]).second);
      EXPECT_TRUE(used.insert(row).second);
    }
  }
  EXPECT_THROW(caption_batches(std::vector<int64_t>(64, 7), 32, gen), DataError);  // one caption: no batch fills
  EXPECT_EQ(caption_ids({"a", "b", "a", "c"}), (std::vector<int64_t>{0, 1, 0, 2}));
}

TEST(Metrics, RPrecisionDoesNotCountATwinCaptionsMotion) {
  // 32 captions, each written twice with the same text feature; each motion a little off its
  // text. With twins allowed in a batch, a text would find its twin's motion first about half the
  // time; with distinct captions per batch every text finds its own motion first.
  at::Generator gen = generator(6);
  const at::Tensor base = at::randn({32, 8}, gen, at::kDouble) * 10;
  const at::Tensor text = at::cat({base, base});
  const at::Tensor motion = text + 0.1 * at::randn({64, 8}, gen, at::kDouble);
  std::vector<int64_t> captions;
  for (int64_t i = 0; i < 64; ++i) captions.push_back(i % 32);
  EXPECT_DOUBLE_EQ(r_precision(text, motion, captions, 32, 1, gen)[0], 1.0);
  EXPECT_LT(r_precision(text, motion, distinct(64), 64, 1, gen)[0], 0.8);  // twins in one batch of 64
}

TEST(Metrics, RPrecisionOfUnrelatedFeaturesIsChance) {
  at::Generator gen = generator(3);
  const at::Tensor text = at::randn({3200, 16}, gen, at::kDouble), motion = at::randn({3200, 16}, gen, at::kDouble);
  const std::vector<double> rp = r_precision(text, motion, distinct(3200), 32, 3, gen);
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

TEST(Metrics, JerkOfACubicIsSixPerFrameCubed) {
  // x(k) = k^3 (metres, k the frame) for one joint of person 0: the third difference is 6
  // exactly, whatever the frame rate (FlowMDM's per-frame units); person 1 stands still.
  at::Tensor p = at::zeros({10, 2, 55, 3}, at::kDouble);
  for (int64_t t = 0; t < 10; ++t) p[t][0][4][0] = std::pow(static_cast<double>(t), 3) * 1e-3;
  const at::Tensor curves = jerk_curves(p);
  ASSERT_EQ(curves.sizes(), (at::IntArrayRef{7, 2}));
  EXPECT_NEAR(curves.select(1, 0).min().item<double>(), 6e-3, 1e-12);
  EXPECT_NEAR(curves.select(1, 0).max().item<double>(), 6e-3, 1e-12);
  EXPECT_DOUBLE_EQ(curves.select(1, 1).abs().max().item<double>(), 0.0);
}

TEST(Metrics, PeakAndAreaUnderJerk) {
  // Two sequences, window of 3: mean curve (2, 6, 4); reference 3: area |2-3|+|6-3|+|4-3| = 5.
  const at::Tensor curves = at::tensor({1.0, 8.0, 4.0, 3.0, 4.0, 4.0}, at::kDouble).view({2, 3});
  const JerkMetrics j = jerk_metrics(curves, 3.0);
  EXPECT_DOUBLE_EQ(j.peak, 6.0);
  EXPECT_DOUBLE_EQ(j.area, 5.0);
}

TEST(Metrics, ReplicationMetricsAndTheirIntervals) {
  at::Generator gen = generator(9);
  const at::Tensor text = at::randn({64, 4}, gen, at::kDouble);
  ReplicationFeatures f;
  f.texts = text;
  f.captions = distinct(64);
  MetricOptions o;
  o.diversity_pairs = 20;
  Replications replications;
  for (int r = 0; r < 5; ++r) {
    f.generated = text + 0.3 * at::randn({64, 4}, gen, at::kDouble);  // a fresh set each replication
    f.real = f.generated;
    f.samples = at::stack({f.generated, text}, 1);
    replications.add(replication_metrics(f, o, gen));
  }
  const std::map<std::string, Interval> m = replications.intervals();
  for (const char* key : {"r_precision_top1", "r_precision_top2", "r_precision_top3", "mm_dist", "fid", "diversity", "multimodality"}) {
    ASSERT_TRUE(m.count(key)) << key;
    EXPECT_EQ(m.at(key).replications(), 5) << key;
  }
  EXPECT_GT(m.at("r_precision_top1").mean, 0.3);  // well above chance (1/32)
  EXPECT_GE(m.at("r_precision_top3").mean, m.at("r_precision_top1").mean);
  EXPECT_GT(m.at("mm_dist").half_width, 0.0);  // fresh sets: MM Dist varies between replications
  EXPECT_NEAR(m.at("fid").mean, 0.0, 1e-9);
  EXPECT_TRUE(replications.to_json().at("fid").contains("values"));
  // Without texts: no R-Precision, no MM Dist; a metric some replications lack is an error.
  ReplicationFeatures bare;
  bare.generated = text;
  const MetricValues only = replication_metrics(bare, o, gen);
  EXPECT_EQ(only.size(), 1u);
  replications.add(only);
  EXPECT_THROW(replications.intervals(), DataError);
  f.texts = text.narrow(0, 0, 10);
  EXPECT_THROW(replication_metrics(f, o, gen), DataError);
}

}  // namespace
}  // namespace interact2ar::evaluation
