#include <iostream>

#include <ATen/ATen.h>

#include "cli_util.h"
#include "interact2ar/experiment.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/suggest.h"

namespace interact2ar::cli {

namespace {
std::string join(const std::vector<int64_t>& v, const char* sep = " ") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + std::to_string(v[i]);
  return s;
}
}  // namespace

int memory_command(const GlobalOptions& global, const Args& args) {
  std::string action, strategy_id;
  int64_t history = 0;
  std::vector<std::string> sets;
  bool as_json = false;
  po::options_description options("memory inspect options");
  options.add_options()
      ("strategy", po::value<std::string>(&strategy_id)->required(), "memory plugin id, e.g. memory.mixed")
      ("history", po::value<int64_t>(&history)->required(),
       "frames generated so far; the next window starts at this frame")
      ("set", po::value<std::vector<std::string>>(&sets)->composing(),
       "strategy option, key=value (repeatable), e.g. --set short_frames=30")
      ("json", po::bool_switch(&as_json), "machine-readable output");
  po::variables_map vm;
  const std::string usage = "memory inspect --strategy <id> --history N [--set key=value]...";
  if (!parse_command("memory", usage, args, options, {{"action", &action}}, vm)) return 0;
  if (action != "inspect") {
    throw UsageError("memory: unknown action '" + action + "'" + did_you_mean(action, {"inspect"}) +
                     " (use 'memory inspect')");
  }
  if (history < 0) throw UsageError("memory inspect: --history must be >= 0, got " + std::to_string(history));

  nlohmann::json config = {{"type", strategy_id}};
  apply_overrides(config, sets);

  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  std::unique_ptr<MemoryStrategy> strategy;
  try {
    strategy = registry.create_as<MemoryStrategy>(config, "");
  } catch (Error& e) {
    e.set_file("--strategy/--set");
    throw;
  }
  const at::Tensor frames = at::arange(history, at::kFloat).view({1, history, 1, 1});
  const MemorySelection s = strategy->select(frames, at::full({1}, history, at::kLong));
  std::vector<int64_t> valid_frames, invalid_frames;
  for (int64_t m = 0; m < strategy->size(); ++m) {
    const int64_t index = s.indices[0][m].item<int64_t>();
    (s.valid[0][m].item<bool>() ? valid_frames : invalid_frames).push_back(index);
  }
  if (as_json) {
    std::cout << nlohmann::json{{"strategy", strategy->config()},
                                {"history", history},
                                {"window_start", history},
                                {"memory_size", strategy->size()},
                                {"span_frames", strategy->span()},
                                {"offsets", strategy->offsets()},
                                {"frames", valid_frames},
                                {"invalid_frames", invalid_frames}}.dump(2)
              << "\n";
    return 0;
  }
  std::cout << "strategy:      " << strategy->config().dump() << "\n"
            << "memory size:   M = " << strategy->size() << " frames, reaching back "
            << strategy->span() << " frames\n"
            << "next window:   starts at frame " << history << " (history of " << history << " frames)\n"
            << "offsets:       " << (strategy->size() ? join(strategy->offsets()) : "(none)") << "\n"
            << "frames (" << valid_frames.size() << "):    " << (valid_frames.empty() ? "(none)" : join(valid_frames)) << "\n";
  if (!invalid_frames.empty()) {
    std::cout << "masked (" << invalid_frames.size() << "):    " << join(invalid_frames)
              << "  (before the first frame: zero-filled, masked out)\n";
  }
  return 0;
}

}  // namespace interact2ar::cli
