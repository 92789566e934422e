// The metrics of evaluation/metrics.h against an independent numpy/scipy computation of the same
// definitions (metrics_reference.py, run with Debian's python3-numpy and python3-scipy).
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cstdlib>
#include <fstream>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "../framework/test_util.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/io/npy.h"

namespace interact2ar::evaluation {
namespace {

using testing::TempDir;

void save(const TempDir& dir, const std::string& name, const at::Tensor& x) {
  io::write_npy(dir.path() / (name + ".npy"), io::NpyArray::from_tensor(x.contiguous()));
}

nlohmann::json run_reference(const TempDir& dir) {
  const std::string cmd = std::string(PYTHON3) + " " + METRICS_REFERENCE_SCRIPT + " " + dir.path().string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd;
  std::ifstream in(dir.path() / "reference.json");
  return nlohmann::json::parse(in);
}

TEST(MetricsReference, EveryMetricMatchesNumpyAndScipy) {
  TempDir dir;
  at::Generator gen = at::detail::createCPUGenerator(21);
  const int64_t N = 96, D = 6;
  const at::Tensor text = at::randn({N, D}, gen, at::kDouble);
  const at::Tensor motion = text + 0.8 * at::randn({N, D}, gen, at::kDouble);
  const at::Tensor real = at::randn({150, D}, gen, at::kDouble) * 1.3 + 0.2;
  std::vector<int64_t> captions;
  for (int64_t i = 0; i < N; ++i) captions.push_back(i % 40);  // repeated captions
  const std::vector<std::vector<int64_t>> batches = caption_batches(captions, 32, gen);
  at::Tensor batch_rows = at::zeros({static_cast<int64_t>(batches.size()), 32}, at::kLong);
  for (size_t b = 0; b < batches.size(); ++b) batch_rows[static_cast<int64_t>(b)].copy_(at::tensor(batches[b], at::kLong));
  const at::Tensor samples = at::randn({5, 4, D}, gen, at::kDouble);
  at::Tensor positions = at::randn({12, 2, 55, 3}, gen, at::kDouble).cumsum(0) * 0.01;
  const at::Tensor windows = at::rand({10, 7}, gen, at::kDouble);
  const double jerk_reference = 0.4;
  const at::Tensor a = at::randn({20}, gen, at::kDouble) + 0.5, b = at::randn({12}, gen, at::kDouble) * 2;
  for (const auto& [name, x] : std::vector<std::pair<std::string, at::Tensor>>{
           {"text", text}, {"motion", motion}, {"real", real}, {"batches", batch_rows}, {"samples", samples}, {"positions", positions},
           {"windows", windows}, {"jerk_reference", at::tensor(jerk_reference, at::kDouble)}, {"welch_a", a}, {"welch_b", b}}) {
    save(dir, name, x);
  }
  const nlohmann::json ref = run_reference(dir);

  const std::vector<double> rp = r_precision(text, motion, batches, 3);
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(rp[k], ref["r_precision"][k].get<double>(), 1e-12) << "top-" << k + 1;
  EXPECT_NEAR(mm_dist(text, motion), ref["mm_dist"].get<double>(), 1e-12);
  EXPECT_NEAR(fid(real, motion), ref["fid"].get<double>(), 1e-8);
  // Random pairs: many of them average to the exact expectation over distinct pairs.
  EXPECT_NEAR(diversity(motion, 400000, gen), ref["diversity_expectation"].get<double>(), 5e-3);
  EXPECT_NEAR(multimodality(samples, 200000, gen), ref["multimodality_expectation"].get<double>(), 5e-3);
  const at::Tensor curves = jerk_curves(positions);
  ASSERT_EQ(curves.size(0), 9);
  for (int64_t t = 0; t < 9; ++t)
    for (int64_t p = 0; p < 2; ++p) EXPECT_NEAR(curves[t][p].item<double>(), ref["jerk_curves"][t][p].get<double>(), 1e-12);
  const JerkMetrics j = jerk_metrics(windows, jerk_reference);
  EXPECT_NEAR(j.peak, ref["peak_jerk"].get<double>(), 1e-12);
  EXPECT_NEAR(j.area, ref["area_under_jerk"].get<double>(), 1e-12);
  auto values = [](const at::Tensor& x) { return std::vector<double>(x.data_ptr<double>(), x.data_ptr<double>() + x.numel()); };
  const Interval i = confidence_interval(values(a));
  EXPECT_NEAR(i.mean, ref["interval"][0].get<double>(), 1e-12);
  EXPECT_NEAR(i.half_width, ref["interval"][1].get<double>(), 1e-12);
  const WelchTest w = welch_test(values(a), values(b));
  EXPECT_NEAR(w.t, ref["welch"][0].get<double>(), 1e-10);
  EXPECT_NEAR(w.p, ref["welch"][1].get<double>(), 1e-8);
}

}  // namespace
}  // namespace interact2ar::evaluation
