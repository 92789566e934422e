// `interact2ar bench compare [--preset=small|paper] [--model=multihead|intergen]
// [--precision=fp32|bf16] [--memory-conditioning=per_step|step_free] [--halves=paired|batched] [--repeats=K]`: the toolkit's denoiser against its PyTorch twin
// (scripts/pytorch_twin.py, Debian's python3-torch) in one run: the same architecture and weights
// (the twin loads the toolkit's), the same inputs' shapes, threads (--threads) and dtype:
//   forward    one forward of a 54-frame two-person window (batch 1)
//   train      one training step: forward, mean squared error of the x0 prediction, backward,
//              AdamW (batch 16 x 54 frames; dropout 0 on both sides, the twin has none)
//   window     one autoregressive window: 10 guided DDIM steps of 30 frames after 24 memory
//              frames (the mixed memory's size), as generated frames per second; with
//              step-free memory, both sides compute the memory's keys once per window; the
//              toolkit runs the two guidance halves as its sampler does (--halves)
// Both processes run on the toolkit's malloc (tcmalloc: the twin is started with it preloaded).
// Each is timed after a warm-up. Prints a table, then one JSON line with both sides, the ratios
// (PyTorch time over the toolkit's: above 1, the toolkit is faster) and each process's peak RSS.
#include <dlfcn.h>
#include <sys/resource.h>
#include <unistd.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "interact2ar/autocast.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/files.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/sampling.h"
#include "interact2ar/threads.h"

namespace interact2ar::cli {

namespace {

// The shapes both sides run (the twin receives every one of them).
constexpr int64_t kPersons = 2, kForwardFrames = 54, kTrainBatch = 16, kWindowFrames = 30, kMemoryFrames = 24, kDdimSteps = 10;

struct Settings {
  std::string preset = "paper", model = "multihead", precision = "bf16", memory_conditioning = "per_step", halves = "paired";
  int64_t repeats = 5;
};

template <typename Body>
double seconds_per_call(int64_t repeats, Body body) {
  body();  // warm-up: the optimizer's state, the allocator's pools, oneDNN's kernels
  const auto start = std::chrono::steady_clock::now();
  for (int64_t k = 0; k < repeats; ++k) body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / static_cast<double>(repeats);
}

DenoiserInput window(Denoiser& d, int64_t B, int64_t T, int64_t M) {
  DenoiserInput in;
  in.x_t = torch::randn({B, T, kPersons, motion::kFeatures});
  in.timesteps = torch::randint(0, diffusion::kTrainingSteps, {B}, torch::kLong);
  in.condition = torch::randn({B, d.condition_dims()});
  in.keep_condition = torch::ones({B}, torch::kBool);
  if (M > 0) {
    in.memory = torch::randn({B, M, kPersons, motion::kFeatures});
    in.memory_offsets = torch::arange(-M, 0, torch::kLong).repeat({B, 1});
    in.memory_valid = torch::ones({B, M}, torch::kBool);
  }
  return in;
}

nlohmann::json time_toolkit(Denoiser& d, const Settings& s) {
  const bool bf16 = s.precision == "bf16";
  nlohmann::json r;
  d.module().eval();
  {
    const DenoiserInput in = window(d, 1, kForwardFrames, 0);
    torch::NoGradGuard no_grad;
    ScopedBf16Autocast autocast(bf16);
    r["forward_seconds"] = seconds_per_call(s.repeats, [&] { (void)d.forward(in); });
  }
  d.module().train();
  torch::optim::AdamW optimizer(d.module().parameters(), torch::optim::AdamWOptions(1e-4).weight_decay(2e-5));
  const DenoiserInput batch = window(d, kTrainBatch, kForwardFrames, 0);
  const torch::Tensor target = torch::randn({kTrainBatch, kForwardFrames, kPersons, motion::kFeatures}) * 0.1;
  r["train_step_seconds"] = seconds_per_call(std::max<int64_t>(1, s.repeats / 4), [&] {
    optimizer.zero_grad();
    torch::Tensor loss;
    {
      ScopedBf16Autocast autocast(bf16);
      loss = (d.forward(batch).to(torch::kFloat) - target).square().mean();
    }
    loss.backward();
    optimizer.step();
  });
  d.module().eval();
  // The window: the sampler's guided DDIM with the memory in every call, its two halves as paired
  // calls as the sampler makes them (or in one doubled batch, as the twin does).
  const diffusion::CosineSchedule schedule;
  diffusion::DdimOptions o;
  o.steps = kDdimSteps;
  o.guidance = SamplerSettings::kGuidance;
  if (s.halves == "paired") diffusion::pair_halves(o);
  const DenoiserInput memory = window(d, diffusion::denoiser_batch(o, 1), kWindowFrames, kMemoryFrames);
  const torch::Tensor condition = torch::randn({1, d.condition_dims()});
  std::shared_ptr<const MemoryCache> cache;  // step-free memory: made once per window
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    DenoiserInput in = memory;
    in.memory_cache = cache;
    in.x_t = x;
    in.timesteps = t;
    in.keep_condition = keep;
    in.condition = condition.expand({x.size(0), condition.size(1)});
    return d.forward(in).to(at::kFloat);
  };
  at::Generator gen = at::detail::createCPUGenerator(1);
  torch::NoGradGuard no_grad;
  ScopedBf16Autocast autocast(bf16);
  const double seconds = seconds_per_call(s.repeats, [&] {
    cache = d.cache_memory(memory);
    (void)diffusion::ddim_sample(schedule, call, {1, kWindowFrames, kPersons, motion::kFeatures}, o, gen);
  });
  r["window_seconds"] = seconds;
  r["generated_frames_per_second"] = static_cast<double>(kWindowFrames) / seconds;
  return r;
}

// The weights and resolved configuration the twin loads (torch.jit.load reads the archive).
void write_twin_archive(Denoiser& d, const std::filesystem::path& file) {
  torch::serialize::OutputArchive archive, weights;
  d.module().save(weights);
  archive.write("denoiser", weights);
  archive.write("config", c10::IValue(nlohmann::json{{"model", {{"denoiser", d.config()}}}}.dump()));
  archive.save_to(file.string());
}

std::string joined(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : ",") + p;
  return out;
}

// The malloc library the toolkit runs on (every executable links tcmalloc_minimal), found from
// one of its symbols; "" when it is glibc's. The twin is started on the same one: with glibc's,
// whose freed large blocks go back to the OS, each fresh activation page-faults anew.
std::string toolkit_allocator() {
  void* symbol = dlsym(RTLD_DEFAULT, "tc_malloc");
  Dl_info info{};
  if (symbol == nullptr || dladdr(symbol, &info) == 0 || info.dli_fname == nullptr) return "";
  return std::filesystem::canonical(info.dli_fname).string();
}

nlohmann::json time_twin(const std::filesystem::path& archive, const Settings& s) {
  const std::filesystem::path script = motion::data_dir() / "pytorch_twin.py";
  const std::vector<int64_t> ts = diffusion::ddim_timesteps(diffusion::kTrainingSteps, kDdimSteps);
  const diffusion::CosineSchedule schedule;
  std::vector<std::string> steps, alpha_bars;
  for (const int64_t t : ts) {
    steps.push_back(std::to_string(t));
    std::ostringstream a;
    a << std::setprecision(17) << schedule.alpha_bar(t);
    alpha_bars.push_back(a.str());
  }
  std::ostringstream command;
  if (const std::string allocator = toolkit_allocator(); !allocator.empty()) command << "LD_PRELOAD='" << allocator << "' ";
  command << "/usr/bin/python3 '" << script.string() << "' bench --checkpoint '" << archive.string() << "' --precision " << s.precision
          << " --threads " << configured_threads() << " --repeats " << s.repeats << " --train-repeats " << std::max<int64_t>(1, s.repeats / 4)
          << " --forward-frames " << kForwardFrames << " --train-batch " << kTrainBatch << " --window-frames " << kWindowFrames
          << " --memory-frames " << kMemoryFrames << " --guidance " << SamplerSettings::kGuidance << " --timesteps " << joined(steps)
          << " --alpha-bars " << joined(alpha_bars) << " 2>&1";
  FILE* pipe = ::popen(command.str().c_str(), "r");
  if (pipe == nullptr) throw IoError("bench compare: cannot start python3", script.string());
  std::string output;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) output.append(buffer, n);
  const int status = ::pclose(pipe);
  const std::string last = output.substr(output.find_last_of('\n', output.size() - 2) + 1);
  const nlohmann::json r = nlohmann::json::parse(last, nullptr, false);
  if (status != 0 || !r.is_object()) {
    throw IoError("bench compare: the PyTorch twin failed (needs Debian's python3-torch: bash scripts/setup.sh): " +
                      output.substr(0, output.find('\n')),
                  script.string());
  }
  return r;
}

Settings parse(const Args& args) {
  Settings s;
  po::options_description options("bench compare options");
  options.add_options()
      ("preset", po::value<std::string>(&s.preset)->default_value(s.preset), "denoiser preset: small or paper")
      ("model", po::value<std::string>(&s.model)->default_value(s.model), "denoiser: multihead or intergen")
      ("precision", po::value<std::string>(&s.precision)->default_value(s.precision), "fp32 or bf16 (CPU autocast on both sides)")
      ("memory-conditioning", po::value<std::string>(&s.memory_conditioning)->default_value(s.memory_conditioning), "the denoiser's memory_conditioning: per_step or step_free")
      ("halves", po::value<std::string>(&s.halves)->default_value(s.halves), "the toolkit's guided window: paired (its two halves at once, one thread each, as the sampler runs them) or batched (one doubled batch, as the twin runs them)")
      ("repeats", po::value<int64_t>(&s.repeats)->default_value(s.repeats), "timed forwards and windows (training steps: a quarter, at least 1)");
  po::variables_map vm;
  if (!parse_command("bench compare", "bench compare [--preset=P --model=M --precision=fp32|bf16 --memory-conditioning=C --halves=paired|batched --repeats=K]", args, options, {}, vm)) {
    s.repeats = 0;
    return s;
  }
  if (s.preset != "small" && s.preset != "paper") throw UsageError("bench compare: --preset must be small or paper, got '" + s.preset + "'");
  if (s.model != "multihead" && s.model != "intergen") throw UsageError("bench compare: --model must be multihead or intergen, got '" + s.model + "'");
  if (s.precision != "fp32" && s.precision != "bf16") throw UsageError("bench compare: --precision must be fp32 or bf16, got '" + s.precision + "'");
  if (s.memory_conditioning != "per_step" && s.memory_conditioning != "step_free") {
    throw UsageError("bench compare: --memory-conditioning must be per_step or step_free, got '" + s.memory_conditioning + "'");
  }
  if (s.halves != "paired" && s.halves != "batched") throw UsageError("bench compare: --halves must be paired or batched, got '" + s.halves + "'");
  if (s.repeats < 1 || s.repeats > 1000) throw UsageError("bench compare: --repeats must be 1..1000, got " + std::to_string(s.repeats));
  return s;
}

}  // namespace

int bench_compare(const GlobalOptions& global, const Args& args) {
  const Settings s = parse(args);
  if (s.repeats == 0) return 0;  // --help
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  torch::manual_seed(0);
  std::unique_ptr<Denoiser> d = registry.create_as<Denoiser>({{"type", "denoiser." + s.model}, {"preset", s.preset}, {"dropout", 0.0}, {"memory_conditioning", s.memory_conditioning}}, "--model");
  struct RemovedAtExit {
    std::filesystem::path file;
    ~RemovedAtExit() {
      std::error_code ec;
      std::filesystem::remove(file, ec);
    }
  } const archive_file{std::filesystem::temp_directory_path() / ("interact2ar-bench-compare-" + std::to_string(::getpid()) + ".pt")};
  const std::filesystem::path& archive = archive_file.file;
  write_twin_archive(*d, archive);
  const nlohmann::json toolkit = time_toolkit(*d, s);
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  nlohmann::json ours = toolkit;
  ours["peak_rss_mib"] = static_cast<double>(usage.ru_maxrss) / 1024;
  const nlohmann::json twin = time_twin(archive, s);
  nlohmann::json ratio;
  for (const char* key : {"forward_seconds", "train_step_seconds", "window_seconds"}) ratio[key] = twin.at(key).get<double>() / ours.at(key).get<double>();
  const std::string allocator = toolkit_allocator();
  std::cout << "denoiser." << s.model << " preset " << s.preset << ", " << s.precision << ", memory " << s.memory_conditioning << ", "
            << configured_threads() << " thread(s), the toolkit's window halves " << s.halves << ", both sides on "
            << (allocator.empty() ? std::string("glibc malloc") : allocator) << "\n"
            << std::fixed << std::setprecision(1)
            << "| | toolkit (libtorch) | PyTorch eager twin | PyTorch / toolkit |\n|---|---|---|---|\n";
  for (const auto& [key, label] : {std::pair<const char*, const char*>{"forward_seconds", "forward 54 x 2 (ms)"},
                                   {"train_step_seconds", "training step 16 x 54 x 2 (ms)"},
                                   {"window_seconds", "window: 10 guided DDIM steps, 30 frames, memory 24 (ms)"}}) {
    std::cout << "| " << label << " | " << 1000 * ours.at(key).get<double>() << " | " << 1000 * twin.at(key).get<double>() << " | "
              << std::setprecision(2) << ratio.at(key).get<double>() << " |\n" << std::setprecision(1);
  }
  std::cout << "| generated frames/s | " << ours.at("generated_frames_per_second").get<double>() << " | "
            << twin.at("generated_frames_per_second").get<double>() << " | |\n"
            << "| peak RSS (MiB) | " << ours.at("peak_rss_mib").get<double>() << " | " << twin.at("peak_rss_mib").get<double>() << " | |\n";
  std::cout << nlohmann::json{{"model", s.model}, {"preset", s.preset}, {"precision", s.precision}, {"memory_conditioning", s.memory_conditioning},
                              {"halves", s.halves}, {"threads", configured_threads()}, {"allocator", allocator.empty() ? "glibc" : allocator},
                              {"toolkit", ours}, {"pytorch", twin}, {"pytorch_over_toolkit", ratio}}
                   .dump()
            << std::endl;
  return 0;
}

}  // namespace interact2ar::cli
