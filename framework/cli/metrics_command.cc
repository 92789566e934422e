// `interact2ar metrics`: the distribution metrics of evaluation/metrics.h from precomputed
// feature arrays, so numbers can be compared with other codebases' evaluators.
//
//   metrics --generated B.npy [--real A.npy] [--text T.npy] [--repeats R] [--seed S]
//           [--batch-size 32] [--top-k 3] [--diversity-pairs 300] [--multimodality-pairs 10] [--json]
//
// B is [N, D] (one motion feature per row) or [N, S, D] (S >= 2 samples per text: MultiModality
// too; the other metrics use sample 0). T, when given, is [N, D]: row i is the text of motion i
// (R-Precision, MM Dist). A, when given, is the real motions' [M, D] (FID). Any float or integer
// dtype; computed in double.
#include <iomanip>
#include <iostream>

#include <ATen/ATen.h>

#include "cli_util.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/io/npy.h"

namespace interact2ar::cli {

namespace {

at::Tensor read_features(const std::string& file, const char* flag, int64_t min_dims, int64_t max_dims) {
  const io::NpyArray array = io::read_npy(file);
  if (array.type == io::NpyType::kUnicode || array.type == io::NpyType::kBool) {
    throw DataError(file + ": " + flag + " must be a numeric array, not " + io::to_string(array.type));
  }
  const at::Tensor t = array.tensor.to(at::kDouble);
  if (t.dim() < min_dims || t.dim() > max_dims) {
    throw DataError(file + ": " + flag + " must be " + (max_dims == 3 ? "[N, D] or [N, S, D]" : "[N, D]") + ", got " + std::to_string(t.dim()) + " dimensions");
  }
  return t;
}

}  // namespace

int metrics_command(const GlobalOptions&, const Args& args) {
  std::string real_file, generated_file, text_file;
  evaluation::MetricOptions mo;
  uint64_t seed = 0;
  bool json = false;
  po::options_description options("metrics options");
  options.add_options()
      ("generated", po::value<std::string>(&generated_file)->required(), "generated motion features, [N, D] or [N, S, D] .npy")
      ("real", po::value<std::string>(&real_file), "real motion features [M, D] .npy (FID)")
      ("text", po::value<std::string>(&text_file), "text features [N, D] .npy, row i the text of motion i (R-Precision, MM Dist)")
      ("repeats", po::value<int64_t>(&mo.repeats)->default_value(mo.repeats), "repeats of the randomised metrics")
      ("seed", po::value<uint64_t>(&seed)->default_value(0), "seed of the random draws")
      ("batch-size", po::value<int64_t>(&mo.batch_size)->default_value(mo.batch_size), "R-Precision batch size")
      ("top-k", po::value<int64_t>(&mo.top_k)->default_value(mo.top_k), "R-Precision top-1 .. top-k")
      ("diversity-pairs", po::value<int64_t>(&mo.diversity_pairs)->default_value(mo.diversity_pairs), "pairs for Diversity")
      ("multimodality-pairs", po::value<int64_t>(&mo.multimodality_pairs)->default_value(mo.multimodality_pairs), "pairs per text for MultiModality")
      ("json", po::bool_switch(&json), "print JSON instead of a table");
  po::variables_map vm;
  if (!parse_command("metrics", "metrics --generated B.npy [--real A.npy] [--text T.npy] [--repeats R] [--json]", args, options, {}, vm)) return 0;
  if (mo.repeats < 1) throw UsageError("metrics: --repeats must be >= 1, got " + std::to_string(mo.repeats));
  if (mo.batch_size < 2) throw UsageError("metrics: --batch-size must be >= 2");
  if (mo.top_k < 1 || mo.top_k > mo.batch_size) throw UsageError("metrics: --top-k must be in [1, --batch-size]");
  if (mo.diversity_pairs < 1 || mo.multimodality_pairs < 1) throw UsageError("metrics: pair counts must be >= 1");
  mo.seed = seed;
  const at::Tensor generated = read_features(generated_file, "--generated", 2, 3);
  const at::Tensor first = generated.dim() == 3 ? generated.select(1, 0) : generated;
  at::Tensor samples;
  if (generated.dim() == 3) {
    if (generated.size(1) < 2) throw DataError(generated_file + ": [N, S, D] features need S >= 2 samples per text for MultiModality");
    samples = generated;
  }
  std::vector<at::Tensor> texts;
  if (!text_file.empty()) {
    const at::Tensor t = read_features(text_file, "--text", 2, 2);
    if (!t.sizes().equals(first.sizes())) {
      throw DataError(text_file + ": --text has shape [" + std::to_string(t.size(0)) + ", " + std::to_string(t.size(1)) + "], the generated features [" +
                      std::to_string(first.size(0)) + ", " + std::to_string(first.size(1)) + "]: one text row per motion is needed");
    }
    texts.push_back(t);
  }
  at::Tensor real;
  if (!real_file.empty()) {
    real = read_features(real_file, "--real", 2, 2);
    if (real.size(1) != first.size(1)) {
      throw DataError(real_file + ": --real rows have " + std::to_string(real.size(1)) + " values, the generated " + std::to_string(first.size(1)));
    }
  }
  const evaluation::DistributionMetrics m = evaluation::distribution_metrics({first}, texts, real, samples, mo);
  if (json) {
    std::cout << nlohmann::json{{"metrics", m.to_json()}, {"generated", generated_file}, {"real", real_file}, {"text", text_file},
                                {"seed", seed}, {"repeats", mo.repeats}}.dump(2) << "\n";
    return 0;
  }
  auto row = [](const std::string& name, const evaluation::Interval& i) {
    std::cout << std::left << std::setw(22) << name << std::right << std::fixed << std::setprecision(4) << i.mean << " +/- " << i.half_width << "\n";
  };
  std::cout << "metric                mean +/- 1.96 std/sqrt(" << mo.repeats << ")\n";
  for (size_t k = 0; k < m.r_precision.size(); ++k) row("R-Precision top-" + std::to_string(k + 1), m.r_precision[k]);
  if (m.fid) row("FID", *m.fid);
  if (m.mm_dist) row("MM Dist", *m.mm_dist);
  if (m.diversity) row("Diversity", *m.diversity);
  if (m.multimodality) row("MultiModality", *m.multimodality);
  return 0;
}

}  // namespace interact2ar::cli
