// Small helpers shared by the subcommands.
#pragma once

#include <iostream>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "commands.h"
#include "interact2ar/errors.h"
#include "interact2ar/utf8.h"

namespace interact2ar::cli {

namespace po = boost::program_options;

// Parses `args` against `options` (+ positionals); --help prints usage and returns false.
// Program_options' own errors become UsageError naming the subcommand.
inline bool parse_args(const std::string& command, const std::string& usage, const Args& args,
                       const po::options_description& options,
                       const po::positional_options_description& positional,
                       po::variables_map& vm) {
  // Arguments reach JSON outputs (prompts, paths, --set values), which must be valid UTF-8.
  for (size_t i = 0; i < args.size(); ++i) {
    if (!is_valid_utf8(args[i])) throw UsageError(command + ": argument " + std::to_string(i + 1) + " is not valid UTF-8");
  }
  po::options_description all(options);
  all.add_options()("help,h", "show this help");
  try {
    po::store(po::command_line_parser(args).options(all).positional(positional).run(), vm);
    // --help works even when required options are missing: check it before notify().
    if (vm.count("help")) {
      std::cout << "usage: interact2ar " << usage << "\n\n" << all << "\n";
      return false;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    throw UsageError(command + ": " + e.what() + " (see interact2ar " + command + " --help)");
  }
  return true;
}

// A positional argument: its name in messages and where its value goes.
struct Positional {
  const char* name;
  std::string* value;
};

// parse_args() for a subcommand whose positionals (in order) are `positionals`.
inline bool parse_command(const std::string& command, const std::string& usage, const Args& args,
                          const po::options_description& options, const std::vector<Positional>& positionals,
                          po::variables_map& vm) {
  po::options_description hidden;
  po::positional_options_description positional;
  for (const Positional& p : positionals) {
    hidden.add_options()(p.name, po::value<std::string>(p.value));
    positional.add(p.name, 1);
  }
  po::options_description all;
  all.add(options).add(hidden);
  return parse_args(command, usage, args, all, positional, vm);
}

// --weights ema|raw of the commands that load a trained model: its moving averages (what training
// recommends for sampling) or its raw weights, to see what the average changes.
inline void add_weights_option(po::options_description& options, std::string& weights) {
  options.add_options()("weights", po::value<std::string>(&weights)->default_value("ema"),
                        "which of the checkpoint's weights: ema (the moving averages) or raw (the last step's)");
}
// True for "ema"; UsageError naming `command` for anything but "ema" or "raw".
inline bool moving_average_weights(const std::string& command, const std::string& weights) {
  if (weights != "ema" && weights != "raw") throw UsageError(command + ": --weights must be ema or raw, got '" + weights + "'");
  return weights == "ema";
}

}  // namespace interact2ar::cli
