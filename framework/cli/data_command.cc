// `interact2ar data inspect|synth|stats|sheet`: datasets in the Inter-X layout.
//   inspect <root>   what a dataset folder holds, and what is wrong with it
//   synth --out DIR  writes the synthetic Inter-X (synth/dataset.h)
//   stats <root>     counts, lengths and the plausibility figures per action
//   sheet <root>     one frame strip per action in one picture
#include <ATen/ATen.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iostream>

#include "cli_util.h"
#include "interact2ar/parallel.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/experiment.h"
#include "interact2ar/files.h"
#include "interact2ar/render/stick_figure.h"
#include "interact2ar/suggest.h"
#include "interact2ar/synth/actions.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/synth/plausibility.h"
#include "interact2ar/threads.h"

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


data::InterXDataset load_for(const std::string& command, const std::string& root, const std::vector<std::string>& sets, bool no_cache) {
  if (root.empty()) throw UsageError("data " + command + ": which dataset folder?");
  // Reports name problems instead of stopping at the first one.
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
  return data::load_interx(o);
}

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

int synth_command(const Args& args) {
  synth::SynthDatasetOptions o;
  std::string out;
  int64_t seed = 0;
  bool no_compress = false;
  po::options_description options("data synth options");
  options.add_options()
      ("out", po::value<std::string>(&out)->required(), "output folder (new, empty, or an earlier synthetic dataset)")
      ("preset", po::value<std::string>(&o.preset)->default_value("quickstart"), "quickstart (1,500 sequences), interx (11,388) or custom")
      ("sequences", po::value<int64_t>(&o.sequences)->default_value(0), "number of sequences (0: the preset's)")
      ("seed", po::value<int64_t>(&seed)->default_value(0), "random seed: the same seed writes the same dataset")
      ("no-compress", po::bool_switch(&no_compress), "store the npz files without deflate (faster, about 2x larger)");
  po::variables_map vm;
  if (!parse_command("data synth", "data synth --out DIR [--preset quickstart|interx|custom] [--sequences N] [--seed S]", args,
                     options, {}, vm)) {
    return 0;
  }
  if (o.sequences < 0) throw UsageError("data synth: --sequences must be positive, got " + std::to_string(o.sequences));
  if (seed < 0) throw UsageError("data synth: --seed must be non-negative, got " + std::to_string(seed));
  o.out = out;
  o.seed = static_cast<uint64_t>(seed);
  o.compress = !no_compress;
  try {
    synth::SynthDatasetOptions::preset_sequences(o.preset);
  } catch (Error&) {
    throw UsageError("data synth: unknown --preset '" + o.preset + "'" + did_you_mean(o.preset, {"quickstart", "interx", "custom"}));
  }
  if (o.preset == "custom" && o.sequences == 0) throw UsageError("data synth: --preset custom needs --sequences N");
  const synth::SynthDatasetReport r = synth::write_synthetic_interx(o);
  std::cout << "wrote " << r.sequences << " sequences (" << r.groups << " groups; train " << r.split_sequences.at("train") << ", val "
            << r.split_sequences.at("val") << ", test " << r.split_sequences.at("test") << ") to " << o.out.string() << " in "
            << fixed(r.seconds, 1) << " s (" << fixed(static_cast<double>(r.sequences) / r.seconds, 1) << " seq/s); "
            << r.retries << " choreographies rejected and redrawn\n";
  std::cout << "worst over the dataset: lowest foot " << fixed(r.worst.min_foot_height, 3) << " m, foot slide on contact "
            << fixed(r.worst.contact_speed_max, 3) << " m/s (worst sequence mean " << fixed(r.worst.contact_speed_mean, 3)
            << "), closest pelvises " << fixed(r.worst.min_pelvis_distance, 2) << " m, fastest joint "
            << fixed(r.worst.max_joint_speed, 2) << " m/s\n";
  return 0;
}

// Plausibility per sequence of a loaded dataset, in the files' own world (floor at y = 0).
struct SequenceFigures {
  const data::MotionSequence* sequence;
  std::string split;
  synth::PlausibilityReport report;
  std::vector<std::string> violations;
};

std::vector<SequenceFigures> measure_dataset(const data::InterXDataset& ds) {
  std::vector<SequenceFigures> all;
  for (const std::string& split : ds.options.splits) {
    for (const auto& s : ds.splits.at(split).sequences) all.push_back({&s, split, {}, {}});
  }
  const double fps = static_cast<double>(ds.options.target_fps);
  interact2ar::parallel_for(size_t{0}, all.size(), [&](size_t i) {
    ScopedTorchThreads single(1);
    const data::MotionSequence& s = *all[i].sequence;
    at::Tensor x = s.motion.clone();
    x.select(-1, 1).add_(s.world_offset[1]);  // undo the reader's floor normalisation
    all[i].report = synth::measure_plausibility(x, fps);
    const double min_distance = s.action >= 0 && s.action < synth::kSynthActions ? synth::synth_min_pelvis_distance(s.action) : 0.0;
    all[i].violations = all[i].report.violations(synth::PlausibilityLimits{}, min_distance);
  });
  return all;
}

int stats_command(const Args& args) {
  std::string root, json_out;
  std::vector<std::string> sets;
  bool no_cache = false;
  po::options_description options("data stats options");
  options.add_options()
      ("set", po::value<std::vector<std::string>>(&sets)->composing(), "dataset option key=value (repeatable)")
      ("json", po::value<std::string>(&json_out), "also write every figure, per sequence, to this JSON file")
      ("no-cache", po::bool_switch(&no_cache), "read the files even when a processed cache exists");
  po::variables_map vm;
  if (!parse_command("data stats", "data stats <root> [--json FILE] [--set key=value]...", args, options, {{"root", &root}}, vm)) return 0;
  const data::InterXDataset ds = load_for("stats", root, sets, no_cache);
  print_inspection(ds);
  const double fps = static_cast<double>(ds.options.target_fps);
  // Length distribution in 1 s bins.
  std::map<int64_t, int64_t> bins;
  int64_t texts = 0, sequences = 0;
  for (const auto& [name, split] : ds.splits) {
    for (const auto& s : split.sequences) {
      ++bins[static_cast<int64_t>(static_cast<double>(s.motion.size(0)) / fps)];
      texts += static_cast<int64_t>(s.texts.size());
      ++sequences;
    }
  }
  std::cout << "\nlength distribution (all splits)\n";
  const int64_t most = std::max_element(bins.begin(), bins.end(), [](auto& a, auto& b) { return a.second < b.second; })->second;
  for (const auto& [second, n] : bins) {
    std::cout << "  " << std::setw(2) << second << "-" << std::setw(2) << std::left << second + 1 << std::right << " s " << std::setw(6) << n << "  "
              << std::string(static_cast<size_t>(40 * n / std::max<int64_t>(most, 1)), '#') << "\n";
  }
  std::cout << "descriptions per sequence: " << fixed(static_cast<double>(texts) / static_cast<double>(std::max<int64_t>(sequences, 1)), 2) << "\n";

  const std::vector<SequenceFigures> figures = measure_dataset(ds);
  std::cout << "\nplausibility per action (floor y = 0; contact: ankle within 1 cm of its standing height)\n";
  std::cout << std::left << std::setw(5) << "A" << std::setw(22) << "action" << std::right << std::setw(6) << "n" << std::setw(10) << "foot_min"
            << std::setw(10) << "slide" << std::setw(10) << "slide_max" << std::setw(10) << "pelvis" << std::setw(10) << "speed"
            << std::setw(10) << "limit" << std::setw(8) << "failed" << "\n";
  nlohmann::json per_sequence = nlohmann::json::array();
  int64_t failed_total = 0;
  for (int64_t a = 0; a < static_cast<int64_t>(ds.actions.size()); ++a) {
    int64_t n = 0, failed = 0;
    double foot = 1e9, slide = 0, slide_max = 0, pelvis = 1e9, speed = 0, limit = 0;
    for (const auto& f : figures) {
      if (f.sequence->action != a) continue;
      ++n;
      failed += f.violations.empty() ? 0 : 1;
      foot = std::min(foot, f.report.min_foot_height);
      slide += f.report.contact_speed_mean;
      slide_max = std::max(slide_max, f.report.contact_speed_max);
      pelvis = std::min(pelvis, f.report.min_pelvis_distance);
      speed = std::max(speed, f.report.max_joint_speed);
      limit = std::max(limit, f.report.joint_limit_excess);
    }
    failed_total += failed;
    if (n == 0) continue;
    std::cout << std::left << std::setw(5) << a << std::setw(22) << ds.actions[static_cast<size_t>(a)].substr(0, 21) << std::right << std::setw(6)
              << n << std::setw(10) << fixed(foot, 3) << std::setw(10) << fixed(slide / static_cast<double>(n), 3) << std::setw(10)
              << fixed(slide_max, 3) << std::setw(10) << fixed(pelvis, 2) << std::setw(10) << fixed(speed, 2) << std::setw(10)
              << fixed(limit, 3) << std::setw(8) << failed << "\n";
  }
  std::cout << "columns: lowest foot joint (m), mean and worst foot slide on contact frames (m/s), closest pelvises (m), "
               "fastest joint (m/s), worst joint-limit excess (rad), sequences failing the generator's limits\n";
  std::cout << "sequences failing the plausibility limits: " << failed_total << " of " << figures.size() << "\n";
  for (const auto& f : figures) {
    if (!f.violations.empty()) std::cout << "  " << f.sequence->id << ": " << f.violations.front() << "\n";
  }
  if (!json_out.empty()) {
    for (const auto& f : figures) {
      nlohmann::json j = f.report.to_json();
      j["id"] = f.sequence->id;
      j["split"] = f.split;
      j["violations"] = f.violations;
      per_sequence.push_back(j);
    }
    write_json_atomic(json_out, {{"root", root}, {"sequences", per_sequence}});
    std::cout << "wrote " << json_out << "\n";
  }
  return 0;
}

int sheet_command(const Args& args) {
  std::string root, out, split = "all";
  std::vector<std::string> sets;
  render::StripSheetOptions o;
  po::options_description options("data sheet options");
  options.add_options()
      ("out", po::value<std::string>(&out)->required(), "output .png")
      ("split", po::value<std::string>(&split)->default_value("all"), "all, train, val or test")
      ("frames", po::value<int>(&o.frames)->default_value(4), "frames per strip")
      ("columns", po::value<int>(&o.columns)->default_value(4), "strips per row")
      ("title", po::value<std::string>(&o.title), "title line (default: the dataset folder)")
      ("set", po::value<std::vector<std::string>>(&sets)->composing(), "dataset option key=value (repeatable)");
  po::variables_map vm;
  if (!parse_command("data sheet", "data sheet <root> --out sheet.png [--split S] [--frames N] [--columns N]", args, options,
                     {{"root", &root}}, vm)) {
    return 0;
  }
  if (split != "all" && split != "train" && split != "val" && split != "test") {
    throw UsageError("data sheet: --split must be all, train, val or test, got '" + split + "'");
  }
  if (o.frames < 1 || o.frames > 12) throw UsageError("data sheet: --frames must be 1..12, got " + std::to_string(o.frames));
  if (o.columns < 1 || o.columns > 10) throw UsageError("data sheet: --columns must be 1..10, got " + std::to_string(o.columns));
  const data::InterXDataset ds = load_for("sheet", root, sets, false);
  // The first sequence (by id) of each action.
  std::map<int64_t, const data::MotionSequence*> first;
  for (const auto& [name, s] : ds.splits) {
    if (split != "all" && name != split) continue;
    for (const auto& seq : s.sequences) {
      auto& slot = first[seq.action];
      if (slot == nullptr || seq.id < slot->id) slot = &seq;
    }
  }
  std::vector<render::SheetStrip> strips;
  for (const auto& [action, seq] : first) {
    strips.push_back({seq->motion, "A" + std::string(action < 10 ? "00" : "0") + std::to_string(action) + " " +
                                       ds.actions[static_cast<size_t>(action)] + "  (" + seq->id + ")"});
  }
  if (o.title.empty()) o.title = "one sequence per action: " + root;
  render::render_strip_sheet(strips, out, o);
  std::cout << "wrote " << out << " (" << strips.size() << " actions)\n";
  return 0;
}

int inspect_command(const Args& args) {
  std::string root;
  std::vector<std::string> sets;
  bool no_cache = false;
  po::options_description options("data inspect options");
  options.add_options()
      ("set", po::value<std::vector<std::string>>(&sets)->composing(),
       "dataset option key=value (repeatable): min_frames, max_frames, on_problem, cache_dir, splits, ...")
      ("no-cache", po::bool_switch(&no_cache), "read the files even when a processed cache exists");
  po::variables_map vm;
  if (!parse_command("data inspect", "data inspect <root> [--set key=value]... [--no-cache]", args, options, {{"root", &root}}, vm)) return 0;
  print_inspection(load_for("inspect", root, sets, no_cache));
  return 0;
}

}  // namespace

int data_command(const GlobalOptions&, const Args& args) {
  const std::vector<std::string> actions = {"inspect", "synth", "stats", "sheet"};
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << "usage: interact2ar data <action> ...\n\n"
                 "  inspect <root>       what a dataset folder holds, and what is wrong with it\n"
                 "  synth --out DIR      write the synthetic Inter-X (--preset quickstart|interx|custom)\n"
                 "  stats <root>         counts, lengths and plausibility figures per action\n"
                 "  sheet <root> --out F one frame strip per action in one picture\n\n"
                 "interact2ar data <action> --help for its options\n";
    if (args.empty()) throw UsageError("data: which action? (inspect, synth, stats, sheet)");
    return 0;
  }
  const std::string action = args[0];
  const Args rest(args.begin() + 1, args.end());
  if (action == "inspect") return inspect_command(rest);
  if (action == "synth") return synth_command(rest);
  if (action == "stats") return stats_command(rest);
  if (action == "sheet") return sheet_command(rest);
  throw UsageError("data: unknown action '" + action + "'" + did_you_mean(action, actions) + " (inspect, synth, stats, sheet)");
}

}  // namespace interact2ar::cli
