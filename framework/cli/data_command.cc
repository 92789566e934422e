// `interact2ar data inspect <root>`: what a dataset folder holds, and what is wrong with it.
#include <ATen/ATen.h>

#include <algorithm>
#include <iomanip>
#include <iostream>

#include "cli_util.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/experiment.h"
#include "interact2ar/suggest.h"

namespace interact2ar::cli {

namespace {

void print_inspection(const data::InterXDataset& ds) {
  const double fps = static_cast<double>(ds.options.target_fps);
  std::cout << "dataset " << ds.options.root << (ds.from_cache ? " (processed cache)" : "") << "\n\n";
  std::cout << std::left << std::setw(8) << "split" << std::right << std::setw(10) << "sequences" << std::setw(10)
            << "frames" << std::setw(9) << "min" << std::setw(9) << "median" << std::setw(9) << "mean" << std::setw(9)
            << "max" << std::setw(10) << "excluded" << std::setw(9) << "cropped" << std::setw(9) << "broken\n";
  // Splits in the order the options list them (train, val, test), not alphabetically.
  std::vector<std::pair<std::string, const data::DatasetSplit*>> splits;
  for (const std::string& name : ds.options.splits) splits.emplace_back(name, &ds.splits.at(name));
  for (const auto& [name, split_ptr] : splits) {
    const data::DatasetSplit& split = *split_ptr;
    std::vector<int64_t> lengths;
    int64_t frames = 0;
    for (const auto& s : split.sequences) {
      lengths.push_back(s.motion.size(0));
      frames += s.motion.size(0);
    }
    std::sort(lengths.begin(), lengths.end());
    auto sec = [&](double f) {
      std::ostringstream o;
      o << std::fixed << std::setprecision(1) << f / fps << "s";
      return o.str();
    };
    const bool any = !lengths.empty();
    std::cout << std::left << std::setw(8) << name << std::right << std::setw(10) << split.sequences.size() << std::setw(10)
              << frames << std::setw(9) << (any ? sec(static_cast<double>(lengths.front())) : "-") << std::setw(9)
              << (any ? sec(static_cast<double>(lengths[lengths.size() / 2])) : "-") << std::setw(9)
              << (any ? sec(static_cast<double>(frames) / static_cast<double>(lengths.size())) : "-") << std::setw(9)
              << (any ? sec(static_cast<double>(lengths.back())) : "-") << std::setw(10) << split.excluded_short
              << std::setw(9) << split.cropped << std::setw(8) << split.problems.total() << "\n";
  }
  std::cout << "\nsequences per action\n";
  std::cout << std::left << std::setw(6) << "A" << std::setw(24) << "action";
  for (const auto& [name, split] : splits) std::cout << std::right << std::setw(8) << name;
  std::cout << "\n";
  for (size_t a = 0; a < ds.actions.size(); ++a) {
    std::cout << std::left << std::setw(6) << a << std::setw(24) << ds.actions[a];
    for (const auto& [name, split] : splits) {
      const auto n = std::count_if(split->sequences.begin(), split->sequences.end(),
                                   [&](const data::MotionSequence& s) { return s.action == static_cast<int64_t>(a); });
      std::cout << std::right << std::setw(8) << n;
    }
    std::cout << "\n";
  }
  bool header = false;
  for (const auto& [name, split_ptr] : splits) {
    const data::DatasetSplit& split = *split_ptr;
    if (split.problems.total() == 0) continue;
    if (!header) std::cout << "\nproblems (skipped sequences)\n";
    header = true;
    for (const auto& [kind, n] : split.problems.counts) std::cout << "  " << name << ": " << kind << " x" << n << "\n";
    for (const std::string& e : split.problems.examples) std::cout << "    " << e << "\n";
  }
  if (!header) std::cout << "\nproblems: none\n";
}

}  // namespace

int data_command(const GlobalOptions&, const Args& args) {
  std::string action, root;
  std::vector<std::string> sets;
  bool no_cache = false;
  po::options_description options("data inspect options");
  options.add_options()
      ("set", po::value<std::vector<std::string>>(&sets)->composing(),
       "dataset option key=value (repeatable): min_frames, max_frames, on_problem, cache_dir, splits, ...")
      ("no-cache", po::bool_switch(&no_cache), "read the files even when a processed cache exists");
  po::variables_map vm;
  if (!parse_command("data", "data inspect <root> [--set key=value]... [--no-cache]", args, options, {{"action", &action}, {"root", &root}}, vm)) return 0;
  if (action != "inspect") {
    throw UsageError("data: unknown action '" + action + "'" + did_you_mean(action, {"inspect"}) + " (use 'data inspect <root>')");
  }
  if (root.empty()) throw UsageError("data inspect: which dataset folder?");
  // Inspection reports problems instead of stopping at the first one.
  nlohmann::json config = {{"root", root}, {"on_problem", "skip"}};
  if (no_cache) config["cache"] = false;
  apply_overrides(config, sets);
  OptionReader reader(config, "", "data");
  data::InterXOptions o;
  try {
    o = data::InterXOptions::read(reader);
    reader.finish();
  } catch (Error& e) {
    e.set_file("--set");
    throw;
  }
  print_inspection(data::load_interx(o));
  return 0;
}

}  // namespace interact2ar::cli
