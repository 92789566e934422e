#include <gtest/gtest.h>

#include "interact2ar/errors.h"
#include "interact2ar/experiment.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_registry.h"
#include "test_util.h"

namespace interact2ar {
namespace {

using nlohmann::json;
using testing::TempDir;

TEST(MergeJson, ObjectsMergeKeyByKeyOthersReplaceNullDeletes) {
  const json base = {{"a", {{"x", 1}, {"y", 2}}}, {"b", {1, 2}}, {"c", 3}};
  const json overlay = {{"a", {{"y", 20}, {"z", 30}}}, {"b", {9}}, {"c", nullptr}};
  EXPECT_EQ(merge_json(base, overlay), (json{{"a", {{"x", 1}, {"y", 20}, {"z", 30}}}, {"b", {9}}}));
}

TEST(SetDotted, CreatesObjectsAndRejectsPathsThroughScalars) {
  json j = {{"a", 1}, {"list", {json::object(), json::object()}}};
  set_dotted(j, "x.y.z", 5);
  EXPECT_EQ(j["x"]["y"]["z"], 5);
  set_dotted(j, "list.1.k", "v");
  EXPECT_EQ(j["list"][1]["k"], "v");
  EXPECT_THROW(set_dotted(j, "a.b", 1), ConfigError);
  EXPECT_THROW(set_dotted(j, "list.7.k", 1), ConfigError);
  EXPECT_THROW(set_dotted(j, "list.99999999999999999999.k", 1), ConfigError);  // not std::out_of_range
}

TEST(Override, ParsesJsonOrFallsBackToString) {
  EXPECT_EQ(Override::parse("a.b=30").value, 30);
  EXPECT_EQ(Override::parse("a.b={\"type\":\"memory.none\"}").value, (json{{"type", "memory.none"}}));
  EXPECT_EQ(Override::parse("a.type=memory.none").value, "memory.none");
  EXPECT_EQ(Override::parse("a=x=y").value, "x=y");
  EXPECT_THROW(Override::parse("novalue"), UsageError);
  EXPECT_THROW(Override::parse("=3"), UsageError);
  // Found by the experiment fuzz target: bytes that are not UTF-8 made every later dump() throw.
  EXPECT_THROW(Override::parse("name=\xff\xfe"), UsageError);
  EXPECT_THROW(Override::parse("na\xc3me=x"), UsageError);
  // A number beyond a double stays text (found by the fuzz target: it escaped as out_of_range);
  // the option's own type check then names it.
  EXPECT_EQ(Override::parse("training.lr=6e8036").value, "6e8036");
}

TEST(ApplyOverrides, SetsPathsInOrderAndReportsBadPathsAsUsageErrors) {
  json j = {{"a", 1}};
  apply_overrides(j, std::vector<std::string>{"b.c=2", "b.c=3", "d=text"});
  EXPECT_EQ(j, (json{{"a", 1}, {"b", {{"c", 3}}}, {"d", "text"}}));
  try {
    apply_overrides(j, std::vector<std::string>{"a.x=1"});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--set a.x: path 'a.x' runs through 1"), std::string::npos) << e.what();
  }
}

TEST(ComposeExperiment, ExtendsChainsRelativeToTheIncludingFileThenOverrides) {
  TempDir dir;
  dir.write("bases/root.json", R"({"seed": 1, "generation": {"window_frames": 30, "memory": {"type": "memory.mixed"}}})");
  dir.write("bases/mid.json", R"({"extends": "root.json", "generation": {"window_frames": 20}})");
  const auto top = dir.write("top.json", R"({"extends": ["bases/mid.json"], "name": "t", "seed": 7})");
  const json composed = compose_experiment(top, {Override::parse("generation.memory.stride=3")});
  EXPECT_EQ(composed, (json{{"name", "t"}, {"seed", 7},
                            {"generation", {{"window_frames", 20}, {"memory", {{"type", "memory.mixed"}, {"stride", 3}}}}}}));
}

TEST(ComposeExperiment, CyclesMissingBasesAndBadJsonAreErrorsNamingTheFile) {
  TempDir dir;
  dir.write("a.json", R"({"extends": "b.json"})");
  const auto b = dir.write("b.json", R"({"extends": "a.json"})");
  try {
    compose_experiment(b);
    FAIL() << "cycle not detected";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("\"extends\" cycle"), std::string::npos) << e.what();
  }
  const auto missing = dir.write("m.json", R"({"extends": "nope.json"})");
  try {
    compose_experiment(missing);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), missing.string());
    EXPECT_EQ(e.pointer(), "/extends");
  }
  const auto bad = dir.write("bad.json", "{\n  \"seed\": 1,\n  oops\n}");
  try {
    compose_experiment(bad);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), bad.string());
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(compose_experiment(dir.path() / "absent.json"), IoError);
}

TEST(ExpandSweep, CartesianProductInKeyOrderLastKeyFastest) {
  const json composed = {{"seed", 1}, {"a", {{"x", 0}}},
                         {"sweep", {{"a.x", {1, 2}}, {"seed", {10, 20, 30}}}}};
  const std::vector<ExperimentRun> runs = expand_sweep(composed, "e");
  ASSERT_EQ(runs.size(), 6u);
  EXPECT_EQ(runs[0].name, "run-000");
  EXPECT_EQ(runs[0].config, (json{{"seed", 10}, {"a", {{"x", 1}}}}));
  EXPECT_EQ(runs[1].config["seed"], 20);
  EXPECT_EQ(runs[3].config, (json{{"seed", 10}, {"a", {{"x", 2}}}}));
  EXPECT_EQ(runs[5].sweep_values, (json{{"a.x", 2}, {"seed", 30}}));
  for (const auto& r : runs) EXPECT_FALSE(r.config.contains("sweep"));
}

TEST(ExpandSweep, WithoutSweepOneRunNamedAfterTheExperiment) {
  const auto runs = expand_sweep(json{{"seed", 1}}, "exp");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].name, "exp");
  EXPECT_THROW(expand_sweep(json{{"sweep", {{"a", json::array()}}}}, "e"), ConfigError);
  EXPECT_THROW(expand_sweep(json{{"sweep", {{"a", 3}}}}, "e"), ConfigError);
  EXPECT_THROW(expand_sweep(json{{"sweep", 3}}, "e"), ConfigError);
}

// A memory strategy built into the test, so the runner can be tested without plugin libraries.
class LastFrames : public MemoryStrategy {
 public:
  struct Options {
    int64_t frames = 2;
    static Options read(OptionReader& r) {
      return {r.get<int64_t>("frames", 2, "frames", Bounds::at_least(1))};
    }
  };
  explicit LastFrames(const Options& o) : o_(o) {}
  std::vector<int64_t> offsets() const override {
    std::vector<int64_t> v;
    for (int64_t i = -o_.frames; i < 0; ++i) v.push_back(i);
    return v;
  }

 private:
  Options o_;
};

class RunExperimentTest : public ::testing::Test {
 protected:
  void SetUp() override { registry.add(make_plugin<LastFrames>("memory.last", "test")); }
  std::filesystem::path experiment(const std::string& sweep) {
    return dir.write("exp.json", R"({"name": "e", "seed": 3, "job": "memory_report",
      "output_dir": ")" + (dir.path() / "out").string() + R"(",
      "generation": {"window_frames": 10, "memory": {"type": "memory.last"}},
      "memory_report": {"total_frames": 40})" + sweep + "}");
  }
  TempDir dir;
  PluginRegistry registry;
};

TEST_F(RunExperimentTest, WritesResolvedConfigNextToEveryRunAndSummaryTables) {
  const auto file = experiment(R"(, "sweep": {"generation.memory.frames": [1, 3]})");
  const ExperimentResult result = run_experiment(file, registry, {});
  ASSERT_EQ(result.summaries.size(), 2u);
  const json resolved = read_json_file(dir.path() / "out/run-001/config.resolved.json");
  // Defaults filled in and the plugin's resolved options included.
  EXPECT_EQ(resolved["generation"]["memory"], (json{{"type", "memory.last"}, {"frames", 3}}));
  EXPECT_EQ(resolved["description"], "");
  EXPECT_EQ(resolved["sweep_values"], (json{{"generation.memory.frames", 3}}));
  EXPECT_EQ(result.summaries[1]["M"], 3);
  const json report = read_json_file(dir.path() / "out/run-001/memory_report.json");
  EXPECT_EQ(report["windows"][2]["memory_frames"], (json{17, 18, 19}));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "out/summary.md"));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "out/memory_comparison.png"));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "out/experiment.json"));
}

TEST_F(RunExperimentTest, EveryRunIsValidatedBeforeTheFirstStarts) {
  const auto file = experiment(R"(, "sweep": {"generation.memory.frames": [1, 2, 0]})");
  try {
    run_experiment(file, registry, {});
    FAIL() << "invalid last sweep point accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.pointer(), "/generation/memory/frames");
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out")) << "a run started before validation ended";
}

TEST_F(RunExperimentTest, UnknownTopLevelKeysAndMissingSeedAreErrors) {
  dir.write("a.json", R"({"seed": 1, "job": "memory_report", "generation": {"memory": "memory.last"}, "generaton": {}})");
  try {
    run_experiment(dir.path() / "a.json", registry, {});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/generaton");
    EXPECT_NE(std::string(e.what()).find("did you mean 'generation'"), std::string::npos) << e.what();
  }
  dir.write("b.json", R"({"job": "memory_report", "generation": {"memory": "memory.last"}})");
  try {
    run_experiment(dir.path() / "b.json", registry, {});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/seed");
  }
}

TEST_F(RunExperimentTest, DryRunResolvesButWritesNothing) {
  ExperimentRunOptions options;
  options.dry_run = true;
  options.overrides.push_back(Override::parse("generation.memory.frames=4"));
  const ExperimentResult result = run_experiment(experiment(""), registry, options);
  ASSERT_EQ(result.runs.size(), 1u);
  EXPECT_EQ(result.runs[0].config["generation"]["memory"]["frames"], 4);
  EXPECT_EQ(result.runs[0].config["memory_report"]["total_frames"], 40);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out"));
}

}  // namespace
}  // namespace interact2ar
