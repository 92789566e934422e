// The paper's evaluation metrics, on feature arrays (an evaluator's embeddings, evaluator.h) and
// on global joint positions (jerk), and the statistics that put intervals and significance on
// them.
//
// Definitions follow the field's code (Guo et al. 2022, as InterGen and Inter-X use it; FlowMDM
// for jerk); each is checked against an independent numpy/scipy computation
// (tests/evaluation/metrics_reference.py):
//   R-Precision   motions and their texts are shuffled into batches of `batch_size` (32) with no
//                 caption twice in a batch; each text ranks the batch's motions by Euclidean
//                 distance and top-k counts the texts whose own motion is among the k nearest
//                 (ties in its favour). Rows that do not fill a batch are left out, as Guo et
//                 al.'s loader drops its last batch.
//   MM Dist       mean Euclidean distance between each motion and its own text.
//   FID           Frechet distance between Gaussians fitted to two feature sets (unbiased
//                 covariances, as numpy.cov): |mu1-mu2|^2 + tr(C1 + C2 - 2 (C1 C2)^1/2), the
//                 square root's trace from the eigenvalues of C1^1/2 C2 C1^1/2 (symmetric, so
//                 no complex parts to drop).
//   Diversity     mean distance of `pairs` (300) random pairs of distinct rows (drawn with
//                 replacement: a test split smaller than 300 motions still gives 300 pairs).
//   MultiModality for each text with S >= 2 samples, the mean distance of `pairs` (10) random
//                 pairs of distinct samples; averaged over texts.
//   Jerk          FlowMDM's per-frame units: the third difference of global joint positions
//                 (metres per frame^3, no fps factor), L1 over xyz, maximum over joints, one curve
//                 per person; curves are averaged over sequences and people frame by frame. Peak
//                 Jerk is that mean curve's maximum over a transition window and Area Under Jerk
//                 the sum over the window of |jerk - reference|, the reference being the ground
//                 truth's mean jerk, computed from the data it is given.
// Intervals come from independent replications (a fresh generated set each, evaluate.cc):
// mean +/- kZ95 s / sqrt(R), s the sample standard deviation over the R replications.
// Significance between two rows is Welch's unequal-variance t-test over their replications.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar::evaluation {

// The normal quantile of a two-sided 95% interval.
inline constexpr double kZ95 = 1.96;

// mean +/- half_width over `values`, one per replication.
struct INTERACT2AR_API Interval {
  double mean = 0;
  double half_width = 0;
  std::vector<double> values;  // the replications it summarises
  int64_t replications() const { return static_cast<int64_t>(values.size()); }
  nlohmann::json to_json() const;  // {"mean", "ci95", "replications", "values"}
  // From to_json(); DataError naming `what` when a key is missing.
  static Interval from_json(const nlohmann::json& j, const std::string& what);
};

// Mean and kZ95 s / sqrt(R) of `values` (s: sample std, R - 1 in the denominator). One value:
// half width 0 (no interval). DataError when empty.
INTERACT2AR_API Interval confidence_interval(const std::vector<double>& values);

// Welch's t-test of two independent samples (unequal variances): t, the Welch-Satterthwaite
// degrees of freedom and the two-sided p-value. DataError unless each side has >= 2 values.
// Two constant samples: p = 1 when their means are equal, 0 otherwise.
struct INTERACT2AR_API WelchTest {
  double t = 0, df = 0, p = 1;
};
INTERACT2AR_API WelchTest welch_test(const std::vector<double>& a, const std::vector<double>& b);
// Two-sided p-value P(|T| >= |t|) of Student's t with `df` > 0 degrees of freedom.
INTERACT2AR_API double student_t_two_sided_p(double t, double df);

// [N, M] Euclidean distances between the rows of a [N, D] and b [M, D] (double).
INTERACT2AR_API at::Tensor euclidean_distances(const at::Tensor& a, const at::Tensor& b);

// One id per text, equal for equal strings (the caption ids of caption_batches).
INTERACT2AR_API std::vector<int64_t> caption_ids(const std::vector<std::string>& texts);

// R-Precision batches: row indices shuffled by `generator`, dealt into batches of `batch_size`
// with no caption id twice in a batch (a row goes to the first open batch without its caption);
// only full batches are returned. DataError when not one batch fills.
INTERACT2AR_API std::vector<std::vector<int64_t>> caption_batches(const std::vector<int64_t>& captions, int64_t batch_size,
                                                                  at::Generator& generator);
// Top-1..top_k R-Precision of texts [N, D] against their motions [N, D] (same row order) over the
// given batches: each text ranks its batch's motions.
INTERACT2AR_API std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion,
                                                const std::vector<std::vector<int64_t>>& batches, int64_t top_k);
// The same over one random batching (caption_batches). DataError when top_k > batch_size.
INTERACT2AR_API std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion, const std::vector<int64_t>& captions,
                                                int64_t batch_size, int64_t top_k, at::Generator& generator);
INTERACT2AR_API double mm_dist(const at::Tensor& text, const at::Tensor& motion);
// DataError when either set has fewer than 2 rows or the widths differ.
INTERACT2AR_API double fid(const at::Tensor& real, const at::Tensor& generated);
// DataError when features has fewer than 2 rows.
INTERACT2AR_API double diversity(const at::Tensor& features, int64_t pairs, at::Generator& generator);
// samples: [K, S, D], S >= 2 samples for each of K texts.
INTERACT2AR_API double multimodality(const at::Tensor& samples, int64_t pairs, at::Generator& generator);

// Frame-wise jerk [T-3, P] of one motion's global joint positions [T, P, J, 3] in FlowMDM's
// per-frame units (see above); empty first dimension when T < 4.
INTERACT2AR_API at::Tensor jerk_curves(const at::Tensor& positions);

struct INTERACT2AR_API JerkMetrics {
  double peak = 0;  // Peak Jerk
  double area = 0;  // Area Under Jerk
};
// curves: [N, W] jerk of N (sequence, person) rows over a transition window; reference: the
// ground truth's mean jerk.
INTERACT2AR_API JerkMetrics jerk_metrics(const at::Tensor& curves, double reference);

struct INTERACT2AR_API MetricOptions {
  int64_t batch_size = 32;  // R-Precision batches
  int64_t top_k = 3;
  int64_t diversity_pairs = 300;
  int64_t multimodality_pairs = 10;
};

// One replication's features under one evaluator.
struct INTERACT2AR_API ReplicationFeatures {
  at::Tensor generated;           // [N, D] the method's motions
  at::Tensor texts;               // [N, D] their texts (undefined: no R-Precision, MM Dist)
  std::vector<int64_t> captions;  // [N] caption ids of the texts (equal ids: the same caption)
  at::Tensor real;                // [M, D] the real reference (undefined: no FID)
  at::Tensor samples;             // [K, S, D] MultiModality samples (undefined: none)
};

// metric key -> value of one replication.
using MetricValues = std::map<std::string, double>;

// The distribution metrics of one replication: "r_precision_top1".."top<k>", "mm_dist", "fid",
// "diversity", "multimodality" (each where its inputs are given); the random draws (batching,
// pairs) from `generator`. DataError for mismatched shapes.
INTERACT2AR_API MetricValues replication_metrics(const ReplicationFeatures& features, const MetricOptions& options, at::Generator& generator);

// Accumulates replications and summarises each metric as an Interval.
class INTERACT2AR_API Replications {
 public:
  void add(const MetricValues& values);
  // metric -> Interval over every replication; DataError when a metric is missing from some.
  std::map<std::string, Interval> intervals() const;
  nlohmann::json to_json() const;  // {metric: Interval JSON}
  int64_t count() const { return static_cast<int64_t>(replications_.size()); }

 private:
  std::vector<MetricValues> replications_;
};

}  // namespace interact2ar::evaluation
