#include "interact2ar/experiment.h"

#include <algorithm>

#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/json_pointer.h"
#include "interact2ar/options.h"
#include "interact2ar/utf8.h"

namespace interact2ar {

namespace fs = std::filesystem;

Override Override::parse(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw UsageError("--set expects path=value (e.g. generation.memory.short_frames=30), got '" +
                     text + "'");
  }
  if (!is_valid_utf8(text)) throw UsageError("--set: the argument is not valid UTF-8");
  Override o;
  o.path = text.substr(0, eq);
  const std::string value = text.substr(eq + 1);
  try {
    o.value = nlohmann::json::parse(value);
  } catch (const nlohmann::json::exception&) {  // a syntax error or a number beyond a double
    o.value = value;  // a bare word is a string: --set generation.memory.type=memory.none
  }
  return o;
}

nlohmann::json merge_json(nlohmann::json base, const nlohmann::json& overlay) {
  if (!base.is_object() || !overlay.is_object()) return overlay;
  for (auto it = overlay.begin(); it != overlay.end(); ++it) {
    if (it.value().is_null()) {
      base.erase(it.key());
    } else if (base.contains(it.key()) && base[it.key()].is_object() && it.value().is_object()) {
      base[it.key()] = merge_json(base[it.key()], it.value());
    } else {
      base[it.key()] = it.value();
    }
  }
  return base;
}

void set_dotted(nlohmann::json& root, const std::string& dotted, nlohmann::json value) {
  if (dotted.empty()) throw ConfigError("empty path");
  nlohmann::json* node = &root;
  std::string walked;
  for (const std::string& part : split_dotted(dotted)) {
    if (node->is_null()) *node = nlohmann::json::object();
    if (node->is_array()) {
      // Nine digits at most: no array of a configuration is that long, and stoul cannot overflow.
      const bool numeric = !part.empty() && part.size() <= 9 && std::all_of(part.begin(), part.end(), ::isdigit);
      const size_t index = numeric ? std::stoul(part) : 0;
      if (!numeric || index >= node->size()) {
        throw ConfigError("path '" + dotted + "': '" + part + "' is no index of the array at " + pointer_or_root(walked));
      }
      node = &(*node)[index];
    } else if (node->is_object()) {
      node = &(*node)[part];
    } else {
      throw ConfigError("path '" + dotted + "' runs through " + json_excerpt(*node) + " at " + pointer_or_root(walked) +
                        ", which is not an object");
    }
    walked = pointer_append(walked, part);
  }
  *node = std::move(value);
}

namespace {

nlohmann::json compose_file(const fs::path& file, std::vector<fs::path>& stack) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(file, ec);
  if (std::find(stack.begin(), stack.end(), canonical) != stack.end()) {
    std::string cycle;
    for (const fs::path& p : stack) cycle += p.filename().string() + " -> ";
    ConfigError e("\"extends\" cycle: " + cycle + canonical.filename().string(), "/extends");
    e.set_file(stack.back().string());
    throw e;
  }
  nlohmann::json doc = read_json_file(file);
  if (!doc.is_object()) {
    ConfigError e("an experiment must be a JSON object, got " + json_excerpt(doc), "/");
    e.set_file(file.string());
    throw e;
  }
  stack.push_back(canonical);
  nlohmann::json composed = nlohmann::json::object();
  if (doc.contains("extends")) {
    nlohmann::json bases = doc["extends"];
    if (bases.is_string()) bases = nlohmann::json::array({bases});
    if (!bases.is_array()) {
      ConfigError e("\"extends\" must be a path or a list of paths, got " + json_excerpt(bases), "/extends");
      e.set_file(file.string());
      throw e;
    }
    for (size_t i = 0; i < bases.size(); ++i) {
      if (!bases[i].is_string()) {
        ConfigError e("expected a path, got " + json_excerpt(bases[i]), pointer_append("/extends", i));
        e.set_file(file.string());
        throw e;
      }
      fs::path base = bases[i].get<std::string>();
      if (base.is_relative()) base = file.parent_path() / base;
      if (!fs::exists(base, ec)) {
        ConfigError e("base experiment '" + bases[i].get<std::string>() + "' not found (looked for " +
                          base.string() + ")",
                      bases.size() == 1 && doc["extends"].is_string() ? "/extends"
                                                                       : pointer_append("/extends", i));
        e.set_file(file.string());
        throw e;
      }
      composed = merge_json(composed, compose_file(base, stack));
    }
    doc.erase("extends");
  }
  stack.pop_back();
  return merge_json(composed, doc);
}

}  // namespace

void apply_overrides(nlohmann::json& root, const std::vector<Override>& overrides) {
  for (const Override& o : overrides) {
    try {
      set_dotted(root, o.path, o.value);
    } catch (ConfigError& e) {
      throw UsageError("--set " + o.path + ": " + e.message());
    }
  }
}

void apply_overrides(nlohmann::json& root, const std::vector<std::string>& texts) {
  std::vector<Override> overrides;
  for (const std::string& t : texts) overrides.push_back(Override::parse(t));
  apply_overrides(root, overrides);
}

nlohmann::json compose_experiment(const fs::path& file, const std::vector<Override>& overrides) {
  std::vector<fs::path> stack;
  nlohmann::json composed = compose_file(file, stack);
  apply_overrides(composed, overrides);
  return composed;
}

std::vector<ExperimentRun> expand_sweep(const nlohmann::json& composed,
                                        const std::string& experiment_name) {
  nlohmann::json base = composed;
  nlohmann::json sweep = nlohmann::json::object();
  if (base.contains("sweep")) {
    sweep = base["sweep"];
    base.erase("sweep");
    if (!sweep.is_object()) {
      throw ConfigError("\"sweep\" must be an object {\"dotted.path\": [values...]}, got " +
                            json_excerpt(sweep),
                        "/sweep");
    }
  }
  std::vector<std::string> keys;
  for (auto it = sweep.begin(); it != sweep.end(); ++it) {
    const std::string pointer = pointer_append("/sweep", it.key());
    if (!it.value().is_array() || it.value().empty()) {
      throw ConfigError("a sweep key takes a non-empty list of values, got " + json_excerpt(it.value()),
                        pointer);
    }
    if (it.key() == "sweep" || it.key() == "extends" || it.key().rfind("sweep.", 0) == 0) {
      throw ConfigError("\"" + it.key() + "\" cannot be swept", pointer);
    }
    keys.push_back(it.key());
  }
  std::vector<ExperimentRun> runs;
  if (keys.empty()) {
    runs.push_back({experiment_name, base, nlohmann::json::object()});
    return runs;
  }
  size_t total = 1;
  for (const std::string& k : keys) total *= sweep[k].size();
  for (size_t n = 0; n < total; ++n) {
    ExperimentRun run;
    run.config = base;
    run.sweep_values = nlohmann::json::object();
    size_t rest = n;
    // Last key varies fastest, like nested loops written in key order.
    std::vector<size_t> choice(keys.size());
    for (size_t k = keys.size(); k-- > 0;) {
      choice[k] = rest % sweep[keys[k]].size();
      rest /= sweep[keys[k]].size();
    }
    for (size_t k = 0; k < keys.size(); ++k) {
      const nlohmann::json& value = sweep[keys[k]][choice[k]];
      try {
        set_dotted(run.config, keys[k], value);
      } catch (ConfigError& e) {
        e.set_pointer(pointer_append("/sweep", keys[k]));
        throw;
      }
      run.sweep_values[keys[k]] = value;
    }
    char name[32];
    std::snprintf(name, sizeof name, "run-%03zu", n);
    run.name = name;
    runs.push_back(std::move(run));
  }
  return runs;
}

}  // namespace interact2ar
