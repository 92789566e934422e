// The interact2ar command line: global options first (or anywhere), then a subcommand.
//
// run() is the only place that turns exceptions into exit codes: each interact2ar::Error becomes
// "interact2ar: <kind>: <message>" on one stderr line and the exit code of its kind (errors.h);
// anything else is an internal error (exit 1). main.cc calls it; the CLI tests call it in-process.
#include <iostream>

#include <boost/program_options.hpp>

#include "commands.h"
#include "interact2ar/errors.h"
#include "interact2ar/logging.h"
#include "interact2ar/suggest.h"
#include "interact2ar/threads.h"

namespace po = boost::program_options;
using namespace interact2ar;

namespace {

struct CommandInfo {
  const char* name;
  const char* summary;
  int (*run)(const cli::GlobalOptions&, const cli::Args&);
};

const CommandInfo kCommands[] = {
    {"plugins", "list plugins, or show one plugin's options (plugins show <id>)", cli::plugins_command},
    {"memory", "inspect a memory strategy (memory inspect --strategy <id> --history N)", cli::memory_command},
    {"run", "run an experiment file (run <experiment.json> [--set a.b=v] [--dry-run])", cli::run_command},
    {"train", "train a diffusion model or a learned baseline (train <experiment.json> [--resume]): run for job \"train\"", cli::train_command},
    {"train-evaluator", "train an evaluator contrastively (train-evaluator <experiment.json> [--resume]): run for job \"train_evaluator\"", cli::train_evaluator_command},
    {"evaluate", "evaluate methods with trained evaluators, tables like the paper's (evaluate <experiment.json>): run for job \"evaluate\"", cli::evaluate_command},
    {"metrics", "distribution metrics from feature arrays (metrics --real A.npy --generated B.npy [--text T.npy])", cli::metrics_command},
    {"generate", "sample interactions from a checkpoint (generate --checkpoint C --prompt \"...\" --out DIR)", cli::generate_command},
    {"data", "datasets: data inspect | synth | stats | sheet", cli::data_command},
    {"text", "word vectors and tokens: text build-cache | tokenize", cli::text_command},
    {"export", "export a motion as npz / bvh / glb / joints (export <motion> --format F --out DIR)", cli::export_command},
    {"stream", "generate window by window, one JSON line per window; prompt changes and disturbances from stdin (stream --checkpoint C --prompt \"...\")", cli::stream_command},
    {"refine", "clean up foot skating and floor penetration (refine <motion> --out OUT.npz [--postprocess P])", cli::refine_command},
    {"checkpoint", "load a trained model's checkpoint and show what it holds (checkpoint <checkpoint.pt>)", cli::checkpoint_command},
    {"probe", "how much of its noisy input a denoiser uses: x0 error per diffusion step on its own data (probe --checkpoint C)", cli::probe_command},
    {"render", "draw a motion to mp4 / gif / png contact sheet (render <motion> --out F)", cli::render_command},
    {"view", "a self-contained HTML page that plays motions in 3-D, side by side (view <motion | sample folder>... --out F.html)", cli::view_command},
    {"new-plugin", "start a plugin of your own (new-plugin memory <name>)", cli::new_plugin_command},
    {"launch", "start N worker processes of one c10d group, torchrun's way (launch --nproc-per-node N -- train exp.json)", cli::launch_command},
    {"bench", "speed benchmarks (bench fk | data | synth | refine | denoiser | allreduce | data-parallel | compare | baseline)", cli::bench_command},
};

void print_usage(const po::options_description& global) {
  std::cout << "usage: interact2ar [global options] <command> [arguments]\n\ncommands:\n";
  for (const CommandInfo& c : kCommands) {
    const std::string name = c.name;
    std::cout << "  " << name << std::string(name.size() < 17 ? 17 - name.size() : 1, ' ') << c.summary << "\n";
  }
  std::cout << "\n" << global << "\nRun 'interact2ar <command> --help' for a command's arguments.\n";
}

int run_main(int argc, char** argv) {
  cli::GlobalOptions global;
  std::string level;
  po::options_description global_options("global options");
  global_options.add_options()
      ("help,h", "show this help")
      ("version", "print the version")
      ("log-level", po::value<std::string>(&level)->default_value("info"),
       "trace, debug, info, warn, error or off")
      ("plugin-dir", po::value<std::vector<std::string>>(&global.plugin_dirs)->composing(),
       "another folder of plugin libraries (repeatable); INTERACT2AR_PLUGIN_PATH adds more")
      ("threads", po::value<int>(&global.threads)->default_value(0),
       "threads for torch and TBB (0 = all cores)");
  po::options_description positional_names;
  positional_names.add_options()("command", po::value<std::string>())(
      "args", po::value<std::vector<std::string>>());
  po::options_description all;
  all.add(global_options).add(positional_names);
  po::positional_options_description positional;
  positional.add("command", 1).add("args", -1);

  po::variables_map vm;
  po::parsed_options parsed = [&] {
    try {
      return po::command_line_parser(argc, argv).options(all).positional(positional).allow_unregistered().run();
    } catch (const po::error& e) {
      throw UsageError(e.what());
    }
  }();
  try {
    po::store(parsed, vm);
    po::notify(vm);
  } catch (const po::error& e) {
    throw UsageError(e.what());
  }
  set_log_level(parse_log_level(level));

  if (vm.count("version")) {
    std::cout << "interact2ar " << INTERACT2AR_VERSION << "\n";
    return 0;
  }
  if (!vm.count("command")) {
    print_usage(global_options);
    return vm.count("help") ? 0 : exit_code(ErrorKind::kUsage);
  }
  const std::string command = vm["command"].as<std::string>();
  std::vector<std::string> rest = po::collect_unrecognized(parsed.options, po::include_positional);
  rest.erase(rest.begin());  // the command itself
  if (vm.count("help")) rest.push_back("--help");

  for (const CommandInfo& c : kCommands) {
    if (command == c.name) {
      configure_threads(global.threads);
      return c.run(global, rest);
    }
  }
  std::vector<std::string> names;
  for (const CommandInfo& c : kCommands) names.emplace_back(c.name);
  throw UsageError("unknown command '" + command + "'" + did_you_mean(command, names) +
                   "; run 'interact2ar --help'");
}

}  // namespace

int interact2ar::cli::run(int argc, char** argv) {
  try {
    return run_main(argc, argv);
  } catch (const Error& e) {
    std::cerr << "interact2ar: " << to_string(e.kind()) << ": " << e.what() << std::endl;
    return exit_code(e.kind());
  } catch (const std::exception& e) {
    std::string what = e.what();
    const size_t newline = what.find('\n');  // c10::Error appends a backtrace
    if (newline != std::string::npos) what = what.substr(0, newline);
    std::cerr << "interact2ar: internal error: " << what << std::endl;
    return kExitInternal;
  }
}
