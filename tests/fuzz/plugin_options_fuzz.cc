// Every plugin's option reading on arbitrary JSON: the input's first byte picks a plugin, the
// rest is its options object. Options are validated as `run` validates them; memory strategies
// and postprocess steps (cheap to build) are also built and their config() read back through
// the registry again. Models are not built: their sizes are bounded per option, not by memory.
#include "fuzz_util.h"
#include "interact2ar/component.h"
#include "interact2ar/plugin_registry.h"

namespace {

using namespace interact2ar;

const std::vector<std::string>& plugin_ids() {
  static const std::vector<std::string> ids = fuzz::registry().ids();
  return ids;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // Seeds: each plugin with its default options.
  for (size_t i = 0; i < plugin_ids().size(); ++i) {
    nlohmann::json defaults = nlohmann::json::object();
    const nlohmann::json described = fuzz::registry().describe_options(plugin_ids()[i]);  // items() does not keep a temporary alive
    for (const auto& [key, doc] : described.items()) {
      if (doc.contains("default")) defaults[key] = doc["default"];
    }
    fuzz::write_seed("seed-" + std::to_string(i), std::string(1, static_cast<char>(i)) + defaults.dump());
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string& id = plugin_ids()[data[0] % plugin_ids().size()];
  nlohmann::json options = nlohmann::json::parse(reinterpret_cast<const char*>(data) + 1, reinterpret_cast<const char*>(data) + size, nullptr, false);
  if (options.is_discarded()) return 0;
  nlohmann::json config = options.is_object() ? options : nlohmann::json::object();
  config["type"] = id;
  fuzz::expect_clean_outcome([&] {
    const nlohmann::json resolved = fuzz::registry().resolve(config, "/fuzz", std::nullopt);
    const PluginKind kind = fuzz::registry().find(id).spec.kind;
    if (kind == PluginKind::kMemory || kind == PluginKind::kPostprocess) {
      const std::unique_ptr<Component> made = fuzz::registry().create(resolved, "/fuzz", kind);
      (void)fuzz::registry().resolve(made->config(), "/fuzz (config() read back)", kind);
    }
  });
  return 0;
}
