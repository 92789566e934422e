// `interact2ar bench data-parallel [--preset=small|paper] [--model=M] [--batch=B] [--frames=T]
// [--steps=K] [--precision=fp32|bf16]`: one data-parallel training step of the diffusion model
// as `train` takes it (training/data_parallel.h): every rank computes its rows of a global batch
// of B two-person crops of T frames (diffusion_forward_backward with the full loss), the ranks sum
// gradients during the backward pass (OverlappedGradientSum; --no-overlap: after it, in one
// bucketed all-reduce with the loss terms), and AdamW steps. Run it alone (one process,
// --threads N) and under `interact2ar launch` with the same global batch to compare. Rank 0
// prints one JSON line: seconds per step split into compute (forward and backward, with the
// overlapped all-reduce), all-reduce (what is left after backward) and optimizer, the
// gradient's size and, without overlap, the bus bandwidth 2 (W - 1) / W * bytes / all-reduce seconds.
#include <torch/torch.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/threads.h"
#include "interact2ar/training/data_parallel.h"
#include "interact2ar/training/diffusion_batch.h"
#include "interact2ar/training/diffusion_step.h"
#include "interact2ar/training/distributed.h"

namespace interact2ar::cli {

namespace {

constexpr int64_t kPersons = 2;

struct Settings {
  std::string preset = "small", model = "multihead", precision = "bf16";
  int64_t batch = 16, frames = 54, steps = 3;
  bool overlap = true;
};

// A global batch of random crops; every rank draws the same from one seed. The texts name the
// rows' conditions in `conditions` (a frozen text encoder's vectors).
training::DiffusionBatch random_batch(const Settings& s, int64_t condition_dims, std::unordered_map<std::string, torch::Tensor>& conditions) {
  torch::manual_seed(7);
  training::DiffusionBatch b;
  b.x0 = torch::randn({s.batch, s.frames, kPersons, motion::kFeatures}) * 0.5;
  b.noise = torch::randn_like(b.x0);
  b.timesteps = torch::randint(0, diffusion::kTrainingSteps, {s.batch}, torch::kLong);
  b.x_t = b.x0 * 0.7 + b.noise * 0.7;
  b.valid = torch::ones({s.batch, s.frames}, torch::kBool);
  b.keep_condition = torch::ones({s.batch}, torch::kBool);
  for (int64_t r = 0; r < s.batch; ++r) {
    b.texts.push_back("row " + std::to_string(r));
    conditions[b.texts.back()] = torch::randn({condition_dims});
  }
  return b;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Settings parse(const Args& args) {
  Settings s;
  po::options_description options("bench data-parallel options");
  options.add_options()
      ("preset", po::value<std::string>(&s.preset)->default_value(s.preset), "denoiser preset: small or paper")
      ("model", po::value<std::string>(&s.model)->default_value(s.model), "denoiser: multihead or intergen")
      ("precision", po::value<std::string>(&s.precision)->default_value(s.precision), "fp32 or bf16 (autocast forward, as train's precision)")
      ("batch", po::value<int64_t>(&s.batch)->default_value(s.batch), "global batch: rows over all ranks")
      ("frames", po::value<int64_t>(&s.frames)->default_value(s.frames), "frames per crop")
      ("steps", po::value<int64_t>(&s.steps)->default_value(s.steps), "timed steps (after one warm-up)")
      ("no-overlap", "sum the gradients after the backward pass instead of during it");
  po::variables_map vm;
  if (!parse_command("bench data-parallel", "bench data-parallel [--preset=P --model=M --precision=fp32|bf16 --batch=B --frames=T --steps=K]", args,
                     options, {}, vm)) {
    s.steps = 0;
    return s;
  }
  if (s.preset != "small" && s.preset != "paper") throw UsageError("bench data-parallel: --preset must be small or paper, got '" + s.preset + "'");
  if (s.model != "multihead" && s.model != "intergen") throw UsageError("bench data-parallel: --model must be multihead or intergen, got '" + s.model + "'");
  if (s.precision != "fp32" && s.precision != "bf16") throw UsageError("bench data-parallel: --precision must be fp32 or bf16, got '" + s.precision + "'");
  if (s.batch < 1 || s.frames < 2 || s.steps < 1) throw UsageError("bench data-parallel: --batch >= 1, --frames >= 2 and --steps >= 1");
  s.overlap = vm.count("no-overlap") == 0;
  return s;
}

}  // namespace

int bench_data_parallel(const GlobalOptions& global, const Args& args) {
  const Settings s = parse(args);
  if (s.steps == 0) return 0;  // --help
  const training::WorldSpec world = training::world_from_environment();
  std::unique_ptr<training::ProcessGroup> group;
  if (world.size > 1) group = std::make_unique<training::ProcessGroup>(world);
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  torch::manual_seed(1);
  std::unique_ptr<Denoiser> denoiser = registry.create_as<Denoiser>({{"type", "denoiser." + s.model}, {"preset", s.preset}, {"dropout", 0.0}}, "--model");
  denoiser->module().train();
  std::vector<torch::Tensor> params = denoiser->module().parameters();
  training::start_from_rank0(group.get(), params);
  torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(1e-4).weight_decay(2e-5));
  std::unordered_map<std::string, torch::Tensor> conditions;
  const training::DiffusionBatch batch = random_batch(s, denoiser->condition_dims(), conditions);
  const training::ShardRows rows = training::rows_of_rank(group.get(), s.batch);
  const training::DiffusionBatch mine = training::batch_rows(batch, rows.begin, rows.count);
  training::DiffusionStepModel model{nullptr, denoiser.get(), &conditions};
  training::DiffusionStepOptions options;
  options.bf16 = s.precision == "bf16";
  options.mean = torch::zeros({motion::kFeatures});
  options.std = torch::ones({motion::kFeatures});
  options.group = group.get();
  std::unique_ptr<training::OverlappedGradientSum> overlap;
  if (group && s.overlap) overlap = std::make_unique<training::OverlappedGradientSum>(*group, params);
  options.overlap = overlap.get();
  const std::vector<torch::Tensor> unsummed = overlap ? std::vector<torch::Tensor>() : params;

  double compute = 0, reduce = 0, optimise = 0, loss = 0;
  for (int64_t k = 0; k <= s.steps; ++k) {
    auto start = std::chrono::steady_clock::now();
    optimizer.zero_grad();
    std::vector<double> values = {training::diffusion_forward_backward(mine, model, options).total.item<double>()};
    const double c = seconds_since(start);
    start = std::chrono::steady_clock::now();
    training::sum_over_ranks(group.get(), unsummed, values, false);
    const double r = seconds_since(start);
    start = std::chrono::steady_clock::now();
    optimizer.step();
    const double o = seconds_since(start);
    if (k == 0) continue;  // warm-up: the optimizer's state and the allocator's pools
    compute += c;
    reduce += r;
    optimise += o;
    loss = values.front();
  }
  int64_t gradient_bytes = 0;
  for (const auto& p : params) gradient_bytes += static_cast<int64_t>(p.numel()) * 4;
  const double K = static_cast<double>(s.steps), W = static_cast<double>(world.size);
  if (world.rank == 0) {
    std::cout << nlohmann::json{{"world_size", world.size}, {"threads_per_rank", configured_threads()}, {"model", s.model}, {"preset", s.preset},
                                {"precision", s.precision}, {"overlap", overlap != nullptr}, {"global_batch", s.batch}, {"frames", s.frames}, {"steps", s.steps},
                                {"parameters", gradient_bytes / 4}, {"gradient_mib", static_cast<double>(gradient_bytes) / (1 << 20)},
                                {"seconds_per_step", (compute + reduce + optimise) / K}, {"compute_seconds", compute / K},
                                {"allreduce_seconds", reduce / K}, {"optimizer_seconds", optimise / K},
                                {"allreduce_bus_gb_per_s", world.size > 1 && !overlap ? 2 * (W - 1) / W * static_cast<double>(gradient_bytes) / (reduce / K) / 1e9 : 0.0},
                                {"last_loss", loss}}
                     .dump()
              << std::endl;
  }
  return 0;
}

}  // namespace interact2ar::cli
