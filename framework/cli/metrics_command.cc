// `interact2ar metrics`: the distribution metrics of evaluation/metrics.h from precomputed
// feature arrays, so numbers can be compared with other codebases' evaluators.
//
//   metrics --generated B.npy [--real A.npy] [--text T.npy] [--captions C.npy] [--draws R]
//           [--seed S] [--batch-size 32] [--top-k 3] [--diversity-pairs 300]
//           [--multimodality-pairs 10] [--json]
//
// B is [N, D] (one motion feature per row) or [N, S, D] (S >= 2 samples per text: MultiModality
// too; the other metrics use sample 0). T, when given, is [N, D]: row i is the text of motion i
// (R-Precision, MM Dist); C the [N] integer caption ids (equal ids: the same caption, never in
// one R-Precision batch; without it every row is its own caption). A, when given, is the real
// motions' [M, D] (FID). Any float or integer dtype; computed in double. One set of features is
// one replication: the R draws redo only the random parts (R-Precision batches, pairs), so their
// interval is not a replication interval (evaluate makes those).
#include <iomanip>
#include <iostream>

#include <ATen/ATen.h>

#include "cli_util.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluation/report.h"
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
  std::string real_file, generated_file, text_file, captions_file;
  evaluation::MetricOptions mo;
  int64_t draws = 20;
  uint64_t seed = 0;
  bool json = false;
  po::options_description options("metrics options");
  options.add_options()
      ("generated", po::value<std::string>(&generated_file)->required(), "generated motion features, [N, D] or [N, S, D] .npy")
      ("real", po::value<std::string>(&real_file), "real motion features [M, D] .npy (FID)")
      ("text", po::value<std::string>(&text_file), "text features [N, D] .npy, row i the text of motion i (R-Precision, MM Dist)")
      ("captions", po::value<std::string>(&captions_file), "caption ids [N] .npy (integers; equal ids never share an R-Precision batch)")
      ("draws", po::value<int64_t>(&draws)->default_value(draws), "draws of the random parts (batches, pairs) on these features")
      ("seed", po::value<uint64_t>(&seed)->default_value(0), "seed of the random draws")
      ("batch-size", po::value<int64_t>(&mo.batch_size)->default_value(mo.batch_size), "R-Precision batch size")
      ("top-k", po::value<int64_t>(&mo.top_k)->default_value(mo.top_k), "R-Precision top-1 .. top-k")
      ("diversity-pairs", po::value<int64_t>(&mo.diversity_pairs)->default_value(mo.diversity_pairs), "pairs for Diversity")
      ("multimodality-pairs", po::value<int64_t>(&mo.multimodality_pairs)->default_value(mo.multimodality_pairs), "pairs per text for MultiModality")
      ("json", po::bool_switch(&json), "print JSON instead of a table");
  po::variables_map vm;
  if (!parse_command("metrics", "metrics --generated B.npy [--real A.npy] [--text T.npy] [--captions C.npy] [--draws R] [--json]", args, options, {}, vm)) return 0;
  if (draws < 1) throw UsageError("metrics: --draws must be >= 1, got " + std::to_string(draws));
  if (mo.batch_size < 2) throw UsageError("metrics: --batch-size must be >= 2");
  if (mo.top_k < 1 || mo.top_k > mo.batch_size) throw UsageError("metrics: --top-k must be in [1, --batch-size]");
  if (mo.diversity_pairs < 1 || mo.multimodality_pairs < 1) throw UsageError("metrics: pair counts must be >= 1");
  const at::Tensor generated = read_features(generated_file, "--generated", 2, 3);
  evaluation::ReplicationFeatures f;
  f.generated = generated.dim() == 3 ? generated.select(1, 0) : generated;
  const at::Tensor& first = f.generated;
  if (generated.dim() == 3) {
    if (generated.size(1) < 2) throw DataError(generated_file + ": [N, S, D] features need S >= 2 samples per text for MultiModality");
    f.samples = generated;
  }
  if (!text_file.empty()) {
    f.texts = read_features(text_file, "--text", 2, 2);
    if (!f.texts.sizes().equals(first.sizes())) {
      throw DataError(text_file + ": --text has shape [" + std::to_string(f.texts.size(0)) + ", " + std::to_string(f.texts.size(1)) + "], the generated features [" +
                      std::to_string(first.size(0)) + ", " + std::to_string(first.size(1)) + "]: one text row per motion is needed");
    }
    for (int64_t i = 0; i < first.size(0); ++i) f.captions.push_back(i);
  }
  if (!captions_file.empty()) {
    if (text_file.empty()) throw UsageError("metrics: --captions needs --text");
    const io::NpyArray ids = io::read_npy(captions_file);
    const at::Tensor c = ids.tensor;
    if (c.dim() != 1 || c.size(0) != first.size(0) || at::isFloatingType(c.scalar_type()) || ids.type == io::NpyType::kBool) {
      throw DataError(captions_file + ": --captions must be [" + std::to_string(first.size(0)) + "] integers, one per motion");
    }
    const at::Tensor longs = c.to(at::kLong).contiguous();
    f.captions.assign(longs.data_ptr<int64_t>(), longs.data_ptr<int64_t>() + longs.numel());
  }
  if (!real_file.empty()) {
    f.real = read_features(real_file, "--real", 2, 2);
    if (f.real.size(1) != first.size(1)) {
      throw DataError(real_file + ": --real rows have " + std::to_string(f.real.size(1)) + " values, the generated " + std::to_string(first.size(1)));
    }
  }
  at::Generator gen = at::detail::createCPUGenerator(seed);
  evaluation::Replications repeated;
  for (int64_t r = 0; r < draws; ++r) repeated.add(evaluation::replication_metrics(f, mo, gen));
  const std::map<std::string, evaluation::Interval> m = repeated.intervals();
  if (json) {
    std::cout << nlohmann::json{{"metrics", repeated.to_json()}, {"generated", generated_file}, {"real", real_file}, {"text", text_file},
                                {"captions", captions_file}, {"seed", seed}, {"draws", draws}}.dump(2) << "\n";
    return 0;
  }
  std::cout << "metric                mean +/- 1.96 s/sqrt(" << draws << ") over draws of the random parts\n";
  for (const evaluation::ReportColumn& c : evaluation::distribution_columns()) {
    if (!m.count(c.key)) continue;
    const evaluation::Interval& i = m.at(c.key);
    std::cout << std::left << std::setw(22) << c.label << std::right << std::fixed << std::setprecision(4) << i.mean << " +/- " << i.half_width << "\n";
  }
  return 0;
}

}  // namespace interact2ar::cli
