// Jobs: what an experiment file runs ("job": "memory_report", later "quickstart", "train", ...).
//
// A job is built into the framework. Its factory reads the sections it uses from the experiment
// (strictly, through OptionReaders, so a section or key the job does not use is an error), and
// returns a Job whose run() writes its outputs into the run's folder. run_experiment() does the
// rest: composition, sweep expansion, validation of every run before the first starts, resolved
// configurations next to every output, and a summary table over the runs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interact2ar/experiment.h"
#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar {

class PluginRegistry;
namespace training {
class ProcessGroup;
struct DiffusionBatchOptions;  // training/diffusion_batch.h
}

struct INTERACT2AR_API RunContext {
  std::string name;                 // run name ("run-003", or the experiment's name)
  std::filesystem::path output_dir; // exists when run() is called
  uint64_t seed = 0;                // the experiment seed; derive per component (seed.h)
  const PluginRegistry* registry = nullptr;
  bool resume = false;              // continue from the run folder's checkpoint (jobs that train)
  // Data-parallel training (training/distributed.h): this process's group, null when it trains
  // alone. Only rank 0 writes into output_dir (the others may not even see it).
  training::ProcessGroup* group = nullptr;
  bool writes_outputs = true;       // false on the ranks other than 0
};

class INTERACT2AR_API Job {
 public:
  virtual ~Job();
  // Runs and returns one summary row: a flat JSON object of scalars (strings, numbers) that
  // becomes a row of summary.md / summary.csv. Anything else may be nested for summarize().
  virtual nlohmann::json run(const RunContext& context) = 0;
};

struct INTERACT2AR_API JobSpec {
  std::string name;
  std::string description;
  // Reads the job's sections from the experiment reader (the top-level keys "name", "seed", ...
  // are already read) and builds the job. Must not run anything expensive.
  std::function<std::unique_ptr<Job>(OptionReader& experiment, const PluginRegistry& registry)> create;
  // Optional: called once after all runs with the experiment folder and every run's summary.
  std::function<void(const std::filesystem::path& output_dir,
                     const std::vector<nlohmann::json>& summaries)> summarize;
  // Runs as one of several data-parallel processes (`interact2ar launch`): the jobs that train.
  bool distributed = false;
};

INTERACT2AR_API const std::vector<JobSpec>& job_specs();

struct INTERACT2AR_API ExperimentRunOptions {
  std::vector<Override> overrides;
  std::optional<std::string> output_dir;  // replaces the experiment's "output_dir"
  bool dry_run = false;                   // validate and print, run nothing, write nothing
  bool resume = false;                    // handed to every run (RunContext::resume)
  training::ProcessGroup* group = nullptr; // handed to every run; only jobs marked distributed accept one
};

struct INTERACT2AR_API ExperimentResult {
  std::filesystem::path output_dir;
  std::vector<ExperimentRun> runs;          // with resolved configs
  std::vector<nlohmann::json> summaries;    // one per run (empty for a dry run)
};

// Composes, expands, validates and runs an experiment file. Every error carries the file.
INTERACT2AR_API ExperimentResult run_experiment(const std::filesystem::path& file,
                                                const PluginRegistry& registry,
                                                const ExperimentRunOptions& options);

// The crops, windows, texts and dropouts the "train" job draws a diffusion model's batches with,
// from its resolved "training" section (a checkpoint's config): what `probe` measures it on.
// A ConfigError names the key when the section does not read as the train job reads it.
INTERACT2AR_API training::DiffusionBatchOptions train_batch_options(const nlohmann::json& training);

}  // namespace interact2ar
