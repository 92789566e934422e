// Loads one memory plugin library (the real build output, via CMake's $<TARGET_FILE:...>) and
// builds strategies from JSON literals, as an experiment file would.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar::testing {

std::unique_ptr<MemoryStrategy> make_memory(const std::string& library, const nlohmann::json& config);
// Indices of the valid frames selected for a window at `window_start`, after a history of
// `window_start` frames, through the tensor path (select()).
std::vector<int64_t> selected_frames(const MemoryStrategy& strategy, int64_t window_start);
// The ConfigError pointer + message for building `config` ("" when it builds).
std::string memory_config_error(const std::string& library, const nlohmann::json& config);

}  // namespace interact2ar::testing
