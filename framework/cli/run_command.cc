#include <cstdlib>
#include <iostream>
#include <memory>

#include "cli_util.h"
#include "interact2ar/experiment.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/training/distributed.h"

namespace interact2ar::cli {

namespace {

// The ranks other than 0 report warnings and errors only: rank 0 speaks for the group.
void quiet_worker_rank() {
  if (log_level() < LogLevel::kWarn) set_log_level(LogLevel::kWarn);
  ::setenv("INTERACT2AR_PROGRESS", "off", 1);
}

// `run`, `train`, `train-evaluator` and `evaluate` share everything; all but `run` insist on
// their job ("train", "train_evaluator", "evaluate").
int run_or_train(const GlobalOptions& global, const Args& args, const std::string& command, const std::string& required_job = "") {
  std::string file, output_dir;
  std::vector<std::string> sets;
  bool dry_run = false, resume = false;
  po::options_description options(command + " options");
  options.add_options()
      ("set", po::value<std::vector<std::string>>(&sets)->composing(),
       "override, dotted.path=value (repeatable); the value is JSON or a bare string")
      ("output-dir", po::value<std::string>(&output_dir), "replaces the experiment's output_dir")
      ("resume", po::bool_switch(&resume), "continue training from each run folder's checkpoint.pt")
      ("dry-run", po::bool_switch(&dry_run), "validate and print the resolved runs; run nothing");
  po::variables_map vm;
  if (!parse_command(command, command + " <experiment.json> [--set a.b=v]... [--output-dir D] [--resume] [--dry-run]", args, options,
                     {{"experiment", &file}}, vm)) {
    return 0;
  }
  if (file.empty()) {
    throw UsageError(command + ": which experiment? e.g. interact2ar " + command + " experiments/" +
                     (command == "train" ? "train_small.json" : command == "train-evaluator" ? "evaluator_full.json" : command == "evaluate" ? "table1_evaluators.json" : "memory_ablation.json"));
  }

  ExperimentRunOptions run_options;
  for (const std::string& s : sets) run_options.overrides.push_back(Override::parse(s));
  if (!output_dir.empty()) run_options.output_dir = output_dir;
  run_options.dry_run = dry_run;
  run_options.resume = resume;
  if (!required_job.empty()) {
    const nlohmann::json composed = compose_experiment(file, run_options.overrides);
    const std::string job = composed.value("job", std::string());
    if (job != required_job) {
      ConfigError e("interact2ar " + command + " runs experiments whose job is \"" + required_job + "\", this one's is \"" + job + "\" (use interact2ar run)");
      e.set_file(file);
      e.set_pointer("/job");
      throw e;
    }
  }

  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  // Under `interact2ar launch`, torchrun or srun: one rank of a data-parallel group.
  const training::WorldSpec world = training::world_from_environment();
  std::unique_ptr<training::ProcessGroup> group;
  if (world.size > 1 && !dry_run) {
    if (world.rank != 0) quiet_worker_rank();
    group = std::make_unique<training::ProcessGroup>(world);
    run_options.group = group.get();
  }
  const ExperimentResult result = run_experiment(file, registry, run_options);
  if (world.rank != 0) return 0;
  if (dry_run) {
    nlohmann::json out = nlohmann::json::array();
    for (const ExperimentRun& r : result.runs) {
      out.push_back({{"run", r.name}, {"sweep_values", r.sweep_values}, {"config", r.config}});
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::cout << "results in " << result.output_dir.string() << " (" << result.runs.size()
            << " run(s); summary.md)\n";
  return 0;
}

}  // namespace

int run_command(const GlobalOptions& global, const Args& args) { return run_or_train(global, args, "run"); }
int train_command(const GlobalOptions& global, const Args& args) { return run_or_train(global, args, "train", "train"); }
int train_evaluator_command(const GlobalOptions& global, const Args& args) {
  return run_or_train(global, args, "train-evaluator", "train_evaluator");
}
int evaluate_command(const GlobalOptions& global, const Args& args) { return run_or_train(global, args, "evaluate", "evaluate"); }

}  // namespace interact2ar::cli
