#include "memory_plugin_test_util.h"

#include <ATen/ATen.h>

#include <map>

#include "interact2ar/errors.h"

namespace interact2ar::testing {

namespace {
PluginRegistry& registry_for(const std::string& library) {
  static std::map<std::string, std::unique_ptr<PluginRegistry>> registries;
  auto& r = registries[library];
  if (!r) {
    r = std::make_unique<PluginRegistry>();
    r->load_library(library);
  }
  return *r;
}
}  // namespace

std::unique_ptr<MemoryStrategy> make_memory(const std::string& library, const nlohmann::json& config) {
  return registry_for(library).create_as<MemoryStrategy>(config, "/generation/memory");
}

std::vector<int64_t> selected_frames(const MemoryStrategy& strategy, int64_t window_start) {
  const at::Tensor history = at::arange(window_start, at::kFloat).view({1, window_start, 1, 1});
  const MemorySelection s = strategy.select(history, at::full({1}, window_start, at::kLong));
  std::vector<int64_t> out;
  for (int64_t m = 0; m < s.valid.size(1); ++m) {
    if (!s.valid[0][m].item<bool>()) continue;
    const int64_t index = s.indices[0][m].item<int64_t>();
    // The gathered frame really is that frame of the history.
    EXPECT_EQ(s.frames[0][m][0][0].item<float>(), static_cast<float>(index));
    out.push_back(index);
  }
  return out;
}

std::string memory_config_error(const std::string& library, const nlohmann::json& config) {
  try {
    make_memory(library, config);
  } catch (const ConfigError& e) {
    return e.pointer() + ": " + e.message();
  }
  return "";
}

}  // namespace interact2ar::testing
