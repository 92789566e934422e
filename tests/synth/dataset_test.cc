// The synthetic Inter-X on disk: the reader loads it without a problem, splits are by group,
// every action is present, it is deterministic, it never writes over other data, and the
// presets hold what the README says (every quickstart sequence, a sample of interx).
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <atomic>
#include <set>

#include "framework/test_util.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/files.h"
#include "interact2ar/parallel.h"
#include "interact2ar/synth/actions.h"
#include "interact2ar/synth/dataset.h"

namespace interact2ar::synth {
namespace {

using interact2ar::testing::TempDir;

data::InterXDataset load(const std::filesystem::path& root, const std::filesystem::path& cache) {
  data::InterXOptions o;
  o.root = root.string();
  o.cache_dir = cache.string();
  o.use_cache = false;
  return data::load_interx(o);
}

TEST(SynthDataset, ReaderLoadsEverySequenceWithSplitsByGroup) {
  TempDir dir;
  SynthDatasetOptions o;
  o.out = dir.path() / "synth";
  o.preset = "custom";
  o.sequences = 120;
  o.seed = 3;
  const SynthDatasetReport r = write_synthetic_interx(o);
  EXPECT_EQ(r.sequences, 120);
  EXPECT_EQ(r.groups, 20);
  EXPECT_EQ(r.split_sequences.at("train") + r.split_sequences.at("val") + r.split_sequences.at("test"), 120);
  EXPECT_TRUE(r.worst.violations(o.limits, 0.0).empty());

  const data::InterXDataset ds = load(o.out, dir.path() / "cache");
  std::map<std::string, std::set<std::string>> groups;
  std::map<int64_t, int64_t> per_action;
  int64_t loaded = 0;
  for (const auto& [name, split] : ds.splits) {
    EXPECT_EQ(split.problems.total(), 0) << name;
    EXPECT_EQ(split.excluded_short, 0) << name;
    for (const auto& s : split.sequences) {
      ++loaded;
      groups[name].insert(s.id.substr(0, 4));
      ++per_action[s.action];
      EXPECT_EQ(s.texts.size(), 3u);
      EXPECT_EQ(s.source_frames, (s.motion.size(0) - 1) * 4 + 1) << "120 fps on disk, 30 fps keys";
    }
  }
  EXPECT_EQ(loaded, 120);
  EXPECT_EQ(per_action.size(), 40u);
  for (const auto& [a, n] : per_action) EXPECT_EQ(n, 3) << "action " << a;
  EXPECT_EQ(groups["val"].size(), 1u);   // 5% of 20 groups
  EXPECT_EQ(groups["test"].size(), 3u);  // 15%
  for (const std::string& g : groups["train"]) {
    EXPECT_FALSE(groups["val"].count(g) || groups["test"].count(g)) << g << " is in two splits";
  }
  const nlohmann::json meta = read_json_file(o.out / "synth.json");
  EXPECT_EQ(meta.at("options").at("seed"), 3);
  EXPECT_EQ(meta.at("report").at("sequences"), 120);
}

TEST(SynthDataset, SameSeedWritesTheSameMotions) {
  TempDir dir;
  SynthDatasetOptions o;
  o.preset = "custom";
  o.sequences = 41;
  o.seed = 9;
  o.out = dir.path() / "a";
  write_synthetic_interx(o);
  o.out = dir.path() / "b";
  o.compress = false;
  write_synthetic_interx(o);
  const data::InterXDataset a = load(dir.path() / "a", dir.path() / "ca"), b = load(dir.path() / "b", dir.path() / "cb");
  for (const auto& [name, split] : a.splits) {
    ASSERT_EQ(split.sequences.size(), b.splits.at(name).sequences.size());
    for (size_t i = 0; i < split.sequences.size(); ++i) {
      EXPECT_EQ(split.sequences[i].id, b.splits.at(name).sequences[i].id);
      EXPECT_TRUE(at::equal(split.sequences[i].motion, b.splits.at(name).sequences[i].motion)) << split.sequences[i].id;
      EXPECT_EQ(split.sequences[i].texts, b.splits.at(name).sequences[i].texts);
    }
  }
}

TEST(SynthDataset, NeverWritesIntoAFolderWithOtherData) {
  TempDir dir;
  dir.write("mine/notes.txt", "precious");
  SynthDatasetOptions o;
  o.out = dir.path() / "mine";
  o.preset = "custom";
  o.sequences = 2;
  EXPECT_THROW(write_synthetic_interx(o), IoError);
  EXPECT_EQ(read_text_file(dir.path() / "mine/notes.txt"), "precious");
  o.out = dir.path() / "synth";
  write_synthetic_interx(o);
  EXPECT_NO_THROW(write_synthetic_interx(o));  // an earlier synthetic dataset may be rewritten
  o.sequences = 0;
  EXPECT_THROW(write_synthetic_interx(o), ConfigError);  // custom needs a count
  o.preset = "bogus";
  EXPECT_THROW(write_synthetic_interx(o), ConfigError);
}

TEST(SynthDataset, GroupsAreBalancedShuffledAndSplitAbout80_5_15) {
  EXPECT_EQ(SynthDatasetOptions::preset_sequences("quickstart"), 1500);
  EXPECT_EQ(SynthDatasetOptions::preset_sequences("interx"), 11388);
  EXPECT_EQ(synth_group_count(11388), 60);
  const auto split = synth_group_splits(60, 1);
  std::map<std::string, int> n;
  for (const auto& [g, s] : split) ++n[s];
  EXPECT_EQ(n["val"], 3);
  EXPECT_EQ(n["test"], 9);
  EXPECT_EQ(n["train"], 48);
  const std::vector<int64_t> groups = synth_sequence_groups(11388, 60, 1);
  std::map<int64_t, int64_t> size;
  std::map<int64_t, std::set<int64_t>> actions;
  for (size_t i = 0; i < groups.size(); ++i) {
    ++size[groups[i]];
    actions[groups[i]].insert(static_cast<int64_t>(i) % kSynthActions);
  }
  for (const auto& [g, s] : size) EXPECT_TRUE(s == 189 || s == 190) << g;
  for (const auto& [g, a] : actions) EXPECT_GE(a.size(), 38u) << "group " << g << " performs nearly every action";
  EXPECT_EQ(synth_sequence_id(12, 3, 7), "G012T003A007R000");
  EXPECT_EQ(data::parse_action(synth_sequence_id(12, 3, 7)), 7);
}

// The generator's own loop without the files: every sequence of a preset must pass the
// plausibility checks within the attempts the writer allows, and redraws must stay rare.
void check_preset(int64_t sequences, int64_t stride, uint64_t seed) {
  const Rig rig;
  const std::vector<std::string> ids = synth_sequence_ids(sequences, seed);
  std::atomic<int64_t> checked{0}, redraws{0}, failed{0};
  const SynthDatasetOptions defaults;
  interact2ar::parallel_for(int64_t{0}, sequences / stride, [&](int64_t k) {
    const int64_t i = k * stride;
    const std::string& id = ids[static_cast<size_t>(i)];
    bool ok = false;
    for (int64_t attempt = 0; attempt < defaults.max_attempts && !ok; ++attempt) {
      const SynthSequence s = choreograph(rig, i % kSynthActions, synth_sequence_seed(seed, id, attempt));
      ok = measure_plausibility(rig, {s.people[0], s.people[1]}, 30).violations(defaults.limits, s.min_pelvis_distance).empty();
      if (!ok) ++redraws;
    }
    ++checked;
    if (!ok) ++failed;
  });
  EXPECT_EQ(failed.load(), 0);
  EXPECT_LT(redraws.load(), checked.load() / 10) << redraws.load() << " redraws for " << checked.load() << " sequences";
}

TEST(SynthDataset, EveryQuickstartSequencePassesThePlausibilityChecks) { check_preset(1500, 1, 0); }
TEST(SynthDataset, ASampleOfTheInterXPresetPassesThePlausibilityChecks) { check_preset(11388, 23, 0); }

}  // namespace
}  // namespace interact2ar::synth
