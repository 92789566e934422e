#include "interact2ar/evaluation/metrics.h"

#include <ATen/ATen.h>

#include <cmath>

#include "interact2ar/errors.h"
#include "interact2ar/motion/quality.h"
#include "interact2ar/seed.h"

namespace interact2ar::evaluation {

namespace {

at::Tensor as_matrix(const at::Tensor& x, const char* what) {
  if (!x.defined() || x.dim() != 2) throw DataError(std::string(what) + ": expected a [N, D] feature array");
  return x.to(at::kDouble).contiguous();
}

}  // namespace

nlohmann::json Interval::to_json() const { return {{"mean", mean}, {"ci95", half_width}, {"repeats", repeats}}; }

Interval confidence_interval(const std::vector<double>& values) {
  if (values.empty()) throw DataError("confidence_interval: no values");
  Interval out;
  out.repeats = static_cast<int64_t>(values.size());
  double sum = 0;
  for (double v : values) sum += v;
  out.mean = sum / static_cast<double>(values.size());
  double var = 0;
  for (double v : values) var += (v - out.mean) * (v - out.mean);
  var /= static_cast<double>(values.size());
  out.half_width = 1.96 * std::sqrt(var) / std::sqrt(static_cast<double>(values.size()));
  return out;
}

at::Tensor euclidean_distances(const at::Tensor& a, const at::Tensor& b) {
  const at::Tensor x = as_matrix(a, "euclidean_distances"), y = as_matrix(b, "euclidean_distances");
  if (x.size(1) != y.size(1)) throw DataError("euclidean_distances: feature widths differ (" + std::to_string(x.size(1)) + " and " + std::to_string(y.size(1)) + ")");
  // |x|^2 + |y|^2 - 2 x.y, clamped: rounding can make it slightly negative.
  const at::Tensor d2 = x.pow(2).sum(1, true) + y.pow(2).sum(1).unsqueeze(0) - 2 * x.matmul(y.t());
  return d2.clamp_min(0).sqrt();
}

std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion, int64_t batch_size, int64_t top_k, at::Generator& generator) {
  const at::Tensor t = as_matrix(text, "R-Precision texts"), m = as_matrix(motion, "R-Precision motions");
  if (t.sizes() != m.sizes()) throw DataError("R-Precision: texts and motions differ in shape");
  const int64_t N = m.size(0);
  if (batch_size < 2 || N < batch_size) {
    throw DataError("R-Precision: needs at least one full batch of " + std::to_string(batch_size) + " motions, got " + std::to_string(N));
  }
  if (top_k < 1 || top_k > batch_size) throw DataError("R-Precision: top_k must be in [1, batch_size]");
  const at::Tensor order = at::randperm(N, generator, at::TensorOptions().dtype(at::kLong));
  const int64_t batches = N / batch_size;
  std::vector<double> hits(static_cast<size_t>(top_k), 0.0);
  for (int64_t b = 0; b < batches; ++b) {
    const at::Tensor rows = order.narrow(0, b * batch_size, batch_size);
    const at::Tensor d = euclidean_distances(m.index_select(0, rows), t.index_select(0, rows));  // [motion, text]
    // Rank of each motion's own text: texts strictly nearer than it (ties count in its favour).
    const at::Tensor own = d.diagonal().unsqueeze(1);
    const at::Tensor rank = (d < own).sum(1);
    for (int64_t k = 0; k < top_k; ++k) hits[static_cast<size_t>(k)] += (rank <= k).sum().item<double>();
  }
  for (double& h : hits) h /= static_cast<double>(batches * batch_size);
  return hits;
}

double mm_dist(const at::Tensor& text, const at::Tensor& motion) {
  const at::Tensor t = as_matrix(text, "MM Dist texts"), m = as_matrix(motion, "MM Dist motions");
  if (t.sizes() != m.sizes() || t.size(0) == 0) throw DataError("MM Dist: texts and motions differ in shape or are empty");
  return (t - m).norm(2, 1).mean().item<double>();
}

double fid(const at::Tensor& real, const at::Tensor& generated) {
  const at::Tensor a = as_matrix(real, "FID real"), b = as_matrix(generated, "FID generated");
  if (a.size(0) < 2 || b.size(0) < 2) throw DataError("FID: each set needs at least 2 rows");
  if (a.size(1) != b.size(1)) throw DataError("FID: feature widths differ (" + std::to_string(a.size(1)) + " and " + std::to_string(b.size(1)) + ")");
  const at::Tensor mu1 = a.mean(0), mu2 = b.mean(0);
  auto covariance = [](const at::Tensor& x, const at::Tensor& mu) {
    const at::Tensor c = x - mu;
    return c.t().matmul(c) / static_cast<double>(x.size(0) - 1);
  };
  const at::Tensor c1 = covariance(a, mu1), c2 = covariance(b, mu2);
  // C1^1/2 from C1's eigen-decomposition (symmetric positive semi-definite; tiny negative
  // eigenvalues from rounding clamp to 0), then tr((C1 C2)^1/2) = sum sqrt(eig(C1^1/2 C2 C1^1/2)).
  const auto [w1, v1] = at::linalg_eigh(c1);
  const at::Tensor root1 = v1.matmul(at::diag(w1.clamp_min(0).sqrt())).matmul(v1.t());
  const at::Tensor inner = root1.matmul(c2).matmul(root1);
  const at::Tensor w = at::linalg_eigvalsh((inner + inner.t()) / 2);
  const double trace_root = w.clamp_min(0).sqrt().sum().item<double>();
  const double value = (mu1 - mu2).pow(2).sum().item<double>() + c1.trace().item<double>() + c2.trace().item<double>() - 2 * trace_root;
  return std::max(0.0, value);
}

double diversity(const at::Tensor& features, int64_t pairs, at::Generator& generator) {
  const at::Tensor x = as_matrix(features, "Diversity");
  const int64_t N = x.size(0);
  if (N < 2) throw DataError("Diversity: needs at least 2 motions, got " + std::to_string(N));
  if (pairs < 1) throw DataError("Diversity: pairs must be >= 1");
  // Pairs of distinct rows: i uniform, j uniform among the other N-1.
  const at::Tensor i = at::randint(0, N, {pairs}, generator, at::TensorOptions().dtype(at::kLong));
  const at::Tensor j = (i + at::randint(1, N, {pairs}, generator, at::TensorOptions().dtype(at::kLong))) % N;
  return (x.index_select(0, i) - x.index_select(0, j)).norm(2, 1).mean().item<double>();
}

double multimodality(const at::Tensor& samples, int64_t pairs, at::Generator& generator) {
  if (!samples.defined() || samples.dim() != 3 || samples.size(1) < 2 || samples.size(0) < 1) {
    throw DataError("MultiModality: expected [texts, samples >= 2, D] features");
  }
  if (pairs < 1) throw DataError("MultiModality: pairs must be >= 1");
  const at::Tensor x = samples.to(at::kDouble);
  const int64_t K = x.size(0), S = x.size(1);
  const auto opts = at::TensorOptions().dtype(at::kLong);
  const at::Tensor i = at::randint(0, S, {K, pairs}, generator, opts);
  const at::Tensor j = (i + at::randint(1, S, {K, pairs}, generator, opts)) % S;
  const int64_t D = x.size(2);
  const at::Tensor a = x.gather(1, i.unsqueeze(-1).expand({K, pairs, D})), b = x.gather(1, j.unsqueeze(-1).expand({K, pairs, D}));
  return (a - b).norm(2, -1).mean().item<double>();
}

at::Tensor jerk_curve(const at::Tensor& positions, double fps) {
  const at::Tensor j = motion::frame_jerk(positions, fps);  // [T-3, P]
  if (j.size(0) == 0) return at::zeros({0}, j.options());
  return std::get<0>(j.max(1));
}

JerkMetrics jerk_metrics(const at::Tensor& curves, double reference) {
  if (!curves.defined() || curves.dim() != 2 || curves.size(0) < 1 || curves.size(1) < 1) {
    throw DataError("jerk metrics: expected [sequences, window frames] jerk curves");
  }
  const at::Tensor mean = curves.to(at::kDouble).mean(0);
  JerkMetrics out;
  out.peak = mean.max().item<double>();
  out.area = (mean - reference).abs().sum().item<double>();
  return out;
}

nlohmann::json DistributionMetrics::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (size_t k = 0; k < r_precision.size(); ++k) j["r_precision_top" + std::to_string(k + 1)] = r_precision[k].to_json();
  if (fid) j["fid"] = fid->to_json();
  if (mm_dist) j["mm_dist"] = mm_dist->to_json();
  if (diversity) j["diversity"] = diversity->to_json();
  if (multimodality) j["multimodality"] = multimodality->to_json();
  return j;
}

DistributionMetrics distribution_metrics(const std::vector<at::Tensor>& generated, const std::vector<at::Tensor>& texts, const at::Tensor& real,
                                         const at::Tensor& samples, const MetricOptions& options) {
  if (generated.empty()) throw DataError("metrics: no generated features");
  if (!texts.empty() && texts.size() != generated.size()) throw DataError("metrics: one text feature set is needed per generated set");
  if (options.repeats < 1) throw DataError("metrics: repeats must be >= 1");
  for (size_t g = 0; g < generated.size(); ++g) {
    as_matrix(generated[g], "generated features");
    if (!texts.empty() && !texts[g].sizes().equals(generated[g].sizes())) {
      throw DataError("metrics: text features [" + std::to_string(texts[g].size(0)) + ", " + std::to_string(texts[g].dim() > 1 ? texts[g].size(1) : 0) +
                      "] do not match the generated features [" + std::to_string(generated[g].size(0)) + ", " + std::to_string(generated[g].size(1)) + "]");
    }
  }
  std::vector<std::vector<double>> top(static_cast<size_t>(texts.empty() ? 0 : options.top_k));
  std::vector<double> f, mm, div, mmod;
  for (int64_t r = 0; r < options.repeats; ++r) {
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(options.seed, "metrics/repeat-" + std::to_string(r)));
    const size_t g = static_cast<size_t>(r) % generated.size();
    if (!texts.empty()) {
      const std::vector<double> rp = r_precision(texts[g], generated[g], options.batch_size, options.top_k, gen);
      for (size_t k = 0; k < rp.size(); ++k) top[k].push_back(rp[k]);
      mm.push_back(mm_dist(texts[g], generated[g]));
    }
    if (real.defined()) f.push_back(fid(real, generated[g]));
    div.push_back(diversity(generated[g], options.diversity_pairs, gen));
    if (samples.defined()) mmod.push_back(multimodality(samples, options.multimodality_pairs, gen));
  }
  DistributionMetrics out;
  for (const auto& values : top) out.r_precision.push_back(confidence_interval(values));
  if (!f.empty()) out.fid = confidence_interval(f);
  if (!mm.empty()) out.mm_dist = confidence_interval(mm);
  out.diversity = confidence_interval(div);
  if (!mmod.empty()) out.multimodality = confidence_interval(mmod);
  return out;
}

}  // namespace interact2ar::evaluation
