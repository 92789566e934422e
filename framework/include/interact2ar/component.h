// The base of everything a plugin can make.
//
// A component is created from JSON options by its plugin's factory and can report those options
// back, defaults filled in, so the resolved configuration written next to every result says
// exactly what ran. Kind-specific interfaces (MemoryStrategy, Denoiser, ...) derive from it.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar {

enum class PluginKind {
  kDenoiser,
  kMemory,
  kEvaluator,
  kBaseline,
  kPostprocess,
  kTextEncoder,
};

// "denoiser", "memory", "evaluator", "baseline", "postprocess", "text_encoder".
INTERACT2AR_API const char* to_string(PluginKind kind);
// Inverse of to_string(); false when `name` is no kind.
INTERACT2AR_API bool parse_plugin_kind(const std::string& name, PluginKind* kind);
INTERACT2AR_API const std::vector<std::string>& plugin_kind_names();

class INTERACT2AR_API Component {
 public:
  // Defined out of line in the framework so the vtable and type information live in one library.
  virtual ~Component();

  // The options this component was built with, every default filled in, including "type".
  // Filled in by the PluginRegistry that built it (empty for objects built directly).
  const nlohmann::json& config() const { return config_; }

 private:
  friend class PluginRegistry;
  nlohmann::json config_ = nlohmann::json::object();
};

}  // namespace interact2ar
