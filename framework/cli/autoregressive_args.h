// Command-line pieces shared by `generate` and `stream`: JSON arguments and the autoregressive
// defaults a checkpoint carries.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "interact2ar/checkpoint.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"

namespace interact2ar::cli {

// A JSON file, or JSON text: the value of --schedule, --disturbances, --scene or --memory.
inline nlohmann::json json_argument(const std::string& option, const std::string& value) {
  std::error_code ec;
  const bool looks_inline = !value.empty() && (value.front() == '[' || value.front() == '{' || value.front() == '"');
  if (!looks_inline && std::filesystem::is_regular_file(value, ec)) return read_json_file(value);
  const nlohmann::json j = nlohmann::json::parse(value, nullptr, false);
  if (j.is_discarded()) throw UsageError("--" + option + ": \"" + value + "\" is neither a JSON file nor JSON text");
  return j;
}

// --memory: a plugin id ("memory.mixed"), JSON text or a JSON file.
inline nlohmann::json memory_argument(const std::string& value) {
  std::error_code ec;
  const bool looks_json = !value.empty() && (value.front() == '{' || value.front() == '"');
  if (looks_json || std::filesystem::is_regular_file(value, ec)) return json_argument("memory", value);
  return nlohmann::json(value);
}

// What a checkpoint was trained with: window_frames (0: whole crops, no memory) and its memory
// plugin (memory.none for whole crops): the defaults of autoregressive generation from it.
struct TrainedWindows {
  int64_t window_frames = 0;
  nlohmann::json memory = "memory.none";
};

inline TrainedWindows trained_windows(const TrainedModel& model) {
  const nlohmann::json training = model.config.value("training", nlohmann::json::object());
  TrainedWindows t;
  t.window_frames = training.value("window_frames", int64_t{0});
  if (t.window_frames > 0) t.memory = training.value("memory", nlohmann::json("memory.none"));
  return t;
}

}  // namespace interact2ar::cli
