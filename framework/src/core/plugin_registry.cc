#include "interact2ar/plugin_registry.h"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <sstream>

#include <dlfcn.h>

#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/dll/shared_library.hpp>

#include "interact2ar/json_pointer.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/suggest.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

// Libraries are never unloaded (see plugin_registry.h). The cache is deliberately leaked so
// that no static destructor can unload a library while objects it made are still alive.
struct LibraryCache {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<boost::dll::shared_library>> libraries;
};
LibraryCache& library_cache() {
  static LibraryCache* cache = new LibraryCache();
  return *cache;
}

std::shared_ptr<boost::dll::shared_library> open_library(const std::string& path) {
  LibraryCache& cache = library_cache();
  std::lock_guard<std::mutex> lock(cache.mutex);
  auto it = cache.libraries.find(path);
  if (it != cache.libraries.end()) return it->second;
  auto lib = std::make_shared<boost::dll::shared_library>();
  boost::dll::fs::error_code ec;
  // rtld_now: an unresolved symbol fails here, with a message, not later at a first call.
  lib->load(path, ec, boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local);
  if (ec) {
    const char* reason = dlerror();  // Boost reports only the generic errno text
    throw PluginError("cannot load library '" + path + "': " +
                      (reason != nullptr ? std::string(reason) : ec.message()));
  }
  cache.libraries.emplace(path, lib);
  return lib;
}

std::string version_text(uint32_t a, uint32_t b, uint32_t c) {
  return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
}

// Every field the host and the plugin must agree on; the first mismatch is reported.
void check_descriptor(const interact2ar_plugin_abi* d, const std::string& path) {
  const interact2ar_plugin_abi host = INTERACT2AR_THIS_BUILD_ABI;
  auto refuse = [&](const std::string& what) {
    throw PluginError("library '" + path + "' was built for another interact2ar ABI: " + what +
                      "; rebuild the plugin against this interact2ar");
  };
  if (d == nullptr) throw PluginError("library '" + path + "' returned no ABI descriptor");
  if (d->magic != host.magic) {
    std::ostringstream m;
    m << "library '" << path << "' is not an interact2ar plugin: descriptor magic 0x" << std::hex
      << d->magic << ", expected 0x" << host.magic;
    throw PluginError(m.str());
  }
  if (d->descriptor_size != host.descriptor_size) {
    refuse("descriptor size " + std::to_string(d->descriptor_size) + ", host " +
           std::to_string(host.descriptor_size));
  }
  if (d->abi_version != host.abi_version) {
    refuse("plugin ABI version " + std::to_string(d->abi_version) + ", host " +
           std::to_string(host.abi_version));
  }
  if (d->cxx11_abi != host.cxx11_abi) {
    refuse("_GLIBCXX_USE_CXX11_ABI=" + std::to_string(d->cxx11_abi) + ", host " +
           std::to_string(host.cxx11_abi));
  }
  if (d->torch_major != host.torch_major || d->torch_minor != host.torch_minor ||
      d->torch_patch != host.torch_patch) {
    refuse("libtorch " + version_text(d->torch_major, d->torch_minor, d->torch_patch) + ", host " +
           version_text(host.torch_major, host.torch_minor, host.torch_patch));
  }
  if (d->json_major != host.json_major || d->json_minor != host.json_minor ||
      d->json_patch != host.json_patch) {
    refuse("nlohmann-json " + version_text(d->json_major, d->json_minor, d->json_patch) +
           ", host " + version_text(host.json_major, host.json_minor, host.json_patch));
  }
}

class CollectingRegistrar : public PluginRegistrar {
 public:
  void add(PluginSpec spec) override { specs.push_back(std::move(spec)); }
  std::vector<PluginSpec> specs;
};

// Runs plugin code (a factory or an options reader): interact2ar errors get the plugin id and
// pointer added; anything else a plugin throws becomes a PluginError saying so.
template <class F>
void call_plugin(const std::string& id, const std::string& pointer, const char* what, F&& f) {
  try {
    f();
  } catch (Error& e) {
    e.set_plugin_id(id);
    throw;
  } catch (const std::exception& e) {
    PluginError error(std::string(what) + " failed: " + e.what());
    error.set_plugin_id(id).set_pointer(pointer_or_root(pointer));
    throw error;
  } catch (...) {
    PluginError error(std::string(what) + " threw a non-standard exception");
    error.set_plugin_id(id).set_pointer(pointer_or_root(pointer));
    throw error;
  }
}

nlohmann::json strip_type(const nlohmann::json& config) {
  nlohmann::json options = config;
  options.erase("type");
  return options;
}

}  // namespace

PluginRegistrar::~PluginRegistrar() = default;
PluginRegistry::PluginRegistry() = default;
PluginRegistry::~PluginRegistry() = default;

void PluginRegistry::validate_spec(const PluginSpec& spec, const std::string& library) const {
  const std::string kind = to_string(spec.kind);
  const std::string prefix = kind + ".";
  if (spec.id.size() <= prefix.size() || spec.id.compare(0, prefix.size(), prefix) != 0) {
    throw PluginError("library '" + library + "' registers id '" + spec.id + "' as a " + kind +
                      "; ids of that kind must look like '" + prefix + "<name>'");
  }
  for (char c : spec.id.substr(prefix.size())) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
      throw PluginError("library '" + library + "' registers id '" + spec.id +
                        "': names use letters, digits, '_' and '-' only");
    }
  }
  if (!spec.create || !spec.read_options) {
    throw PluginError("library '" + library + "' registers '" + spec.id +
                      "' without a factory; use interact2ar::make_plugin<T>()");
  }
  auto existing = entries_.find(spec.id);
  if (existing != entries_.end()) {
    throw PluginError("duplicate plugin id '" + spec.id + "': registered by '" +
                      existing->second.library + "' and again by '" + library + "'");
  }
}

void PluginRegistry::add(PluginSpec spec, const std::string& library) {
  validate_spec(spec, library);
  const std::string id = spec.id;
  entries_.emplace(id, PluginEntry{std::move(spec), library});
}

void PluginRegistry::load_library(const fs::path& path_in) {
  std::error_code ec;
  if (!fs::exists(path_in, ec)) {
    throw PluginError("plugin library '" + path_in.string() + "' does not exist");
  }
  const std::string path = fs::canonical(path_in, ec).string();
  if (std::find(libraries_.begin(), libraries_.end(), path) != libraries_.end()) return;

  std::shared_ptr<boost::dll::shared_library> lib = open_library(path);
  if (!lib->has(INTERACT2AR_PLUGIN_ABI_SYMBOL)) {
    throw PluginError("library '" + path + "' is not an interact2ar plugin: it exports no '" +
                      INTERACT2AR_PLUGIN_ABI_SYMBOL + "' (did it use INTERACT2AR_PLUGIN_LIBRARY?)");
  }
  const auto& descriptor_fn =
      lib->get<const interact2ar_plugin_abi*()>(INTERACT2AR_PLUGIN_ABI_SYMBOL);
  check_descriptor(descriptor_fn(), path);

  if (!lib->has(INTERACT2AR_PLUGIN_REGISTER_SYMBOL)) {
    throw PluginError("library '" + path + "' has an ABI descriptor but no '" +
                      INTERACT2AR_PLUGIN_REGISTER_SYMBOL + "' entry point");
  }
  const auto& register_fn =
      lib->get<void(PluginRegistrar*)>(INTERACT2AR_PLUGIN_REGISTER_SYMBOL);
  CollectingRegistrar collected;
  try {
    register_fn(&collected);
  } catch (const std::exception& e) {
    throw PluginError("registration in library '" + path + "' failed: " + e.what());
  } catch (...) {
    throw PluginError("registration in library '" + path + "' threw a non-standard exception");
  }
  if (collected.specs.empty()) {
    throw PluginError("library '" + path + "' registers no plugins");
  }
  // All or nothing: validate every spec (against the registry and each other) before adding.
  std::vector<std::string> seen;
  for (const PluginSpec& spec : collected.specs) {
    validate_spec(spec, path);
    if (std::find(seen.begin(), seen.end(), spec.id) != seen.end()) {
      throw PluginError("duplicate plugin id '" + spec.id + "': registered twice by '" + path + "'");
    }
    seen.push_back(spec.id);
  }
  for (PluginSpec& spec : collected.specs) {
    log_debug("plugin ", spec.id, " from ", path);
    add(std::move(spec), path);
  }
  libraries_.push_back(path);
}

void PluginRegistry::load_directory(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw PluginError("plugin folder '" + dir.string() + "' does not exist");
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && entry.path().extension() == ".so") files.push_back(entry.path());
  }
  if (ec) throw PluginError("cannot list plugin folder '" + dir.string() + "': " + ec.message());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) load_library(f);
}

bool PluginRegistry::contains(const std::string& id) const { return entries_.count(id) > 0; }

const PluginEntry& PluginRegistry::find(const std::string& id) const {
  auto it = entries_.find(id);
  if (it != entries_.end()) return it->second;
  std::string message = "unknown plugin id '" + id + "'" + did_you_mean(id, ids());
  if (entries_.empty()) message += "; no plugins are loaded (check --plugin-dir)";
  throw PluginError(message);
}

std::vector<const PluginEntry*> PluginRegistry::list(std::optional<PluginKind> kind) const {
  std::vector<const PluginEntry*> out;
  for (const auto& [id, entry] : entries_) {
    if (!kind || entry.spec.kind == *kind) out.push_back(&entry);
  }
  return out;
}

std::vector<std::string> PluginRegistry::ids(std::optional<PluginKind> kind) const {
  std::vector<std::string> out;
  for (const PluginEntry* e : list(kind)) out.push_back(e->spec.id);
  return out;
}

const PluginEntry& PluginRegistry::entry_for(const nlohmann::json& config,
                                             const std::string& pointer,
                                             std::optional<PluginKind> expected_kind,
                                             std::string* id) const {
  std::string type_pointer = pointer;
  if (config.is_string()) {
    *id = config.get<std::string>();
  } else if (config.is_object()) {
    type_pointer = pointer_append(pointer, "type");
    if (!config.contains("type")) {
      throw ConfigError("missing \"type\": the plugin id" +
                            (expected_kind ? std::string(" of a ") + to_string(*expected_kind) : std::string()),
                        pointer_or_root(pointer));
    }
    if (!config["type"].is_string()) {
      throw ConfigError("\"type\" must be a plugin id string, got " + json_excerpt(config["type"]),
                        type_pointer);
    }
    *id = config["type"].get<std::string>();
  } else {
    throw ConfigError("expected a plugin id or an object with \"type\", got " + json_excerpt(config),
                      pointer_or_root(pointer));
  }
  try {
    const PluginEntry& entry = find(*id);
    if (expected_kind && entry.spec.kind != *expected_kind) {
      throw PluginError("'" + *id + "' is a " + to_string(entry.spec.kind) + " plugin, expected a " +
                        to_string(*expected_kind) + did_you_mean(*id, ids(*expected_kind)));
    }
    return entry;
  } catch (Error& e) {
    e.set_pointer(pointer_or_root(type_pointer));
    throw;
  }
}

std::unique_ptr<Component> PluginRegistry::create(const nlohmann::json& config,
                                                  const std::string& pointer,
                                                  std::optional<PluginKind> expected_kind) const {
  std::string id;
  const PluginEntry& entry = entry_for(config, pointer, expected_kind, &id);
  OptionReader reader(config.is_object() ? strip_type(config) : nlohmann::json::object(), pointer, id);
  std::unique_ptr<Component> made;
  call_plugin(id, pointer, "plugin factory", [&] {
    made = entry.spec.create(reader);
    reader.finish();
  });
  if (!made) {
    PluginError error("plugin factory returned nothing");
    error.set_plugin_id(id);
    throw error;
  }
  nlohmann::json resolved = reader.resolved();
  resolved["type"] = id;
  made->config_ = std::move(resolved);
  return made;
}

void PluginRegistry::throw_wrong_interface(const nlohmann::json& config, const std::string& pointer,
                                           const char* kind) const {
  PluginError error(std::string("plugin object does not implement the ") + kind + " interface");
  error.set_pointer(pointer_or_root(pointer));
  if (config.is_string()) error.set_plugin_id(config.get<std::string>());
  if (config.is_object() && config.contains("type") && config["type"].is_string()) {
    error.set_plugin_id(config["type"].get<std::string>());
  }
  throw error;
}

nlohmann::json PluginRegistry::resolve(const nlohmann::json& config, const std::string& pointer,
                                       std::optional<PluginKind> expected_kind) const {
  std::string id;
  const PluginEntry& entry = entry_for(config, pointer, expected_kind, &id);
  OptionReader reader(config.is_object() ? strip_type(config) : nlohmann::json::object(), pointer, id);
  call_plugin(id, pointer, "reading options", [&] {
    entry.spec.read_options(reader);
    reader.finish();
  });
  nlohmann::json resolved = reader.resolved();
  resolved["type"] = id;
  return resolved;
}

nlohmann::json PluginRegistry::describe_options(const std::string& id) const {
  const PluginEntry& entry = find(id);
  OptionReader reader(nlohmann::json::object(), "", id);
  reader.set_documenting(true);
  try {
    entry.spec.read_options(reader);
  } catch (const Error&) {
    // Cross-option checks can fail on the value-initialised required options of documentation
    // mode; what was read up to there is listed.
  }
  return reader.documentation();
}

std::vector<fs::path> plugin_search_path(const std::vector<std::string>& extra_dirs) {
  std::vector<fs::path> dirs;
  std::error_code ec;
  const fs::path exe = boost::dll::program_location().string();
  const fs::path built = exe.parent_path().parent_path() / "plugins";
  if (fs::is_directory(built, ec)) dirs.push_back(fs::canonical(built, ec));
  if (const char* env = std::getenv("INTERACT2AR_PLUGIN_PATH")) {
    std::stringstream list(env);
    std::string item;
    while (std::getline(list, item, ':')) {
      if (item.empty()) continue;
      if (fs::is_directory(item, ec)) dirs.emplace_back(item);
      else log_warn("INTERACT2AR_PLUGIN_PATH: skipping '", item, "': not a folder");
    }
  }
  for (const std::string& d : extra_dirs) {
    if (!fs::is_directory(d, ec)) throw PluginError("--plugin-dir '" + d + "' is not a folder");
    dirs.emplace_back(d);
  }
  // The same folder named twice is searched once.
  std::vector<fs::path> unique;
  for (const fs::path& d : dirs) {
    const fs::path c = fs::weakly_canonical(d, ec);
    if (std::find(unique.begin(), unique.end(), c) == unique.end()) unique.push_back(c);
  }
  return unique;
}

void load_plugins(PluginRegistry& registry, const std::vector<std::string>& extra_dirs) {
  for (const fs::path& dir : plugin_search_path(extra_dirs)) registry.load_directory(dir);
}

}  // namespace interact2ar
