// Plugin discovery, validation and creation.
//
// A PluginRegistry holds the plugins of one process (the CLI builds one from its search path;
// tests build their own). Libraries are loaded with Boost.DLL and are never unloaded: every
// object a plugin makes has code and vtables inside its library, so the library must outlive
// every such object. Loaded libraries are kept in a process-wide cache that is never destroyed.
//
// Ids are "<kind>.<name>" ("memory.mixed"); an id's kind prefix must match the kind it is
// registered with, and an id registered twice is an error naming both libraries.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/component.h"
#include "interact2ar/errors.h"
#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar {

// What a plugin library registers for each plugin it contains.
struct INTERACT2AR_API PluginSpec {
  std::string id;
  PluginKind kind = PluginKind::kMemory;
  std::string description;  // one line
  // Reads (and validates) every option from the reader without building anything; used to
  // document the options and to validate a configuration before a long run starts.
  std::function<void(OptionReader&)> read_options;
  // Reads the options and builds the component. The host calls reader.finish() afterwards.
  std::function<std::unique_ptr<Component>(OptionReader&)> create;
};

// make_plugin<Impl>(id, description) builds the spec for a component class Impl that has
//   struct Options { static Options read(OptionReader&); };  // reads every option
//   explicit Impl(const Options&);
//   static constexpr PluginKind kind (inherited from its interface, e.g. MemoryStrategy).
template <class Impl>
PluginSpec make_plugin(std::string id, std::string description) {
  PluginSpec spec;
  spec.id = std::move(id);
  spec.kind = Impl::kind;
  spec.description = std::move(description);
  spec.read_options = [](OptionReader& reader) { (void)Impl::Options::read(reader); };
  spec.create = [](OptionReader& reader) -> std::unique_ptr<Component> {
    const typename Impl::Options options = Impl::Options::read(reader);
    reader.finish();  // reject unknown keys before building anything
    return std::make_unique<Impl>(options);
  };
  return spec;
}

// Handed to a library's registration function.
class INTERACT2AR_API PluginRegistrar {
 public:
  virtual ~PluginRegistrar();
  virtual void add(PluginSpec spec) = 0;
};

struct INTERACT2AR_API PluginEntry {
  PluginSpec spec;
  std::string library;  // absolute path, or "<builtin>"
};

class INTERACT2AR_API PluginRegistry {
 public:
  PluginRegistry();
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  // Loads one library: checks the ABI descriptor, then registers its plugins. All of the
  // library's plugins are added, or none (a duplicate or invalid spec rejects the library).
  // PluginError when the file is missing, is no loadable library, has no descriptor, has a
  // mismatching descriptor, lacks the registration function, or its registration throws.
  void load_library(const std::filesystem::path& path);
  // Loads every "*.so" file in `dir`, in name order. A missing folder is an error.
  void load_directory(const std::filesystem::path& dir);
  // Adds one plugin built into the host (tests, framework components).
  void add(PluginSpec spec, const std::string& library = "<builtin>");

  bool contains(const std::string& id) const;
  // PluginError for an unknown id, listing the nearest known ids.
  const PluginEntry& find(const std::string& id) const;
  std::vector<const PluginEntry*> list(std::optional<PluginKind> kind = std::nullopt) const;
  std::vector<std::string> ids(std::optional<PluginKind> kind = std::nullopt) const;
  const std::vector<std::string>& libraries() const { return libraries_; }

  // Builds a component from `config`: either an id string ("memory.none") or an object whose
  // "type" is the id and whose other keys are the plugin's options. `pointer` locates `config`
  // in its file for error messages. Unknown options, wrong kinds and factories that throw are
  // PluginError/ConfigError carrying the plugin id and pointer.
  std::unique_ptr<Component> create(const nlohmann::json& config, const std::string& pointer,
                                    std::optional<PluginKind> expected_kind) const;

  template <class Interface>
  std::unique_ptr<Interface> create_as(const nlohmann::json& config,
                                       const std::string& pointer) const {
    std::unique_ptr<Component> made = create(config, pointer, Interface::kind);
    auto* typed = dynamic_cast<Interface*>(made.get());
    if (typed == nullptr) throw_wrong_interface(config, pointer, to_string(Interface::kind));
    made.release();
    return std::unique_ptr<Interface>(typed);
  }

  // Validates `config` as create() would, without building; returns the resolved options
  // (defaults filled in, "type" first).
  nlohmann::json resolve(const nlohmann::json& config, const std::string& pointer,
                         std::optional<PluginKind> expected_kind) const;

  // {option: {default, type, doc, bounds}} of a plugin, from its read_options().
  nlohmann::json describe_options(const std::string& id) const;

 private:
  const PluginEntry& entry_for(const nlohmann::json& config, const std::string& pointer,
                               std::optional<PluginKind> expected_kind, std::string* id) const;
  [[noreturn]] void throw_wrong_interface(const nlohmann::json& config, const std::string& pointer,
                                          const char* kind) const;
  void validate_spec(const PluginSpec& spec, const std::string& library) const;

  std::map<std::string, PluginEntry> entries_;
  std::vector<std::string> libraries_;
};

// The folders `interact2ar` searches, in order: the build's plugin folder (<exe>/../plugins),
// then every folder of $INTERACT2AR_PLUGIN_PATH (colon-separated), then `extra_dirs`
// (--plugin-dir). Folders that do not exist are skipped for the default and the environment,
// and are an error when given explicitly.
INTERACT2AR_API std::vector<std::filesystem::path> plugin_search_path(
    const std::vector<std::string>& extra_dirs);

// Loads every plugin library of plugin_search_path(extra_dirs) into `registry`.
INTERACT2AR_API void load_plugins(PluginRegistry& registry,
                                  const std::vector<std::string>& extra_dirs);

}  // namespace interact2ar
