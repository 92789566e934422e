#include <iomanip>
#include <iostream>

#include "cli_util.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/suggest.h"

namespace interact2ar::cli {

int plugins_command(const GlobalOptions& global, const Args& args) {
  std::string action = "list", id, kind_name;
  bool as_json = false;
  po::options_description options("plugins options");
  options.add_options()
      ("kind", po::value<std::string>(&kind_name), "only plugins of this kind (memory, denoiser, ...)")
      ("json", po::bool_switch(&as_json), "machine-readable output");
  po::variables_map vm;
  if (!parse_command("plugins", "plugins [list [--kind K] | show <id>] [--json]", args, options, {{"action", &action}, {"id", &id}}, vm)) {
    return 0;
  }

  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);

  if (action == "list") {
    std::optional<PluginKind> kind;
    if (!kind_name.empty()) {
      PluginKind k;
      if (!parse_plugin_kind(kind_name, &k)) {
        throw UsageError("plugins: unknown kind '" + kind_name + "'" +
                         did_you_mean(kind_name, plugin_kind_names()));
      }
      kind = k;
    }
    const std::vector<const PluginEntry*> entries = registry.list(kind);
    if (as_json) {
      nlohmann::json out = nlohmann::json::array();
      for (const PluginEntry* e : entries) {
        out.push_back({{"id", e->spec.id}, {"kind", to_string(e->spec.kind)},
                       {"library", e->library}, {"description", e->spec.description}});
      }
      std::cout << out.dump(2) << "\n";
      return 0;
    }
    size_t id_w = 2, lib_w = 7;
    for (const PluginEntry* e : entries) {
      id_w = std::max(id_w, e->spec.id.size());
      lib_w = std::max(lib_w, std::filesystem::path(e->library).filename().string().size());
    }
    std::cout << std::left << std::setw(static_cast<int>(id_w) + 2) << "id" << std::setw(14) << "kind"
              << std::setw(static_cast<int>(lib_w) + 2) << "library" << "description\n";
    for (const PluginEntry* e : entries) {
      std::cout << std::setw(static_cast<int>(id_w) + 2) << e->spec.id << std::setw(14)
                << to_string(e->spec.kind) << std::setw(static_cast<int>(lib_w) + 2)
                << std::filesystem::path(e->library).filename().string() << e->spec.description << "\n";
    }
    if (entries.empty()) std::cout << "(no plugins found)\n";
    return 0;
  }
  if (action == "show") {
    if (id.empty()) throw UsageError("plugins show: which plugin? e.g. interact2ar plugins show memory.mixed");
    const PluginEntry& e = registry.find(id);
    const nlohmann::json options_doc = registry.describe_options(id);
    if (as_json) {
      std::cout << nlohmann::json{{"id", e.spec.id}, {"kind", to_string(e.spec.kind)},
                                  {"library", e.library}, {"description", e.spec.description},
                                  {"options", options_doc}}.dump(2)
                << "\n";
      return 0;
    }
    nlohmann::json defaults = {{"type", id}};
    for (auto it = options_doc.begin(); it != options_doc.end(); ++it) {
      defaults[it.key()] = it.value().contains("default") ? it.value()["default"] : nlohmann::json("<required>");
    }
    std::cout << e.spec.id << " (" << to_string(e.spec.kind) << ") — " << e.spec.description << "\n"
              << "library: " << e.library << "\n\noptions with defaults:\n"
              << defaults.dump(2) << "\n\n";
    for (auto it = options_doc.begin(); it != options_doc.end(); ++it) {
      const nlohmann::json& d = it.value();
      std::cout << "  " << it.key() << " (" << d["type"].get<std::string>();
      if (d.contains("bounds")) std::cout << ", " << d["bounds"].get<std::string>();
      if (d.contains("required")) std::cout << ", required";
      std::cout << "): " << d["doc"].get<std::string>() << "\n";
    }
    return 0;
  }
  throw UsageError("plugins: unknown action '" + action + "'" + did_you_mean(action, {"list", "show"}) +
                   " (use 'list' or 'show <id>')");
}

}  // namespace interact2ar::cli
