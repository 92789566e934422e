// The paper's evaluation metrics, on feature arrays (an evaluator's embeddings, evaluator.h) and
// on global joint positions (jerk).
//
// Definitions follow Guo et al. 2022 (the protocol Inter-X and InterMask use); where the issue
// text fixes a detail it is followed and said here:
//   R-Precision   motions and their texts, in one order, are shuffled into batches of
//                 `batch_size` (32); each motion ranks the batch's texts by Euclidean distance
//                 and top-k counts the motions whose own text is among the k nearest. Rows that
//                 do not fill a last batch are left out, as in Guo et al.
//   MM Dist       mean Euclidean distance between each motion and its own text.
//   FID           Frechet distance between Gaussians fitted to two feature sets (unbiased
//                 covariances, as numpy.cov): |mu1-mu2|^2 + tr(C1 + C2 - 2 (C1 C2)^1/2), the
//                 square root's trace from the eigenvalues of C1^1/2 C2 C1^1/2 (symmetric, so
//                 no complex parts to drop).
//   Diversity     mean distance of `pairs` (300) random pairs of distinct rows.
//   MultiModality for each text with S >= 2 samples, the mean distance of `pairs` (10) random
//                 pairs of distinct samples; averaged over texts.
//   Jerk          third difference of global joint positions times fps^3, L1 over xyz, maximum
//                 over joints and people (motion::frame_jerk), averaged over sequences frame by
//                 frame; Peak Jerk is that curve's maximum over a transition window and Area
//                 Under Jerk the sum over the window of |jerk - the reference mean jerk|, the
//                 reference measured on the ground truth (never a constant written here).
// Every randomised metric is repeated R times with different draws (and, where several
// generated sets are given, a different set per repeat) and reported as
// mean +/- 1.96 std / sqrt(R) (std over repeats, population form, as Guo et al.'s scripts).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar::evaluation {

// mean +/- half_width over `repeats` values.
struct INTERACT2AR_API Interval {
  double mean = 0;
  double half_width = 0;
  int64_t repeats = 0;
  nlohmann::json to_json() const;  // {"mean", "ci95", "repeats"}
};

// mean and 1.96 std / sqrt(R) of `values` (R = values.size() >= 1; one value: half width 0).
INTERACT2AR_API Interval confidence_interval(const std::vector<double>& values);

// [N, M] Euclidean distances between the rows of a [N, D] and b [M, D] (double).
INTERACT2AR_API at::Tensor euclidean_distances(const at::Tensor& a, const at::Tensor& b);

// Top-1..top_k R-Precision of motions [N, D] against their texts [N, D] (same row order), one
// random batching drawn from `generator`. DataError when N < batch_size or top_k > batch_size.
INTERACT2AR_API std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion, int64_t batch_size,
                                                int64_t top_k, at::Generator& generator);
INTERACT2AR_API double mm_dist(const at::Tensor& text, const at::Tensor& motion);
// DataError when either set has fewer than 2 rows or the widths differ.
INTERACT2AR_API double fid(const at::Tensor& real, const at::Tensor& generated);
// DataError when features has fewer than 2 rows.
INTERACT2AR_API double diversity(const at::Tensor& features, int64_t pairs, at::Generator& generator);
// samples: [K, S, D], S >= 2 samples for each of K texts.
INTERACT2AR_API double multimodality(const at::Tensor& samples, int64_t pairs, at::Generator& generator);

// Frame-wise jerk [T-3] of one motion's global joint positions [T, P, J, 3]: the maximum over
// people of motion::frame_jerk.
INTERACT2AR_API at::Tensor jerk_curve(const at::Tensor& positions, double fps);

struct INTERACT2AR_API JerkMetrics {
  double peak = 0;  // Peak Jerk, m/s^3
  double area = 0;  // Area Under Jerk, m/s^3 summed over the window's frames
};
// curves: [N, W] jerk of N sequences over a transition window; reference: the ground truth's
// mean jerk (mean_jerk over the dataset's sequences).
INTERACT2AR_API JerkMetrics jerk_metrics(const at::Tensor& curves, double reference);

struct INTERACT2AR_API MetricOptions {
  int64_t repeats = 20;
  int64_t batch_size = 32;        // R-Precision batches
  int64_t top_k = 3;
  int64_t diversity_pairs = 300;
  int64_t multimodality_pairs = 10;
  uint64_t seed = 0;
};

// The distribution metrics of one method under one evaluator.
struct INTERACT2AR_API DistributionMetrics {
  std::vector<Interval> r_precision;      // top-1 .. top-k; empty without texts
  std::optional<Interval> fid, mm_dist, diversity, multimodality;
  nlohmann::json to_json() const;         // {"r_precision_top1": {...}, ..., "fid": {...}, ...}
};

// generated: one or more [N, D] sets of the method's motion features (repeat r uses set
// r % size); texts: the matching text features, one per set (or empty: no R-Precision / MM
// Dist); real: the reference set for FID (undefined: no FID); samples: [K, S, D] for
// MultiModality (undefined: none). DataError for mismatched shapes.
INTERACT2AR_API DistributionMetrics distribution_metrics(const std::vector<at::Tensor>& generated, const std::vector<at::Tensor>& texts,
                                                         const at::Tensor& real, const at::Tensor& samples,
                                                         const MetricOptions& options);

}  // namespace interact2ar::evaluation
