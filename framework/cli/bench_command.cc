// `interact2ar bench <suite>`: Google Benchmark suites for the speed targets recorded in the
// README. Any --benchmark_* flag is passed through (e.g. --benchmark_min_time=2).
#include <benchmark/benchmark.h>

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <iostream>

#include "cli_util.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/suggest.h"

namespace interact2ar::cli {

namespace {

// FK on a [256, 60, 2, 315] batch: 30,720 person-frames, the size of one training batch.
at::Tensor fk_input() {
  at::Generator gen = at::detail::createCPUGenerator(1);
  const at::Tensor aa = at::randn({256, 60, 2, 52, 3}, gen) * 0.4;
  const at::Tensor r6 = motion::axis_angle_to_rot6d(aa);
  return motion::assemble(at::randn({256, 60, 2, 3}, gen), r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
}

void BM_FkForward(benchmark::State& state) {
  const at::Tensor x = fk_input();
  at::NoGradGuard no_grad;
  for (auto _ : state) {
    benchmark::DoNotOptimize(motion::forward_kinematics(x).positions.data_ptr());
  }
  state.counters["person_frames/s"] = benchmark::Counter(static_cast<double>(x.numel() / motion::kFeatures),
                                                         benchmark::Counter::kIsIterationInvariantRate);
}

void BM_FkForwardBackward(benchmark::State& state) {
  const at::Tensor x0 = fk_input();
  for (auto _ : state) {
    at::Tensor x = x0.clone().set_requires_grad(true);
    motion::forward_kinematics(x).positions.square().mean().backward();
    benchmark::DoNotOptimize(x.grad().data_ptr());
  }
  state.counters["person_frames/s"] = benchmark::Counter(static_cast<double>(x0.numel() / motion::kFeatures),
                                                         benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int bench_command(const GlobalOptions&, const Args& args) {
  const std::vector<std::string> suites = {"fk"};
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << "usage: interact2ar bench <suite> [--benchmark_* flags]\nsuites: fk (forward kinematics, 256 x 60 "
                 "frames x 2 persons)\n";
    return args.empty() ? 2 : 0;
  }
  const std::string suite = args[0];
  if (suite == "fk") {
    benchmark::RegisterBenchmark("fk/forward/256x60x2", BM_FkForward)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark("fk/forward_backward/256x60x2", BM_FkForwardBackward)->Unit(benchmark::kMillisecond)->UseRealTime();
  } else {
    throw UsageError("bench: unknown suite '" + suite + "'" + did_you_mean(suite, suites));
  }
  std::vector<std::string> storage = {"interact2ar bench " + suite};
  for (size_t i = 1; i < args.size(); ++i) {
    if (args[i].rfind("--benchmark_", 0) != 0) throw UsageError("bench: unknown argument '" + args[i] + "'");
    storage.push_back(args[i]);
  }
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  int argc = static_cast<int>(argv.size());
  benchmark::Initialize(&argc, argv.data());
  std::cout << "threads: " << at::get_num_threads() << "\n";
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace interact2ar::cli
