// Experiments: JSON files that say what to run, composed and expanded before anything runs.
//
// Loading an experiment file goes through these steps, each with errors naming the file and the
// JSON pointer of the bad value:
//   1. "extends": a path (or list of paths, relative to the including file) of experiments to
//      start from. Bases are merged first, in order, then the file itself on top: objects merge
//      key by key, anything else replaces, and null deletes the key. Cycles are errors.
//   2. Overrides from the command line, `--set generation.memory.short_frames=30`: the value is
//      parsed as JSON when it is valid JSON, else taken as a string.
//   3. "sweep": {"dotted.path": [v1, v2, ...], ...} expands into one run per combination (the
//      cartesian product over keys, in key order); each value replaces the value at its path.
// The runs' configurations are then validated (strictly: unknown keys are errors) before the
// first one starts, and each run's fully resolved configuration is written next to its outputs.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/export.h"

namespace interact2ar {

// "path=value" from --set, split and parsed. UsageError for text without '='.
struct INTERACT2AR_API Override {
  std::string path;       // dotted, as written
  nlohmann::json value;
  static Override parse(const std::string& text);
};

// Applies --set overrides in order to `root` (any JSON object: an experiment, a plugin's
// options). A path running through a non-object is a UsageError naming the override.
INTERACT2AR_API void apply_overrides(nlohmann::json& root, const std::vector<Override>& overrides);
INTERACT2AR_API void apply_overrides(nlohmann::json& root, const std::vector<std::string>& texts);

// One expanded run of an experiment.
struct INTERACT2AR_API ExperimentRun {
  std::string name;              // "run-003" for sweeps, the experiment's name otherwise
  nlohmann::json config;         // composed configuration, "extends" and "sweep" removed
  nlohmann::json sweep_values;   // {"dotted.path": value} chosen for this run; {} without sweep
};

// Steps 1 and 2: the composed configuration of `file` (still holding its "sweep").
INTERACT2AR_API nlohmann::json compose_experiment(const std::filesystem::path& file,
                                                  const std::vector<Override>& overrides = {});

// Deep merge used by "extends": returns `base` with `overlay` merged on top.
INTERACT2AR_API nlohmann::json merge_json(nlohmann::json base, const nlohmann::json& overlay);

// Sets `value` at a dotted path, creating objects on the way. ConfigError when the path runs
// through a non-object value.
INTERACT2AR_API void set_dotted(nlohmann::json& root, const std::string& dotted,
                                nlohmann::json value);

// Step 3: one ExperimentRun per sweep combination (one run without a sweep).
INTERACT2AR_API std::vector<ExperimentRun> expand_sweep(const nlohmann::json& composed,
                                                        const std::string& experiment_name);

}  // namespace interact2ar
