// Command-line pieces shared by `generate` and `stream`: JSON arguments.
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

}  // namespace interact2ar::cli
