// `interact2ar bench denoiser [--preset=small|paper] [--model=multihead|intergen]`: the speed of
// the diffusion denoiser, in fp32 and in bf16 (CPU autocast, oneDNN kernels):
//   peak      a 2048^3 matmul: the machine's achievable GFLOP/s in that dtype, measured here
//   forward   one forward of a 54-frame two-person window (batch 1)
//   train     one training step: forward, the full diffusion loss, backward, AdamW (batch 16)
//   sample    10 DDIM steps with guidance (one doubled batch per step) of a 30-frame window,
//             reported as generated frames per second (batch 1)
// GFLOP/s counts the matmul work of the network, estimated from its configuration (linear
// layers and attention products; a training step as 3x the forward), and is also shown as a
// fraction of the peak of the same run.
#include <benchmark/benchmark.h>

#include <torch/torch.h>

#include <iostream>

#include "cli_util.h"
#include "interact2ar/autocast.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/sampling.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/suggest.h"

namespace interact2ar::cli {

namespace {

// The benchmarks measure a dyad, the paper's setting.
constexpr int64_t kPersons = 2;

struct DenoiserBench {
  std::unique_ptr<PluginRegistry> registry;
  std::unique_ptr<Denoiser> denoiser;
  double peak[2] = {0, 0};  // GFLOP/s, fp32 and bf16
};
DenoiserBench& bench() {
  static DenoiserBench b;
  return b;
}

// Matmul FLOPs of a cooperative stack of `blocks` blocks of width d and feed-forward f on
// B samples of P people with L tokens each.
double stack_flops(const nlohmann::json& c, const std::string& prefix, double B, double P, double L) {
  const double n = c.at(prefix + "blocks").get<double>(), d = c.at(prefix + "latent").get<double>(), f = c.at(prefix + "ff").get<double>();
  const double N = B * P * L;
  const double linear = 16 * N * d * d + 4 * N * d * f;        // self q,k,v,o; cross q,k,v,o; feed-forward
  const double attention = 4 * N * L * d + 4 * N * P * L * d;  // QK^T and AV, self and cross
  return n * (linear + attention);
}

double forward_flops(const nlohmann::json& c, double B, double T, double P) {
  const double N = B * P * T;
  if (c.at("type") == "denoiser.intergen") {
    const double d = c.at("latent").get<double>();
    return 2 * N * motion::kFeatures * d + stack_flops(c, "", B, P, T) + 2 * N * d * motion::kFeatures;
  }
  const double e = c.at("encoder_latent").get<double>();
  double flops = 2 * N * motion::kFeatures * e + stack_flops(c, "encoder_", B, P, T);
  const std::pair<const char*, double> heads[] = {{"trajectory_", 9}, {"body_", 126}, {"hands_", 180}};
  for (const auto& [h, out] : heads) {
    const double d = c.at(std::string(h) + "latent").get<double>();
    flops += 2 * N * e * d + stack_flops(c, h, B, P, T) + 2 * N * d * out;
  }
  return flops;
}

DenoiserInput window(int64_t B, int64_t T) {
  DenoiserInput in;
  in.x_t = torch::randn({B, T, kPersons, motion::kFeatures});
  in.timesteps = torch::randint(0, 1000, {B}, torch::kLong);
  in.condition = torch::randn({B, bench().denoiser->condition_dims()});
  in.keep_condition = torch::ones({B}, torch::kBool);
  return in;
}

// Times `body` per iteration and reports GFLOP/s and the fraction of this run's peak.
template <typename Body>
double timed(benchmark::State& state, double flops, bool bf16, Body body) {
  const auto start = std::chrono::steady_clock::now();
  int64_t iterations = 0;
  for (auto _ : state) {
    body();
    ++iterations;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double rate = flops * static_cast<double>(iterations) / seconds / 1e9;
  state.counters["GFLOP/s"] = rate;
  if (bench().peak[bf16 ? 1 : 0] > 0) state.counters["of_peak"] = rate / bench().peak[bf16 ? 1 : 0];
  return rate;
}

// The peak the other figures are compared with; registered first for each dtype.
void BM_Peak(benchmark::State& state) {
  const bool bf16 = state.range(0) == 1;
  const int64_t n = 2048;
  const torch::Tensor a = torch::randn({n, n}).to(bf16 ? torch::kBFloat16 : torch::kFloat);
  const torch::Tensor b = torch::randn({n, n}).to(a.scalar_type());
  torch::NoGradGuard no_grad;
  const double rate = timed(state, 2.0 * n * n * n, bf16, [&] { benchmark::DoNotOptimize(torch::matmul(a, b).data_ptr()); });
  bench().peak[bf16 ? 1 : 0] = rate;
}

void BM_Forward(benchmark::State& state) {
  const bool bf16 = state.range(0) == 1;
  Denoiser& d = *bench().denoiser;
  d.module().eval();
  const DenoiserInput in = window(1, 54);
  torch::NoGradGuard no_grad;
  ScopedBf16Autocast p(bf16);
  timed(state, forward_flops(d.config(), 1, 54, kPersons), bf16, [&] { benchmark::DoNotOptimize(d.forward(in).data_ptr()); });
}

void BM_TrainStep(benchmark::State& state) {
  const bool bf16 = state.range(0) == 1;
  Denoiser& d = *bench().denoiser;
  d.module().train();
  torch::optim::AdamW optimizer(d.module().parameters(), torch::optim::AdamWOptions(1e-4).weight_decay(2e-5));
  const DenoiserInput in = window(16, 54);
  const torch::Tensor target = torch::randn({16, 54, kPersons, motion::kFeatures}) * 0.1;
  const torch::Tensor mean = torch::zeros({motion::kFeatures}), std = torch::ones({motion::kFeatures});
  auto step = [&] {
    optimizer.zero_grad();
    torch::Tensor loss;
    {
      ScopedBf16Autocast p(bf16);
      loss = diffusion::diffusion_losses(d.forward(in).to(torch::kFloat), target, mean, std, {}, diffusion::LossOptions{}).total;
    }
    loss.backward();
    optimizer.step();
  };
  step();  // the optimizer's state and the allocator's pools exist before timing starts
  timed(state, 3 * forward_flops(d.config(), 16, 54, kPersons), bf16, step);
}

void BM_Sample(benchmark::State& state) {
  const bool bf16 = state.range(0) == 1;
  Denoiser& d = *bench().denoiser;
  d.module().eval();
  const diffusion::CosineSchedule schedule;
  const torch::Tensor condition = torch::randn({1, d.condition_dims()});
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    return denoise_with_condition(d, x, t, keep, condition);
  };
  diffusion::DdimOptions o;
  o.steps = 10;
  o.guidance = SamplerSettings::kGuidance;
  diffusion::pair_halves(o);  // as the sampler runs the two guidance halves
  at::Generator g = at::detail::createCPUGenerator(1);
  torch::NoGradGuard no_grad;
  ScopedBf16Autocast p(bf16);
  timed(state, 10 * forward_flops(d.config(), 2, 30, kPersons), bf16, [&] { benchmark::DoNotOptimize(diffusion::ddim_sample(schedule, call, {1, 30, kPersons, motion::kFeatures}, o, g).data_ptr()); });
  state.counters["frames/s"] = benchmark::Counter(30, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int bench_denoiser(const GlobalOptions& global, const Args& args) {
  std::string preset = "small", model = "multihead";
  std::vector<std::string> storage = {"interact2ar bench denoiser"};
  for (const std::string& a : args) {
    if (a.rfind("--preset=", 0) == 0) preset = a.substr(9);
    else if (a.rfind("--model=", 0) == 0) model = a.substr(8);
    else if (a.rfind("--benchmark_", 0) == 0) storage.push_back(a);
    else throw UsageError("bench denoiser: unknown argument '" + a + "' (--preset=small|paper, --model=multihead|intergen, --benchmark_*)");
  }
  if (preset != "small" && preset != "paper") throw UsageError("bench denoiser: --preset must be small or paper, got '" + preset + "'");
  if (model != "multihead" && model != "intergen") throw UsageError("bench denoiser: --model must be multihead or intergen, got '" + model + "'" + did_you_mean(model, {"multihead", "intergen"}));
  bench().registry = std::make_unique<PluginRegistry>();
  load_plugins(*bench().registry, global.plugin_dirs);
  bench().denoiser = bench().registry->create_as<Denoiser>({{"type", "denoiser." + model}, {"preset", preset}}, "--model");
  int64_t parameters = 0;
  for (const auto& p : bench().denoiser->module().parameters()) parameters += p.numel();
  std::cout << "denoiser." << model << " preset " << preset << ": " << parameters << " parameters, "
            << forward_flops(bench().denoiser->config(), 1, 54, kPersons) / 1e9 << " GFLOP per forward of 54 frames x 2 people\n";
  for (int bf16 = 0; bf16 < 2; ++bf16) {
    const std::string tag = bf16 ? "bf16" : "fp32";
    benchmark::RegisterBenchmark(("denoiser/" + tag + "/matmul_peak_2048").c_str(), BM_Peak)->Arg(bf16)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("denoiser/" + tag + "/forward_54x2").c_str(), BM_Forward)->Arg(bf16)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("denoiser/" + tag + "/train_step_16x54x2").c_str(), BM_TrainStep)->Arg(bf16)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("denoiser/" + tag + "/sample_10steps_guided_30x2").c_str(), BM_Sample)->Arg(bf16)->Unit(benchmark::kMillisecond)->UseRealTime();
  }
  run_registered_benchmarks(storage);
  bench().denoiser.reset();
  return 0;
}

}  // namespace interact2ar::cli
