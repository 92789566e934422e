// Experiment sections that several jobs read the same way. Internal to the jobs library.
#pragma once

#include <cstdint>
#include <string>

#include "interact2ar/data/interx.h"
#include "interact2ar/options.h"

namespace interact2ar {

// The experiment's "data" section (strict), its resolved value recorded. `default_root`: used when
// it has no "root" (a job that writes its own dataset).
data::InterXOptions read_data_section(OptionReader& experiment, const std::string& doc, const std::string& default_root = "");

// `training.threads` of a training job: torch intra-op threads, 0 meaning the process's
// (configured_threads()), resolved to the concrete number so config.resolved.json says what ran.
// A training's result depends on it: parallel reductions add their partial results in an order
// set by how many threads share the work, and training turns a last-bit difference into another model.
int64_t read_threads(OptionReader& training);

}  // namespace interact2ar
