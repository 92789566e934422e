#include "interact2ar/data_reference.h"

#include <ATen/ATen.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/logging.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/options.h"
#include "interact2ar/text/tokenizer.h"

namespace interact2ar {

nlohmann::json DataReference::to_json() const {
  return {{"action", action}, {"sequences", sequences}, {"frames", frames}, {"statistics", statistics.to_json()}};
}

namespace {

// The words of a text, hyphenated ones also in their parts ("high-five" meets "high five").
std::set<std::string> telling_words(const std::string& text) {
  std::set<std::string> words = text::word_set(text);
  for (const std::string& w : std::set<std::string>(words)) {
    if (w.find('-') == std::string::npos) continue;
    std::istringstream parts(w);
    for (std::string part; std::getline(parts, part, '-');)
      if (!part.empty()) words.insert(part);
  }
  return words;
}

}  // namespace

int64_t nearest_action(const data::DatasetSplit& split, const std::string& prompt) {
  // Each action's words over all its descriptions; a word counts by how few actions use it
  // (inverse document frequency), so "pushes" decides and "two people ... the other" does not.
  std::map<int64_t, std::set<std::string>> vocabulary;
  for (const data::MotionSequence& s : split.sequences)
    for (const std::string& d : s.texts) {
      const std::set<std::string> words = telling_words(d);
      vocabulary[s.action].insert(words.begin(), words.end());
    }
  std::map<std::string, int64_t> actions_using;
  for (const auto& [action, words] : vocabulary)
    for (const std::string& w : words) ++actions_using[w];
  const double actions = static_cast<double>(vocabulary.size());
  int64_t best = -1;
  double best_score = 0;
  const std::set<std::string> query = telling_words(prompt);
  for (const auto& [action, words] : vocabulary) {
    double score = 0;
    for (const std::string& w : query)
      if (words.count(w)) score += std::log(actions / static_cast<double>(actions_using[w]));
    if (score > best_score + 1e-12) best = action, best_score = score;
  }
  return best;
}

std::optional<DataReference> data_reference(const data::DatasetSplit& split, const std::string& prompt, int64_t frames, double fps, uint64_t seed) {
  const int64_t action = nearest_action(split, prompt);
  if (action < 0) return std::nullopt;
  DataReference r;
  r.action = action < static_cast<int64_t>(data::interx_actions().size()) ? data::interx_actions()[static_cast<size_t>(action)] : std::to_string(action);
  r.frames = frames;
  at::Generator gen = at::detail::createCPUGenerator(seed);
  motion::StatisticsMean mean;
  for (const data::MotionSequence& s : split.sequences) {
    if (s.action != action) continue;
    const at::Tensor crop = data::random_crop(s, frames, gen);
    if (crop.size(0) < 4) continue;
    mean.add(motion::motion_statistics(motion::forward_kinematics(crop.to(at::kDouble)).positions, fps));
  }
  r.sequences = mean.count();
  if (r.sequences == 0) return std::nullopt;
  r.statistics = mean.mean();
  return r;
}

std::optional<data::DatasetSplit> dataset_split_of(const nlohmann::json& checkpoint_config, const std::string& split) {
  if (!checkpoint_config.contains("data") || !checkpoint_config["data"].is_object()) return std::nullopt;
  nlohmann::json section = checkpoint_config["data"];
  const std::string root = section.value("root", std::string());
  std::error_code ec;
  if (root.empty() || !std::filesystem::is_directory(root, ec)) {
    log_info("no data reference: the checkpoint's data folder \"", root, "\" is not here");
    return std::nullopt;
  }
  section["splits"] = {split};
  OptionReader reader(section, "/data", "data");
  const data::InterXOptions options = data::InterXOptions::read(reader);
  data::InterXDataset ds = data::load_interx(options);
  auto it = ds.splits.find(split);
  if (it == ds.splits.end()) return std::nullopt;
  return std::move(it->second);
}

}  // namespace interact2ar
