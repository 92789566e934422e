#include "interact2ar/evaluation/metrics.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "interact2ar/errors.h"
#include "interact2ar/motion/quality.h"

namespace interact2ar::evaluation {

namespace {

at::Tensor as_matrix(const at::Tensor& x, const char* what) {
  if (!x.defined() || x.dim() != 2) throw DataError(std::string(what) + ": expected a [N, D] feature array");
  return x.to(at::kDouble).contiguous();
}

double mean_of(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// Sample variance (R - 1 in the denominator); 0 for one value.
double sample_variance(const std::vector<double>& v, double mean) {
  if (v.size() < 2) return 0;
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return ss / static_cast<double>(v.size() - 1);
}

// The continued fraction of the regularised incomplete beta function I_x(a, b), evaluated with
// the modified Lentz method; converges fast for x < (a + 1) / (a + b + 2).
double incomplete_beta_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  auto guard = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1.0, d = 1.0 / guard(1.0 - (a + b) * x / (a + 1.0)), h = d;
  for (int m = 1; m <= 500; ++m) {
    const double m2 = 2.0 * m;
    const double even = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 / guard(1.0 + even * d);
    c = guard(1.0 + even / c);
    h *= d * c;
    const double odd = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 / guard(1.0 + odd * d);
    c = guard(1.0 + odd / c);
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1.0) < 1e-15) break;
  }
  return h;
}

// The regularised incomplete beta function I_x(a, b), 0 <= x <= 1.
double regularized_incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double log_front = a * std::log(x) + b * std::log1p(-x) - (std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b));
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(log_front) * incomplete_beta_fraction(a, b, x) / a;
  return 1.0 - std::exp(log_front) * incomplete_beta_fraction(b, a, 1.0 - x) / b;
}

}  // namespace

nlohmann::json Interval::to_json() const {
  return {{"mean", mean}, {"ci95", half_width}, {"replications", replications()}, {"values", values}};
}

Interval Interval::from_json(const nlohmann::json& j, const std::string& what) {
  if (!j.is_object() || !j.contains("mean") || !j.contains("ci95") || !j.contains("values")) {
    throw DataError(what + ": expected {\"mean\", \"ci95\", \"values\"}");
  }
  Interval i;
  i.mean = j.at("mean").get<double>();
  i.half_width = j.at("ci95").get<double>();
  i.values = j.at("values").get<std::vector<double>>();
  return i;
}

Interval confidence_interval(const std::vector<double>& values) {
  if (values.empty()) throw DataError("confidence_interval: no values");
  Interval out;
  out.values = values;
  out.mean = mean_of(values);
  out.half_width = kZ95 * std::sqrt(sample_variance(values, out.mean) / static_cast<double>(values.size()));
  return out;
}

double student_t_two_sided_p(double t, double df) {
  if (!(df > 0)) throw DataError("Student's t: degrees of freedom must be > 0");
  if (!std::isfinite(t)) return 0.0;
  return regularized_incomplete_beta(df / 2.0, 0.5, df / (df + t * t));
}

WelchTest welch_test(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2) throw DataError("Welch's test: each side needs at least 2 replications");
  const double ma = mean_of(a), mb = mean_of(b);
  const double va = sample_variance(a, ma) / static_cast<double>(a.size()), vb = sample_variance(b, mb) / static_cast<double>(b.size());
  WelchTest w;
  if (va + vb == 0) {
    w.p = ma == mb ? 1.0 : 0.0;
    w.t = ma == mb ? 0.0 : (ma > mb ? INFINITY : -INFINITY);
    return w;
  }
  w.t = (ma - mb) / std::sqrt(va + vb);
  w.df = (va + vb) * (va + vb) /
         (va * va / static_cast<double>(a.size() - 1) + vb * vb / static_cast<double>(b.size() - 1));
  w.p = student_t_two_sided_p(w.t, w.df);
  return w;
}

at::Tensor euclidean_distances(const at::Tensor& a, const at::Tensor& b) {
  const at::Tensor x = as_matrix(a, "euclidean_distances"), y = as_matrix(b, "euclidean_distances");
  if (x.size(1) != y.size(1)) throw DataError("euclidean_distances: feature widths differ (" + std::to_string(x.size(1)) + " and " + std::to_string(y.size(1)) + ")");
  // |x|^2 + |y|^2 - 2 x.y, clamped: rounding can make it slightly negative.
  const at::Tensor d2 = x.pow(2).sum(1, true) + y.pow(2).sum(1).unsqueeze(0) - 2 * x.matmul(y.t());
  return d2.clamp_min(0).sqrt();
}

std::vector<int64_t> caption_ids(const std::vector<std::string>& texts) {
  std::map<std::string, int64_t> ids;
  std::vector<int64_t> out;
  for (const std::string& t : texts) out.push_back(ids.emplace(t, static_cast<int64_t>(ids.size())).first->second);
  return out;
}

std::vector<std::vector<int64_t>> caption_batches(const std::vector<int64_t>& captions, int64_t batch_size, at::Generator& generator) {
  if (batch_size < 2) throw DataError("R-Precision: batch_size must be >= 2");
  const int64_t N = static_cast<int64_t>(captions.size());
  const at::Tensor order = at::randperm(N, generator, at::TensorOptions().dtype(at::kLong));
  struct Open {
    std::vector<int64_t> rows;
    std::set<int64_t> captions;
  };
  std::vector<Open> open;
  std::vector<std::vector<int64_t>> full;
  const int64_t* o = order.data_ptr<int64_t>();
  for (int64_t k = 0; k < N; ++k) {
    const int64_t row = o[k], caption = captions[static_cast<size_t>(row)];
    auto fits = std::find_if(open.begin(), open.end(), [&](const Open& b) { return b.captions.count(caption) == 0; });
    if (fits == open.end()) fits = open.insert(open.end(), Open{});
    fits->rows.push_back(row);
    fits->captions.insert(caption);
    if (static_cast<int64_t>(fits->rows.size()) == batch_size) {
      full.push_back(std::move(fits->rows));
      open.erase(fits);
    }
  }
  if (full.empty()) {
    throw DataError("R-Precision: needs at least one full batch of " + std::to_string(batch_size) + " motions with distinct captions, got " +
                    std::to_string(N) + " motions");
  }
  return full;
}

std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion, const std::vector<std::vector<int64_t>>& batches,
                                int64_t top_k) {
  const at::Tensor t = as_matrix(text, "R-Precision texts"), m = as_matrix(motion, "R-Precision motions");
  if (t.sizes() != m.sizes()) throw DataError("R-Precision: texts and motions differ in shape");
  if (batches.empty()) throw DataError("R-Precision: no batches");
  std::vector<double> hits(static_cast<size_t>(top_k), 0.0);
  int64_t rows = 0;
  for (const std::vector<int64_t>& batch : batches) {
    if (top_k < 1 || top_k > static_cast<int64_t>(batch.size())) throw DataError("R-Precision: top_k must be in [1, batch size]");
    const at::Tensor index = at::tensor(batch, at::kLong);
    const at::Tensor d = euclidean_distances(t.index_select(0, index), m.index_select(0, index));  // [text, motion]
    // Rank of each text's own motion: motions strictly nearer than it (ties count in its favour).
    const at::Tensor rank = (d < d.diagonal().unsqueeze(1)).sum(1);
    for (int64_t k = 0; k < top_k; ++k) hits[static_cast<size_t>(k)] += (rank <= k).sum().item<double>();
    rows += static_cast<int64_t>(batch.size());
  }
  for (double& h : hits) h /= static_cast<double>(rows);
  return hits;
}

std::vector<double> r_precision(const at::Tensor& text, const at::Tensor& motion, const std::vector<int64_t>& captions, int64_t batch_size,
                                int64_t top_k, at::Generator& generator) {
  if (top_k < 1 || top_k > batch_size) throw DataError("R-Precision: top_k must be in [1, batch_size]");
  if (static_cast<int64_t>(captions.size()) != text.size(0)) {
    throw DataError("R-Precision: " + std::to_string(captions.size()) + " caption ids for " + std::to_string(text.size(0)) + " texts");
  }
  return r_precision(text, motion, caption_batches(captions, batch_size, generator), top_k);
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

at::Tensor jerk_curves(const at::Tensor& positions) { return motion::frame_jerk(positions, 1.0); }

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

MetricValues replication_metrics(const ReplicationFeatures& f, const MetricOptions& options, at::Generator& generator) {
  const at::Tensor generated = as_matrix(f.generated, "generated features");
  MetricValues out;
  if (f.texts.defined()) {
    if (!f.texts.sizes().equals(generated.sizes())) {
      throw DataError("metrics: text features [" + std::to_string(f.texts.size(0)) + ", " + std::to_string(f.texts.dim() > 1 ? f.texts.size(1) : 0) +
                      "] do not match the generated features [" + std::to_string(generated.size(0)) + ", " + std::to_string(generated.size(1)) + "]");
    }
    const std::vector<double> rp = r_precision(f.texts, generated, f.captions, options.batch_size, options.top_k, generator);
    for (size_t k = 0; k < rp.size(); ++k) out["r_precision_top" + std::to_string(k + 1)] = rp[k];
    out["mm_dist"] = mm_dist(f.texts, generated);
  }
  if (f.real.defined()) out["fid"] = fid(f.real, generated);
  out["diversity"] = diversity(generated, options.diversity_pairs, generator);
  if (f.samples.defined()) out["multimodality"] = multimodality(f.samples, options.multimodality_pairs, generator);
  return out;
}

void Replications::add(const MetricValues& values) { replications_.push_back(values); }

std::map<std::string, Interval> Replications::intervals() const {
  std::map<std::string, std::vector<double>> series;
  for (const MetricValues& r : replications_)
    for (const auto& [key, value] : r) series[key].push_back(value);
  std::map<std::string, Interval> out;
  for (const auto& [key, values] : series) {
    if (values.size() != replications_.size()) {
      throw DataError("metrics: " + key + " is missing from " + std::to_string(replications_.size() - values.size()) + " of " +
                      std::to_string(replications_.size()) + " replications");
    }
    out[key] = confidence_interval(values);
  }
  return out;
}

nlohmann::json Replications::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, interval] : intervals()) j[key] = interval.to_json();
  return j;
}

}  // namespace interact2ar::evaluation
