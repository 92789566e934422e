// Subcommands of the `interact2ar` executable. Each parses its own arguments (after the
// subcommand name) and returns the process exit code; errors are thrown as interact2ar::Error
// and turned into one line and an exit code by run().
#pragma once

#include <string>
#include <vector>

namespace interact2ar::cli {

struct GlobalOptions {
  std::vector<std::string> plugin_dirs;
  int threads = 0;
};

using Args = std::vector<std::string>;

// The whole command line as main() receives it: parses the global options, runs the subcommand,
// and returns the exit code (errors printed as one line on stderr). Each call configures the log
// level and threads anew, so it can be called more than once in a process.
int run(int argc, char** argv);

int plugins_command(const GlobalOptions& global, const Args& args);
int memory_command(const GlobalOptions& global, const Args& args);
int run_command(const GlobalOptions& global, const Args& args);
int train_command(const GlobalOptions& global, const Args& args);  // run_command.cc
int train_evaluator_command(const GlobalOptions& global, const Args& args);  // run_command.cc
int evaluate_command(const GlobalOptions& global, const Args& args);  // run_command.cc
int metrics_command(const GlobalOptions& global, const Args& args);
int generate_command(const GlobalOptions& global, const Args& args);
int bench_command(const GlobalOptions& global, const Args& args);
int bench_denoiser(const GlobalOptions& global, const Args& args);  // bench_denoiser.cc
int bench_allreduce(const GlobalOptions& global, const Args& args);  // bench_allreduce.cc
int bench_data_parallel(const GlobalOptions& global, const Args& args);  // bench_data_parallel.cc
int bench_compare(const GlobalOptions& global, const Args& args);  // bench_compare.cc
int bench_baseline(const GlobalOptions& global, const Args& args);  // bench_baseline.cc
int launch_command(const GlobalOptions& global, const Args& args);
// Runs the Google Benchmarks registered so far; `arguments` = program name + --benchmark_* flags.
void run_registered_benchmarks(std::vector<std::string>& arguments);  // bench_command.cc
int data_command(const GlobalOptions& global, const Args& args);
int text_command(const GlobalOptions& global, const Args& args);
int export_command(const GlobalOptions& global, const Args& args);
int refine_command(const GlobalOptions& global, const Args& args);
int stream_command(const GlobalOptions& global, const Args& args);
int render_command(const GlobalOptions& global, const Args& args);
int view_command(const GlobalOptions& global, const Args& args);
int checkpoint_command(const GlobalOptions& global, const Args& args);
int probe_command(const GlobalOptions& global, const Args& args);
int new_plugin_command(const GlobalOptions& global, const Args& args);

}  // namespace interact2ar::cli
