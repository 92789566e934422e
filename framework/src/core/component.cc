#include "interact2ar/component.h"

namespace interact2ar {

const char* to_string(PluginKind kind) {
  switch (kind) {
    case PluginKind::kDenoiser: return "denoiser";
    case PluginKind::kMemory: return "memory";
    case PluginKind::kEvaluator: return "evaluator";
    case PluginKind::kBaseline: return "baseline";
    case PluginKind::kPostprocess: return "postprocess";
    case PluginKind::kTextEncoder: return "text_encoder";
  }
  return "?";
}

const std::vector<std::string>& plugin_kind_names() {
  static const std::vector<std::string> names = {"denoiser",  "memory",      "evaluator",
                                                 "baseline",  "postprocess", "text_encoder"};
  return names;
}

bool parse_plugin_kind(const std::string& name, PluginKind* kind) {
  for (PluginKind k : {PluginKind::kDenoiser, PluginKind::kMemory, PluginKind::kEvaluator,
                       PluginKind::kBaseline, PluginKind::kPostprocess, PluginKind::kTextEncoder}) {
    if (name == to_string(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

Component::~Component() = default;

}  // namespace interact2ar
