// The `interact2ar` executable as a user meets it: exit codes, one-line errors, outputs.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "../framework/test_util.h"
#include "commands.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/files.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/render/viewer.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/text/glove.h"
#include <ATen/ATen.h>
#include <torch/nn/module.h>

namespace interact2ar {
namespace {

using nlohmann::json;
using testing::TempDir;

struct CliResult {
  int code = -1;
  std::string out, err;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The command line in its own process, as a shell runs it: for what needs a process of its own
// (an environment variable read at start-up, stdin, Ctrl-C, the benchmark library's globals).
CliResult run_cli_process(const std::vector<std::string>& args, const std::string& env, const std::string& stdin_file) {
  TempDir scratch;
  const std::string out = (scratch.path() / "out").string(), err = (scratch.path() / "err").string();
  std::string cmd = "cd " + quote(SOURCE_DIR) + " && env -u INTERACT2AR_PLUGIN_PATH " + env + " " +
                    quote(INTERACT2AR_EXE);
  for (const std::string& a : args) cmd += " " + quote(a);
  cmd += " >" + quote(out) + " 2>" + quote(err) + " <" + quote(stdin_file);
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_text_file(out);
  r.err = read_text_file(err);
  return r;
}

// The same command line in this process (cli::run, what main() calls), with stdout and stderr
// captured: starting a process that loads libtorch costs more than most commands' work.
CliResult run_cli_in_process(const std::vector<std::string>& args) {
  TempDir scratch;
  const std::string out = (scratch.path() / "out").string(), err = (scratch.path() / "err").string();
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  const int saved_out = ::dup(1), saved_err = ::dup(2);
  const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ::dup2(out_fd, 1);
  ::dup2(err_fd, 2);
  ::close(out_fd);
  ::close(err_fd);
  std::vector<std::string> words = {"interact2ar"};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(SOURCE_DIR);
  ::unsetenv("INTERACT2AR_PLUGIN_PATH");
  CliResult r;
  r.code = cli::run(static_cast<int>(words.size()), argv.data());
  std::filesystem::current_path(cwd);
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  ::dup2(saved_out, 1);
  ::dup2(saved_err, 2);
  ::close(saved_out);
  ::close(saved_err);
  r.out = read_text_file(out);
  r.err = read_text_file(err);
  return r;
}

// In-process unless the call needs a process: an environment, stdin, or a command with process
// state of its own (`stream` polls stdin, `bench` runs Google Benchmark's global registry,
// `launch` starts copies of the executable).
CliResult run_cli(const std::vector<std::string>& args, const std::string& env = "", const std::string& stdin_file = "/dev/null") {
  const bool own_process = !env.empty() || stdin_file != "/dev/null" ||
                           std::any_of(args.begin(), args.end(), [](const std::string& a) { return a == "stream" || a == "bench" || a == "launch"; });
  return own_process ? run_cli_process(args, env, stdin_file) : run_cli_in_process(args);
}

// A user error: the given exit code and exactly one line on stderr, starting "interact2ar: ".
void expect_one_line_error(const CliResult& r, int code, const std::string& needle) {
  EXPECT_EQ(r.code, code) << r.err;
  EXPECT_EQ(r.err.rfind("interact2ar: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

// The data block of a viewer page (render/viewer.h); null when the page is not there.
json viewer_data(const std::string& page_file) {
  if (!std::filesystem::exists(page_file)) return nullptr;
  const std::string page = read_text_file(page_file);
  const std::string open = "<script type=\"application/json\" id=\"viewer-data\">";
  const size_t begin = page.find(open) + open.size();
  return json::parse(page.substr(begin, page.find("</script>", begin) - begin));
}

TEST(Cli, PluginsListsTheThreeMemoryPluginsWithTheirLibraries) {
  const CliResult r = run_cli({"plugins"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* id : {"memory.none", "memory.regular", "memory.mixed"}) {
    EXPECT_NE(r.out.find(id), std::string::npos) << r.out;
  }
  for (const char* lib : {"interact2ar_memory_none.so", "interact2ar_memory_regular.so", "interact2ar_memory_mixed.so"}) {
    EXPECT_NE(r.out.find(lib), std::string::npos) << r.out;
  }
  const CliResult j = run_cli({"plugins", "--json", "--kind", "memory"});
  ASSERT_EQ(j.code, 0) << j.err;
  EXPECT_EQ(json::parse(j.out).size(), 3u);
}

TEST(Cli, PluginsShowPrintsOptionsWithDefaults) {
  const CliResult r = run_cli({"plugins", "show", "memory.mixed", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["options"]["short_frames"]["default"], 15);
  EXPECT_EQ(doc["options"]["long_frames"]["default"], 45);
  EXPECT_EQ(doc["options"]["stride"]["default"], 5);
  const CliResult text = run_cli({"plugins", "show", "memory.regular"});
  EXPECT_NE(text.out.find("\"short_frames\": 15"), std::string::npos) << text.out;
}

TEST(Cli, UnknownThingsAreOneLineErrorsWithSuggestions) {
  expect_one_line_error(run_cli({"plugins", "show", "memory.mixd"}), 4, "did you mean 'memory.mixed'");
  expect_one_line_error(run_cli({"plugns"}), 2, "did you mean 'plugins'");
  expect_one_line_error(run_cli({"plugins", "--kind", "memry"}), 2, "did you mean 'memory'");
  expect_one_line_error(run_cli({"--log-level", "loud", "plugins"}), 2, "unknown log level 'loud'");
  expect_one_line_error(run_cli({"run", "x.json", "--bogus"}), 2, "bogus");
  // Arguments end up in JSON outputs, which must be UTF-8: refused before anything runs.
  expect_one_line_error(run_cli({"generate", "--checkpoint", "c.pt", "--prompt", "two people h\xffg", "--out", "o"}), 2,
                        "generate: argument 4 is not valid UTF-8");
}

TEST(Cli, MemoryInspectPrintsTheChosenFrames) {
  const CliResult r = run_cli({"memory", "inspect", "--strategy", "memory.mixed", "--history", "200", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json out = json::parse(r.out);
  EXPECT_EQ(out["memory_size"], 24);
  EXPECT_EQ(out["frames"].front(), 140);
  EXPECT_EQ(out["frames"][9], 185);
  EXPECT_EQ(out["frames"].back(), 199);
  const CliResult shortened = run_cli({"memory", "inspect", "--strategy", "memory.regular", "--history", "3",
                                       "--set", "short_frames=5"});
  ASSERT_EQ(shortened.code, 0) << shortened.err;
  EXPECT_NE(shortened.out.find("frames (3):    0 1 2"), std::string::npos) << shortened.out;
  EXPECT_NE(shortened.out.find("masked (2):    -2 -1"), std::string::npos) << shortened.out;
}

TEST(Cli, EveryCommandHasHelpEvenWithRequiredOptions) {
  for (const char* command : {"plugins", "memory", "run", "train", "generate", "data", "text", "export", "render", "bench"}) {
    const CliResult r = run_cli({command, "--help"});
    EXPECT_EQ(r.code, 0) << command << ": " << r.err;
    EXPECT_NE(r.out.find("usage: interact2ar"), std::string::npos) << command << ": " << r.out;
  }
}

TEST(Cli, MemoryInspectRejectsBadOptions) {
  expect_one_line_error(run_cli({"memory", "inspect", "--strategy", "memory.mixed", "--history", "9", "--set", "stride=0"}),
                        3, "/stride: must be >= 1, got 0");
  expect_one_line_error(run_cli({"memory", "inspect", "--strategy", "memory.mixed"}), 2, "history");
  expect_one_line_error(run_cli({"memory", "inspect", "--strategy", "memory.mixed", "--history", "-3"}), 2,
                        "--history must be >= 0");
}

TEST(Cli, BrokenPluginFoldersFailCleanly) {
  expect_one_line_error(run_cli({"--plugin-dir", BAD_PLUGIN_DIR, "plugins"}), 4, "plugin");
  expect_one_line_error(run_cli({"--plugin-dir", "/nonexistent/plugins", "plugins"}), 4, "is not a folder");
}

TEST(Cli, RunsTheMemoryAblationExperiment) {
  TempDir out;
  const CliResult r = run_cli({"run", "experiments/memory_ablation.json", "--output-dir", out.path().string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string summary = read_text_file(out.path() / "summary.md");
  EXPECT_EQ(std::count(summary.begin(), summary.end(), '\n'), 12) << summary;  // header, rule, 10 runs
  const json resolved = read_json_file(out.path() / "run-007/config.resolved.json");
  EXPECT_EQ(resolved["generation"]["memory"],
            (json{{"type", "memory.mixed"}, {"short_frames", 15}, {"long_frames", 45}, {"stride", 5}}));
  EXPECT_EQ(resolved["seed"], 2026);
  const json report = read_json_file(out.path() / "run-009/memory_report.json");
  EXPECT_EQ(report["memory_size"], 36);
  EXPECT_TRUE(std::filesystem::file_size(out.path() / "memory_comparison.png") > 1000);
  EXPECT_TRUE(std::filesystem::file_size(out.path() / "run-000/memory_timeline.png") > 1000);
}

TEST(Cli, RunErrorsNameTheFileAndPointer) {
  TempDir dir;
  const auto broken = dir.write("broken.json", "{\n \"seed\": 1,\n \"job\": \"memory_report\"\n \"x\": 1}");
  expect_one_line_error(run_cli({"run", broken.string()}), 3, "line 4");
  expect_one_line_error(run_cli({"run", (dir.path() / "missing.json").string()}), 6, "missing.json");
  expect_one_line_error(run_cli({"run", "experiments/memory_mixed.json", "--set", "generation.memory.stride=7"}), 3,
                        "experiments/memory_mixed.json: /generation/memory/stride: stride 7 does not divide");
  expect_one_line_error(run_cli({"run", "experiments/memory_mixed.json", "--set", "generaton.window_frames=7"}), 3,
                        "/generaton: unknown key 'generaton' (did you mean 'generation'?)");
  expect_one_line_error(run_cli({"run", "experiments/memory_mixed.json", "--set", "seed"}), 2, "--set expects path=value");
}

TEST(Cli, DryRunPrintsResolvedRunsAndWritesNothing) {
  TempDir out;
  const CliResult r = run_cli({"run", "experiments/memory_ablation.json", "--dry-run", "--output-dir",
                               (out.path() / "x").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const json runs = json::parse(r.out);
  ASSERT_EQ(runs.size(), 10u);
  EXPECT_EQ(runs[1]["config"]["generation"]["memory"]["short_frames"], 15);
  EXPECT_FALSE(std::filesystem::exists(out.path() / "x"));
}

// The job an experiment file runs, following its "extends" chain ("" when none names one).
std::string job_of(const std::filesystem::path& file) {
  const json j = read_json_file(file);
  if (j.contains("job")) return j.at("job").get<std::string>();
  return j.contains("extends") ? job_of(file.parent_path() / j.at("extends").get<std::string>()) : std::string();
}

// The experiments the README tells users to run are validated in full (every plugin option and
// nested block, strictly) by --dry-run, so a misspelt key in a shipped file fails here rather
// than ten minutes into someone's training: the top-level ones and every training of
// experiments/evaluation and experiments/reproduction (models and evaluators; not the bases
// without an output_dir). The
// evaluation tables and scenario schedules are left out: the tables need trained checkpoints to
// validate, the schedules are not experiments.
TEST(Cli, EveryShippedExperimentValidates) {
  namespace fs = std::filesystem;
  const fs::path root(SOURCE_DIR);
  std::vector<fs::path> files;  // relative to the source folder, where run_cli runs
  for (const auto& e : fs::directory_iterator(root / "experiments")) {
    if (e.path().extension() == ".json") files.push_back(fs::relative(e.path(), root));
  }
  int64_t trainings = 0;
  for (const char* folder : {"experiments/evaluation", "experiments/reproduction"}) {
    for (const auto& e : fs::directory_iterator(root / folder)) {
      if (job_of(e.path()) == "evaluate" || !read_json_file(e.path()).contains("output_dir")) continue;
      files.push_back(fs::relative(e.path(), root));
      ++trainings;
    }
  }
  // 6 evaluators, 4 Table 2 models, the memory-conditioning and Table 3 sweeps, the reproduction
  // check's evaluator and model at the time of writing.
  ASSERT_GE(trainings, 14);
  TempDir out;
  for (const fs::path& file : files) {
    const CliResult r = run_cli({"run", file.string(), "--dry-run", "--output-dir", (out.path() / "x").string()});
    EXPECT_EQ(r.code, 0) << file << ": " << r.err;
    if (r.code == 0) {
      EXPECT_FALSE(json::parse(r.out).empty()) << file;
    }
  }
  EXPECT_FALSE(fs::exists(out.path() / "x"));
}

// A user's own memory plugin, built only by the tests, works without touching the framework.
TEST(Cli, UserMemoryPluginFromPluginDirOrEnvironment) {
  const CliResult r = run_cli({"--plugin-dir", USER_PLUGIN_DIR, "memory", "inspect", "--strategy", "memory.doubling",
                               "--history", "100", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["frames"], (json{68, 84, 92, 96, 98, 99}));
  const CliResult env = run_cli({"plugins", "--kind", "memory"}, std::string("INTERACT2AR_PLUGIN_PATH=") + USER_PLUGIN_DIR);
  EXPECT_NE(env.out.find("memory.doubling"), std::string::npos) << env.out << env.err;
  TempDir out;
  const CliResult run = run_cli({"--plugin-dir", USER_PLUGIN_DIR, "run", "experiments/memory_mixed.json",
                                 "--set", "generation.memory={\"type\":\"memory.doubling\",\"count\":4}",
                                 "--output-dir", out.path().string()});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_EQ(read_json_file(out.path() / "memory_report.json")["offsets"], (json{-8, -4, -2, -1}));
  // Without the folder the id is unknown.
  expect_one_line_error(run_cli({"memory", "inspect", "--strategy", "memory.doubling", "--history", "3"}), 4,
                        "unknown plugin id 'memory.doubling'");
}

TEST(Cli, DataInspectReportsCountsLengthsAndProblems) {
  TempDir dir;
  const auto root = dir.path() / "interx";
  at::Generator gen = at::detail::createCPUGenerator(2);
  auto person = [&](int64_t T) {
    data::PersonParameters p;
    p.root_orient = at::randn({T, 3}, gen) * 0.1;
    p.pose_body = at::randn({T, 21, 3}, gen) * 0.1;
    p.pose_lhand = at::zeros({T, 15, 3});
    p.pose_rhand = at::zeros({T, 15, 3});
    p.trans = at::zeros({T, 3});
    return p;
  };
  const std::vector<std::string> ids = {"G001T000A000R000", "G001T000A001R000", "G002T000A001R001"};
  for (const std::string& id : ids) {
    data::write_person_npz(root / "motions" / id / "P1.npz", person(240), 120);
    data::write_person_npz(root / "motions" / id / "P2.npz", person(id == ids[2] ? 200 : 240), 120);
    data::write_texts(root, id, {"two people do something"});
  }
  data::write_split(root, "train", {ids[0], ids[1]});
  data::write_split(root, "val", {});
  data::write_split(root, "test", {ids[2]});
  const CliResult r = run_cli({"data", "inspect", root.string(), "--set", "cache_dir=" + (dir.path() / "cache").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("train            2       120     2.0s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Handshake"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("test: length_mismatch x1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("G002T000A001R001"), std::string::npos) << r.out;
  expect_one_line_error(run_cli({"data", "inspect", (dir.path() / "nope").string()}), 6, "dataset folder not found");
  expect_one_line_error(run_cli({"data", "inspect", root.string(), "--set", "min_frame=3"}), 3, "did you mean 'min_frames'");
}

TEST(Cli, DataSynthStatsAndSheet) {
  TempDir dir;
  const std::string root = (dir.path() / "synth").string(), cache = "cache_dir=" + (dir.path() / "cache").string();
  const CliResult w = run_cli({"data", "synth", "--out", root, "--preset", "custom", "--sequences", "40", "--seed", "5"},
                              "INTERACT2AR_PROGRESS=plain");
  ASSERT_EQ(w.code, 0) << w.err;
  EXPECT_NE(w.out.find("wrote 40 sequences (20 groups"), std::string::npos) << w.out;
  EXPECT_NE(w.err.find("synth 40/40"), std::string::npos) << "progress: " << w.err;

  const CliResult s = run_cli({"data", "stats", root, "--set", cache, "--json", (dir.path() / "stats.json").string()});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_NE(s.out.find("problems: none"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("sequences failing the plausibility limits: 0 of 40"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("descriptions per sequence: 3.00"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("Rock-paper-scissors"), std::string::npos) << s.out;
  EXPECT_EQ(read_json_file(dir.path() / "stats.json").at("sequences").size(), 40u);

  // A subset of action classes (data option "actions"): one sequence of each here.
  const CliResult sub = run_cli({"data", "stats", root, "--set", cache, "--set", R"(actions=["Handshake","Hug"])"});
  ASSERT_EQ(sub.code, 0) << sub.err;
  EXPECT_NE(sub.out.find("sequences failing the plausibility limits: 0 of 2"), std::string::npos) << sub.out;
  expect_one_line_error(run_cli({"data", "stats", root, "--set", cache, "--set", R"(actions=["Handshak"])"}), 3, "did you mean 'Handshake'");

  const std::string png = (dir.path() / "sheet.png").string();
  const CliResult p = run_cli({"data", "sheet", root, "--out", png, "--set", cache, "--columns", "5"});
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("(40 actions)"), std::string::npos) << p.out;
  EXPECT_EQ(read_text_file(png).substr(1, 3), "PNG");

  expect_one_line_error(run_cli({"data", "synth"}), 2, "--out");
  expect_one_line_error(run_cli({"data", "synth", "--out", root, "--preset", "quickstrat"}), 2, "did you mean 'quickstart'");
  expect_one_line_error(run_cli({"data", "synth", "--out", root, "--preset", "custom"}), 2, "needs --sequences");
  dir.write("mine/keep.txt", "mine");
  expect_one_line_error(run_cli({"data", "synth", "--out", (dir.path() / "mine").string(), "--sequences", "2"}), 6, "holds no synthetic dataset");
  EXPECT_EQ(read_text_file(dir.path() / "mine/keep.txt"), "mine");
  expect_one_line_error(run_cli({"data", "shet", root}), 2, "did you mean 'sheet'");
  expect_one_line_error(run_cli({"data", "sheet", root, "--out", (dir.path() / "x.jpg").string(), "--set", cache}), 2, ".png");
}

TEST(Cli, TextBuildCacheAndTokenize) {
  TempDir dir;
  // A two-dimensional package in the npm file's layout.
  const auto json = dir.write("wink.json",
                              R"({"precision":8,"dimensions":2,"size":3,"words":["two","people","an"],)"
                              R"("vectors":{"two":[0.5,1,1.1,0],"people":[2,3,3.6,1],"an":[4,5,6.4,2]},"unkVector":[0,0,-1]})");
  const std::string cache = (dir.path() / "glove.bin").string();
  const CliResult b = run_cli({"text", "build-cache", "--json", json.string(), "--out", cache});
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_NE(b.out.find("3 words"), std::string::npos) << b.out;
  const CliResult t = run_cli({"text", "tokenize", "Two people hug, a lot", "--cache", cache});
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("two\t0\npeople\t1\nhug\t3\t(unknown)\n,\t3\t(unknown)\na\t2\n"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("6 tokens, 3 unknown"), std::string::npos) << t.out;
  expect_one_line_error(run_cli({"text", "tokenize", "hi", "--cache", (dir.path() / "none.bin").string()}), 5, "scripts/setup.sh");
  expect_one_line_error(run_cli({"text", "build-cache", "--json", (dir.path() / "none.json").string(), "--out", cache}), 6, "cannot open");
  expect_one_line_error(run_cli({"text", "tokenise"}), 2, "did you mean 'tokenize'");
}

TEST(Cli, BenchSuitesRunAndRejectBadArguments) {
  const CliResult d = run_cli({"bench", "denoiser", "--preset=small", "--benchmark_filter=fp32/(matmul|forward|sample)", "--benchmark_min_time=0.01"});
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_NE(d.out.find("denoiser.multihead preset small: 1558395 parameters"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("frames/s="), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("of_peak="), std::string::npos) << d.out;
  const CliResult s = run_cli({"bench", "synth", "--benchmark_filter=choreograph", "--benchmark_min_time=0.01"});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_NE(s.out.find("seq/s="), std::string::npos) << s.out;
  const CliResult b = run_cli({"bench", "baseline", "--benchmark_filter=continue", "--benchmark_min_time=0.01"});
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_NE(b.out.find("baseline.intermask preset small: 2236294 parameters"), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("frames/s="), std::string::npos) << b.out;
  const CliResult t2m = run_cli({"bench", "baseline", "--model=t2m", "--benchmark_filter=sample", "--benchmark_min_time=0.01"});
  ASSERT_EQ(t2m.code, 0) << t2m.err;
  EXPECT_NE(t2m.out.find("baseline.t2m preset small: 4051152 parameters"), std::string::npos) << t2m.out;
  expect_one_line_error(run_cli({"bench", "baseline", "--model=intermsk"}), 2, "did you mean 'intermask'");
  expect_one_line_error(run_cli({"bench", "denoiser", "--preset=huge"}), 2, "small or paper");
  expect_one_line_error(run_cli({"bench", "denoiser", "--model=intergne"}), 2, "did you mean 'intergen'");
  expect_one_line_error(run_cli({"bench", "fkk"}), 2, "did you mean 'fk'");
  expect_one_line_error(run_cli({"bench", "data", "--sequences=many"}), 2, "--sequences must be a positive count, got 'many'");
}

// A tiny training set-up: 40 synthetic sequences, a 3-word GloVe cache, tiny models.
struct TinyTraining {
  TempDir dir;
  std::string experiment;
  TinyTraining() {
    // Made in-process (`data synth` and `text build-cache` have tests of their own).
    const std::string root = (dir.path() / "data").string();
    synth::SynthDatasetOptions data;
    data.out = root;
    data.preset = "custom";
    data.sequences = 40;
    synth::write_synthetic_interx(data);
    const auto wink = dir.write("wink.json", R"({"dimensions":2,"words":["two","people","an"],)"
                                             R"("vectors":{"two":[0.5,1,1.1,0],"people":[2,3,3.6,1],"an":[4,5,6.4,2]}})");
    const std::string cache = (dir.path() / "glove.bin").string();
    text::convert_wink_embeddings(wink, cache);
    const json e = {{"name", "tiny"}, {"seed", 4}, {"job", "train"}, {"output_dir", (dir.path() / "out").string()},
                    {"data", {{"root", root}, {"cache_dir", (dir.path() / "cache").string()}}},
                    {"model", {{"text_encoder", {{"type", "text_encoder.glove_transformer"}, {"cache", cache}, {"width", 16}, {"heads", 2},
                                                 {"ff", 16}, {"layers", 1}, {"pooled_dims", 8}}},
                               {"denoiser", {{"type", "denoiser.intergen"}, {"condition_dims", 8}, {"blocks", 1}, {"heads", 2},
                                             {"latent", 16}, {"ff", 16}}}}},
                    {"training", {{"steps", 6}, {"batch_size", 3}, {"crop_frames", 12}, {"log_every", 1}, {"checkpoint_every", 3}}}};
    experiment = dir.write("tiny.json", e.dump(2)).string();
  }
  std::string out(const std::string& name) const { return (dir.path() / name).string(); }
};

std::string last_line(const std::string& file) {
  std::istringstream in(read_text_file(file));
  std::string line, last;
  while (std::getline(in, line)) last = line;
  return last;
}

// What the command line adds to the train job (its semantics: tests/training): the exit codes and
// one-line errors of a diverged loss and a missing checkpoint; then generation from the trained
// checkpoint (EMA weights): every file, and the same seed gives the same motion.
TEST(Cli, TrainThenGenerateFromTheCheckpoint) {
  TinyTraining t;
  const CliResult full = run_cli({"train", t.experiment, "--output-dir", t.out("full")});
  ASSERT_EQ(full.code, 0) << full.err;
  ASSERT_EQ(run_cli({"train", t.experiment, "--output-dir", t.out("split"), "--set", "training.steps=3"}).code, 0);
  const std::string before = read_text_file(t.out("split") + "/checkpoint.pt");
  const CliResult diverged = run_cli({"--log-level", "warn", "train", t.experiment, "--output-dir", t.out("split"), "--resume", "--set", "training.steps=12",
                                      "--set", "training.learning_rate=1e12", "--set", "training.warmup_steps=0",
                                      "--set", "training.checkpoint_every=100"});
  expect_one_line_error(diverged, 5, "training diverged");
  EXPECT_EQ(read_text_file(t.out("split") + "/checkpoint.pt"), before);
  expect_one_line_error(run_cli({"--log-level", "warn", "train", t.experiment, "--output-dir", t.out("none"), "--resume"}), 6, "no checkpoint");

  const std::string ckpt = t.out("full") + "/checkpoint.pt";
  const CliResult shown = run_cli({"checkpoint", ckpt});
  ASSERT_EQ(shown.code, 0) << shown.err;
  EXPECT_EQ(json::parse(shown.out).at("step"), 6);
  EXPECT_EQ(json::parse(shown.out).at("prediction"), "x0");
  const CliResult g = run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people shake hands", "--frames", "16", "--num-samples",
                               "2", "--steps", "3", "--seed", "5", "--out", t.out("gen")});
  ASSERT_EQ(g.code, 0) << g.err;
  const json summary = read_json_file(t.out("gen") + "/generate.json");
  EXPECT_EQ(summary.at("samples").size(), 2u);
  EXPECT_EQ(summary.at("step"), 6);
  EXPECT_GT(summary.at("samples")[0].at("min_right_wrist_distance_m").get<double>(), 0.0);
  // Each sample's motion statistics are its exported joints' (the closest approach recomputed
  // here from joints.npy; a 6-step model barely moves, so its speed says little), beside the
  // data's for the prompt's nearest action.
  {
    const at::Tensor joints = io::read_npy(t.out("gen") + "/sample-1/joints.npy").tensor.to(at::kDouble);  // [T, P, 55, 3]
    double closest = INFINITY;
    for (int64_t f = 0; f < joints.size(0); ++f) closest = std::min(closest, at::cdist(joints[f][0], joints[f][1]).min().item<double>());
    EXPECT_NEAR(summary.at("samples")[1].at("statistics").at("closest_approach_m").get<double>(), closest, 1e-5);
    const json& ref = summary.at("data_reference");
    ASSERT_EQ(ref.size(), 1u);
    EXPECT_EQ(ref[0].at("text"), "two people shake hands");
    ASSERT_TRUE(ref[0].at("action").is_string()) << ref.dump();
    EXPECT_GE(ref[0].at("sequences").get<int64_t>(), 1);
    EXPECT_GT(ref[0].at("statistics").at("mean_speed_m_per_s").get<double>(), 0.0);
  }
  for (const char* f : {"motion.npz", "P1.npz", "P2.npz", "P1.bvh", "joints.npy", "render.mp4", "sheet.png"}) {
    EXPECT_TRUE(std::filesystem::exists(t.out("gen") + "/sample-1/" + f)) << f;
  }
  ASSERT_EQ(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people shake hands", "--frames", "16", "--num-samples", "2",
                     "--steps", "3", "--seed", "5", "--out", t.out("gen2"), "--no-render", "--no-data-reference"}).code, 0);
  EXPECT_EQ(read_text_file(t.out("gen") + "/sample-1/joints.npy"), read_text_file(t.out("gen2") + "/sample-1/joints.npy"));
  EXPECT_FALSE(read_json_file(t.out("gen2") + "/generate.json").contains("data_reference"));  // --no-data-reference
  // Stochastic DDIM (--eta): another motion from the same seed, and again the same when repeated.
  for (const char* out : {"gen_eta", "gen_eta2"}) {
    ASSERT_EQ(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people shake hands", "--frames", "16", "--num-samples", "2",
                       "--steps", "3", "--seed", "5", "--eta", "1", "--out", t.out(out), "--no-render"}).code, 0);
  }
  EXPECT_NE(read_text_file(t.out("gen_eta") + "/sample-1/joints.npy"), read_text_file(t.out("gen2") + "/sample-1/joints.npy"));
  EXPECT_EQ(read_text_file(t.out("gen_eta") + "/sample-1/joints.npy"), read_text_file(t.out("gen_eta2") + "/sample-1/joints.npy"));
  EXPECT_EQ(read_json_file(t.out("gen_eta") + "/generate.json").at("eta"), 1.0);
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "x", "--eta", "2", "--out", t.out("bad_eta")}), 2, "--eta");
  ASSERT_EQ(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people shake hands", "--frames", "16", "--steps", "3",
                     "--seed", "6", "--out", t.out("gen3"), "--no-render"}).code, 0);
  EXPECT_NE(read_text_file(t.out("gen") + "/sample-0/joints.npy"), read_text_file(t.out("gen3") + "/sample-0/joints.npy"));
  // --postprocess refines every sample before it is written, and says so in generate.json.
  const CliResult refined = run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people shake hands", "--frames", "16", "--steps", "3",
                                     "--seed", "5", "--out", t.out("gen_pp"), "--no-render", "--postprocess",
                                     R"([{"type": "postprocess.foot_contact_ceres", "max_iterations": 3}])"});
  ASSERT_EQ(refined.code, 0) << refined.err;
  const json pp = read_json_file(t.out("gen_pp") + "/generate.json");
  EXPECT_EQ(pp.at("postprocess")[0].at("max_iterations"), 3);
  EXPECT_TRUE(pp.at("samples")[0].at("postprocess")[0].contains("after"));
  EXPECT_NE(read_text_file(t.out("gen") + "/sample-0/joints.npy"), read_text_file(t.out("gen_pp") + "/sample-0/joints.npy"));
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "x", "--out", t.out("g5"), "--postprocess",
                                 R"([{"type": "postprocess.foot_contact_ceres", "max_iteration": 3}])"}),
                        3, "did you mean 'max_iterations'");
  expect_one_line_error(run_cli({"generate", "--checkpoint", t.out("nope.pt"), "--prompt", "x", "--out", t.out("g4")}), 6, "checkpoint not found");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "x", "--frames", "1", "--out", t.out("g4")}), 2, "--frames");
  expect_one_line_error(run_cli({"train", "experiments/memory_ablation.json", "--dry-run"}), 3, "job is \"train\"");
  expect_one_line_error(run_cli({"train", t.experiment, "--set", "training.batchsize=4"}), 3, "did you mean 'batch_size'");
}

// The quickstart job end to end at toy size: dataset, training, generation with a check.
TEST(Cli, QuickstartJobWritesDatasetCheckpointSamplesAndChecks) {
  TinyTraining t;
  json e = read_json_file(t.experiment);
  e["job"] = "quickstart";
  e["dataset"] = {{"out", t.out("qs_data")}, {"preset", "custom"}, {"sequences", 40}, {"seed", 1}};
  e["data"].erase("root");  // defaults to the dataset's folder
  e["training"]["steps"] = 2;
  e["generation"] = {{"prompts", {{{"text", "two people shake hands"}, {"max_right_wrist_distance_m", 5.0}},
                                  {{"text", "two people wave"}, {"max_right_wrist_distance_m", 0.001}},
                                  "two people hug"}},
                     {"frames", 12}, {"samples", 2}, {"steps", 2}, {"render", false}};
  const std::string file = t.dir.write("quickstart.json", e.dump(2)).string();
  const CliResult r = run_cli({"run", file, "--output-dir", t.out("qs")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(t.out("qs_data") + "/synth.json"));
  EXPECT_TRUE(std::filesystem::exists(t.out("qs") + "/checkpoint.pt"));
  EXPECT_TRUE(std::filesystem::exists(t.out("qs") + "/samples/two_people_shake_hands/sample-1/motion.npz"));
  EXPECT_TRUE(std::filesystem::exists(t.out("qs") + "/samples/two_people_hug/sample-0/P1.bvh"));
  if (render::viewer_available()) {
    const json page = viewer_data(t.out("qs") + "/viewer.html");
    ASSERT_FALSE(page.is_null()) << "the quickstart wrote no viewer.html";
    EXPECT_EQ(page.at("panels")[0].at("title"), "two people shake hands · sample-0");
  }
  const json q = read_json_file(t.out("qs") + "/quickstart.json");
  // A check passes when every sample's closest right-wrist distance is within its limit and its
  // pelvises stay 0.2 m apart (an untrained model puts both people on the mean pose, so the
  // values themselves say nothing).
  int passed = 0, checks = 0;
  for (const json& p : q.at("prompts")) {
    bool all = true;
    for (const json& s : p.at("samples")) {
      all = all && s.at("min_right_wrist_distance_m").get<double>() <= p.at("check_max_right_wrist_distance_m").get<double>() &&
            s.at("min_pelvis_distance_m").get<double>() >= 0.2;  // people merged into one spot touch trivially
    }
    EXPECT_EQ(p.at("check_passed").get<bool>(), all) << p.dump();
    if (p.at("check_max_right_wrist_distance_m").get<double>() > 0) passed += all ? 1 : 0, ++checks;
    // The energy check: the samples' mean joint speed over the data's for the nearest action,
    // within 30%, and their acceleration at most twice the data's (the 2-step model barely moves,
    // so it fails; what is checked is the rule).
    const json& energy = p.at("motion_energy");
    ASSERT_TRUE(energy.is_object()) << p.dump();
    double speed = 0;
    for (const json& s : p.at("samples")) speed += s.at("statistics").at("mean_speed_m_per_s").get<double>() / 2;
    EXPECT_NEAR(energy.at("sample_speed_m_per_s").get<double>(), speed, 1e-12);
    const double ratio = speed / energy.at("data_speed_m_per_s").get<double>();
    EXPECT_NEAR(energy.at("ratio").get<double>(), ratio, 1e-9);
    double acceleration = 0;
    for (const json& s : p.at("samples")) acceleration += s.at("statistics").at("mean_acceleration_m_per_s2").get<double>() / 2;
    const double acceleration_ratio = acceleration / energy.at("data_acceleration_m_per_s2").get<double>();
    EXPECT_NEAR(energy.at("acceleration_ratio").get<double>(), acceleration_ratio, 1e-9);
    EXPECT_EQ(energy.at("passed").get<bool>(), std::abs(ratio - 1) <= 0.3 && acceleration_ratio <= 2.0);
    passed += energy.at("passed").get<bool>() ? 1 : 0, ++checks;
  }
  EXPECT_EQ(q.at("checks"), checks);
  EXPECT_EQ(q.at("checks_passed"), passed);
  EXPECT_EQ(q.at("prompts")[0].at("samples").size(), 2u);
  const std::string md = read_text_file(t.out("qs") + "/quickstart.md");
  EXPECT_NE(md.find("| two people shake hands | `samples/two_people_shake_hands/` |"), std::string::npos) << md;
  EXPECT_EQ(md.find("FAIL") != std::string::npos, passed < 2) << md;
  // A second run finds the dataset up to date and does not rewrite it.
  const auto stamp = std::filesystem::last_write_time(t.out("qs_data") + "/synth.json");
  const CliResult again = run_cli({"run", file, "--output-dir", t.out("qs"), "--resume"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("is up to date"), std::string::npos) << again.err;
  EXPECT_EQ(std::filesystem::last_write_time(t.out("qs_data") + "/synth.json"), stamp);
  expect_one_line_error(run_cli({"run", file, "--set", "data.root=/elsewhere", "--dry-run"}), 3, "/data/root");
  expect_one_line_error(run_cli({"run", file, "--set", "generation.prompts=[]", "--dry-run"}), 3, "/generation/prompts");
}

// `refine` on an Inter-X sequence: the refined file, its report, the table; bad contacts rejected.
TEST(Cli, RefineWritesTheMotionAndABeforeAfterReport) {
  TempDir dir;
  const std::string root = (dir.path() / "data").string();
  ASSERT_EQ(run_cli({"data", "synth", "--out", root, "--preset", "custom", "--sequences", "40"}).code, 0);
  const std::string id = read_text_file(root + "/splits/train.txt").substr(0, 16);
  const std::string out = (dir.path() / "refined.npz").string();
  const CliResult r = run_cli({"refine", root + "/motions/" + id, "--out", out});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("foot_skating_m_per_s"), std::string::npos) << r.out;
  const json report = read_json_file((dir.path() / "refined.report.json").string());
  EXPECT_EQ(report.at("steps")[0].at("type"), "postprocess.foot_contact_ceres");
  EXPECT_TRUE(report.at("reports")[0].contains("before"));
  EXPECT_LT(report.at("reports")[0].at("mean_joint_displacement_m").get<double>(), 0.01);  // clean input: barely moved
  EXPECT_TRUE(std::filesystem::exists(out));
  const std::string bad = (dir.path() / "bad.npy").string();
  io::write_npy(bad, io::NpyArray::from_tensor(at::zeros({3, 2, 4}, at::kBool)));
  expect_one_line_error(run_cli({"refine", root + "/motions/" + id, "--out", out, "--contacts", bad}), 5, "contacts must be");
  expect_one_line_error(run_cli({"refine", root + "/motions/" + id, "--out", (dir.path() / "x.bvh").string()}), 2, "must end in .npz");
  expect_one_line_error(run_cli({"refine", root + "/motions/" + id, "--out", out, "--postprocess", "{oops"}), 2, "neither a JSON file");
}

// training.epochs' config errors (its semantics: tests/training).
TEST(Cli, TrainEpochErrorsNameTheirKey) {
  TinyTraining t;
  json e = read_json_file(t.experiment);
  e["training"].erase("steps");
  e["training"]["epochs"] = 2;
  const std::string file = t.dir.write("epochs.json", e.dump(2)).string();
  expect_one_line_error(run_cli({"train", file, "--dry-run", "--set", "training.steps=5"}), 3, "give either steps or epochs");
  expect_one_line_error(run_cli({"--log-level", "warn", "train", file, "--output-dir", t.out("big"), "--set", "training.batch_size=1000"}), 3,
                        "/training/epochs: an epoch needs at least batch_size (1000) training sequences");
}

// A training logs and records the threads and kernels it ran on (the model depends on them; its
// semantics: tests/training), and a bad thread count is a config error.
TEST(Cli, TrainLogsItsThreadsAndBlasKernels) {
  TinyTraining t;
  const CliResult r = run_cli({"--threads", "1", "train", t.experiment, "--output-dir", t.out("one"), "--set", "training.steps=1", "--set",
                               "training.threads=2"},
                              "OPENBLAS_CORETYPE=Haswell DNNL_MAX_CPU_ISA=AVX2");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("train: 2 torch thread(s), BLAS kernels: OpenBLAS Haswell"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("DNNL_MAX_CPU_ISA=AVX2"), std::string::npos) << r.err;
  EXPECT_NE(read_text_file(t.out("one") + "/summary.csv").find("DNNL_MAX_CPU_ISA=AVX2"), std::string::npos);
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.threads=-1"}), 3, "/training/threads");
}

TEST(Cli, TrainRejectsAnUnknownLearningRateSchedule) {
  TinyTraining t;
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.lr_schedule=step"}), 3, "lr_schedule");
}

// bf16 where oneDNN cannot run it (capped at AVX2, as scripts/cpu_kernels.sh caps it): a config
// error that says so, not oneDNN's from inside the first forward.
TEST(Cli, Bf16WhereOneDnnCannotRunItIsAClearError) {
  TinyTraining t;
  expect_one_line_error(run_cli({"train", t.experiment, "--set", "training.precision=bf16", "--output-dir", t.out("bf16")}, "DNNL_MAX_CPU_ISA=AVX2"), 3,
                        "DNNL_MAX_CPU_ISA=AVX2 caps oneDNN below AVX-512");
}

// The crop options' config errors (their semantics: tests/training).
TEST(Cli, ClosestApproachCropErrorsNameTheirKey) {
  TinyTraining t;
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.closest_approach_crops=2"}), 3, "closest_approach_crops");
  // A margin needs closest-approach crops, and must leave room in the crop.
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.closest_approach_margin=5"}), 3, "closest_approach_margin");
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.closest_approach_crops=1", "--set",
                                 "training.closest_approach_margin=1000"}),
                        3, "closest_approach_margin");
}

// The text pretraining's log line, and `text separation` on the pretrained encoder: the same
// figures the training logged (the pretraining's semantics: tests/training).
TEST(Cli, TextSeparationOfAPretrainedEncoder) {
  TinyTraining t;
  const CliResult r = run_cli({"train", t.experiment, "--output-dir", t.out("frozen"), "--set", "training.text_pretraining.steps=12", "--set",
                               "training.text_pretraining.batch_size=8", "--set", "training.text_pretraining.log_every=4"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("text pretraining (12 steps"), std::string::npos) << r.err;
  json separation;
  {
    std::istringstream in(read_text_file(t.out("frozen") + "/train_log.jsonl"));
    for (std::string line; std::getline(in, line);) {
      const json j = json::parse(line);
      if (j.contains("text_separation_after")) separation = j;
    }
  }
  ASSERT_FALSE(separation.is_null());
  EXPECT_EQ(separation.at("text_separation_after").at("actions"), separation.at("text_separation_before").at("actions"));
  EXPECT_GT(separation.at("text_separation_after").at("texts").get<int64_t>(), 0);
  // The separation of the trained encoder, and where prompts lie.
  const std::string report = t.out("separation.json");
  const CliResult s = run_cli({"text", "separation", t.out("frozen") + "/checkpoint.pt", "--prompt", "two people", "--prompt", "an", "--json", report});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_NE(s.out.find("nearest their own action's mean"), std::string::npos) << s.out;
  const json j = read_json_file(report);
  EXPECT_EQ(j.at("step"), 6);
  EXPECT_EQ(j.at("texts"), separation.at("text_separation_after").at("texts"));
  EXPECT_NEAR(j.at("nearest_own_action_mean").get<double>(), separation.at("text_separation_after").at("nearest_own_action_mean").get<double>(), 1e-9);
  ASSERT_EQ(j.at("prompts").size(), 2u);
  EXPECT_EQ(j.at("prompts")[0].at("distances").size(), j.at("actions").get<size_t>());
  expect_one_line_error(run_cli({"text", "separation"}), 2, "which checkpoint");
  expect_one_line_error(run_cli({"text", "separation", t.out("nope.pt")}), 6, "checkpoint not found");

  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.text_pretraining.positives=label"}), 3,
                        "/training/text_pretraining/positives");
  expect_one_line_error(run_cli({"train", t.experiment, "--dry-run", "--set", "training.text_pretraining.temprature=0.1"}), 3,
                        "did you mean 'temperature'");
}

// Seam blending (generate's default) on a trained tiny model: the velocity jump at each window
// start is no larger than inside windows, with a margin, and what it spreads over the next frames
// stays below the raw windows' jump. The small model's figures are asserted by
// scripts/scenarios.sh and recorded in docs/results.md.
TEST(Cli, SeamBlendingOfATrainedModelLeavesNoJumpAtWindowStarts) {
  TinyTraining t;
  const CliResult trained = run_cli({"train", t.experiment, "--output-dir", t.out("ar"), "--set", "training.window_frames=10", "--set",
                                     R"(training.memory={"type": "memory.mixed", "short_frames": 3, "long_frames": 4, "stride": 2})",
                                     "--set", "training.steps=40", "--set", "training.learning_rate=1e-3", "--set", "training.log_every=20",
                                     "--set", "training.checkpoint_every=40"});
  ASSERT_EQ(trained.code, 0) << trained.err;
  const std::string ckpt = t.out("ar") + "/checkpoint.pt";
  auto seams = [&](const std::string& out, const std::vector<std::string>& blend) {
    std::vector<std::string> args = {"generate", "--checkpoint", ckpt, "--prompt", "two people", "--frames", "40", "--num-samples", "2",
                                     "--steps", "3", "--out", t.out(out), "--no-render"};
    args.insert(args.end(), blend.begin(), blend.end());
    const CliResult g = run_cli(args);
    EXPECT_EQ(g.code, 0) << g.err;
    const json summary = read_json_file(t.out(out) + "/generate.json");
    EXPECT_EQ(summary.at("autoregressive").at("seam_blend_frames"), blend.empty() ? 8 : 0);
    EXPECT_EQ(summary.at("autoregressive").at("seam_anchor"), std::find(blend.begin(), blend.end(), "--seam-anchor") != blend.end());
    EXPECT_EQ(summary.at("autoregressive").at("seam_inpaint_frames"), std::find(blend.begin(), blend.end(), "--seam-inpaint") != blend.end() ? 3 : 0);
    return summary.at("samples");
  };
  const json blended = seams("blended", {}), raw = seams("raw", {"--seam-blend", "0"});
  // Anchored raw windows start where the history was going: the jump at a window start (what is
  // left is the pose's, not the root's) is below the unanchored one's.
  const json anchored = seams("anchored", {"--seam-blend", "0", "--seam-anchor"});
  const auto mean_jump = [](const json& samples) {
    return (samples[0].at("seams").at("boundary_mean_m").get<double>() + samples[1].at("seams").at("boundary_mean_m").get<double>()) / 2;
  };
  EXPECT_LT(mean_jump(anchored), 0.8 * mean_jump(raw)) << anchored.dump() << raw.dump();
  for (size_t k = 0; k < 2; ++k) {
    const json& b = blended[k].at("seams");
    const double raw_jump = raw[k].at("seams").at("boundary_mean_m").get<double>();
    EXPECT_EQ(b.at("boundaries"), 3);
    EXPECT_LT(b.at("ratio").get<double>(), 1.25) << b.dump();
    EXPECT_LT(b.at("boundary_mean_m").get<double>(), raw_jump) << raw[k].dump();
    EXPECT_LT(b.at("after_mean_m").get<double>(), raw_jump) << b.dump() << raw[k].dump();
  }
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--seam-blend", "-1", "--out", t.out("bad")}), 2, "--seam-blend");
  // Seam inpainting: 40 frames in windows of 10 with 3 fixed make seams at 10, 17, 24, 31 and 38,
  // which generate.json measures; as many fixed frames as the window is refused.
  const json inpainted = seams("inpainted", {"--seam-blend", "0", "--seam-inpaint", "3"});
  EXPECT_EQ(inpainted[0].at("seams").at("boundaries"), 5);
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--seam-inpaint", "10", "--out", t.out("bad")}), 3,
                        "seam_inpaint_frames must be in [0, window_frames - 1 = 9], got 10");
  // Continuing a dataset sequence: its first 12 frames are the first window of what generate.json
  // measures (seams at 12, 19 and 26 of 12 + 20 frames, windows of 10 with 3 fixed), not output.
  const std::string sequence = (std::filesystem::directory_iterator(t.dir.path() / "data" / "motions"))->path().string();
  const CliResult continued = run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people", "--frames", "20", "--steps", "2",
                                       "--seam-blend", "0", "--seam-inpaint", "3", "--continue", sequence, "--continue-frames", "12",
                                       "--out", t.out("continued"), "--no-render"});
  ASSERT_EQ(continued.code, 0) << continued.err;
  const json c = read_json_file(t.out("continued") + "/generate.json");
  EXPECT_EQ(c.at("continue").at("frames"), 12);
  EXPECT_EQ(c.at("weights"), "ema");
  EXPECT_EQ(c.at("frames"), 20);
  EXPECT_EQ(c.at("samples")[0].at("seams").at("boundaries"), 3);
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--continue", sequence, "--continue-frames", "100000",
                                 "--out", t.out("bad")}),
                        2, "--continue-frames 100000 is more than the");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--continue-frames", "5", "--out", t.out("bad")}), 2,
                        "--continue-frames needs --continue");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--continue", t.out("nowhere"), "--out", t.out("bad")}), 6,
                        "nowhere");

  // probe: the noisy input read as x0 is the truth at t = 0 (to the noise of the first step)
  // and moves away from it as t grows; the model's x0 error is reported beside it, per step.
  const CliResult probed = run_cli({"probe", "--checkpoint", ckpt, "--split", "train", "--windows", "8", "--given", "3", "--out", t.out("probe.json")});
  ASSERT_EQ(probed.code, 0) << probed.err;
  const json p = read_json_file(t.out("probe.json"));
  EXPECT_EQ(p.at("given_frames"), 3);
  EXPECT_EQ(p.at("frames"), 10);
  const json& steps = p.at("rows");
  ASSERT_EQ(steps.size(), 7u);
  EXPECT_EQ(steps[0].at("t"), 0);
  EXPECT_LT(steps[0].at("input_cm").get<double>(), 1.0);
  for (size_t i = 1; i < steps.size(); ++i) {
    EXPECT_GT(steps[i].at("input_cm").get<double>(), steps[i - 1].at("input_cm").get<double>()) << steps.dump();
    EXPECT_GT(steps[i].at("x0_mean_cm").get<double>(), 0.0);
  }
  // The joints' error splits into the root's and the pose's about it: by the triangle inequality
  // no joint is further off than the two together.
  for (const json& row : steps) {
    EXPECT_GT(row.at("x0_root_cm").get<double>(), 0.0);
    EXPECT_GT(row.at("x0_pose_cm").get<double>(), 0.0);
    EXPECT_LE(row.at("x0_mean_cm").get<double>(), row.at("x0_root_cm").get<double>() + row.at("x0_pose_cm").get<double>() + 1e-9) << row.dump();
    // The root's error is no more than the sum of its errors along the axes, nor less than the largest.
    const std::vector<double> axes = row.at("x0_root_cm_by_axis").get<std::vector<double>>();
    ASSERT_EQ(axes.size(), 3u);
    EXPECT_LE(row.at("x0_root_cm").get<double>(), axes[0] + axes[1] + axes[2] + 1e-9) << row.dump();
    EXPECT_GE(row.at("x0_root_cm").get<double>() + 1e-9, *std::max_element(axes.begin(), axes.end())) << row.dump();
  }
  expect_one_line_error(run_cli({"probe", "--checkpoint", ckpt, "--split", "tets"}), 2, "did you mean 'test'");
  // --weights raw loads the last step's weights instead of the moving averages: another prediction.
  EXPECT_EQ(p.at("weights"), "ema");
  const CliResult raw_probe = run_cli({"probe", "--checkpoint", ckpt, "--split", "train", "--windows", "8", "--given", "3", "--weights", "raw",
                                       "--out", t.out("probe_raw.json")});
  ASSERT_EQ(raw_probe.code, 0) << raw_probe.err;
  const json pr = read_json_file(t.out("probe_raw.json"));
  EXPECT_EQ(pr.at("weights"), "raw");
  EXPECT_EQ(pr.at("rows")[0].at("input_cm"), steps[0].at("input_cm"));  // the same windows and noise
  EXPECT_NE(pr.at("rows")[0].at("x0_mean_cm"), steps[0].at("x0_mean_cm"));
  expect_one_line_error(run_cli({"probe", "--checkpoint", ckpt, "--weights", "last"}), 2, "--weights must be ema or raw, got 'last'");
  // --data reads the split from another folder than the checkpoint's data.root: the same data
  // under a new name gives the same table, a folder that is not there is named.
  std::filesystem::copy(t.dir.path() / "data", t.out("moved_data"), std::filesystem::copy_options::recursive);
  const CliResult moved = run_cli({"probe", "--checkpoint", ckpt, "--split", "train", "--windows", "8", "--given", "3", "--data", t.out("moved_data"),
                                   "--out", t.out("probe_moved.json")});
  ASSERT_EQ(moved.code, 0) << moved.err;
  EXPECT_EQ(read_json_file(t.out("probe_moved.json")).at("rows"), steps);
  expect_one_line_error(run_cli({"probe", "--checkpoint", ckpt, "--data", t.out("no_such_data")}), 5, "no_such_data");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--weights", "avg", "--out", t.out("bad")}), 2,
                        "--weights must be ema or raw");
  const CliResult crops = run_cli({"train", t.experiment, "--output-dir", t.out("crops")});
  ASSERT_EQ(crops.code, 0) << crops.err;
  expect_one_line_error(run_cli({"probe", "--checkpoint", t.out("crops") + "/checkpoint.pt", "--given", "2"}), 2,
                        "--given needs a checkpoint trained in windows");
}

// Autoregressive training (windows with memory from the ground truth before them) and
// generation: by default in the checkpoint's windows and memory, with a prompt schedule and a
// disturbance; the same model also samples without memory.
TEST(Cli, AutoregressiveTrainingAndGenerationWithScheduleAndDisturbance) {
  TinyTraining t;
  const CliResult trained = run_cli({"train", t.experiment, "--output-dir", t.out("ar"), "--set", "training.window_frames=6", "--set",
                                     R"(training.memory={"type": "memory.mixed", "short_frames": 2, "long_frames": 4, "stride": 2})",
                                     "--set", "training.steps=3"});
  ASSERT_EQ(trained.code, 0) << trained.err;
  const json last = json::parse(last_line(t.out("ar") + "/train_log.jsonl"));
  EXPECT_TRUE(last.contains("seam_velocity")) << last.dump();
  const json resolved = read_json_file(t.out("ar") + "/config.resolved.json");
  EXPECT_EQ(resolved.at("training").at("memory").at("stride"), 2);
  EXPECT_EQ(resolved.at("training").at("memory_dropout"), 0.1);
  EXPECT_EQ(resolved.at("training").at("canonical_crops"), true);  // the default: windows in their ground frame
  expect_one_line_error(run_cli({"train", t.experiment, "--output-dir", t.out("bad_ar"), "--set", "training.window_frames=6", "--set",
                                 "training.closest_approach_crops=0.5"}),
                        3, "closest_approach_crops");

  const std::string ckpt = t.out("ar") + "/checkpoint.pt";
  const std::string schedule = t.dir.write("schedule.json", R"([{"text": "two people hug", "frames": 9}, {"text": "two people wave", "frames": 5}])").string();
  const CliResult g = run_cli({"generate", "--checkpoint", ckpt, "--schedule", schedule, "--disturbances",
                               R"([{"person": 1, "frame": 6, "dx": 0.5}])", "--steps", "2", "--num-samples", "2", "--out", t.out("ar_gen"), "--no-render"});
  ASSERT_EQ(g.code, 0) << g.err;
  const json summary = read_json_file(t.out("ar_gen") + "/generate.json");
  EXPECT_EQ(summary.at("frames"), 14);
  EXPECT_EQ(summary.at("autoregressive").at("window_frames"), 6);  // the checkpoint's
  EXPECT_EQ(summary.at("autoregressive").at("memory").at("long_frames"), 4);
  const json& windows = summary.at("autoregressive").at("windows");
  ASSERT_EQ(windows.size(), 3u);  // 6 + 6 + 2
  EXPECT_EQ(windows[1].at("text"), "two people hug");  // starts at 6, inside the first segment
  EXPECT_EQ(windows[2].at("text"), "two people wave");  // starts at 12
  EXPECT_EQ(summary.at("disturbances")[0].at("dx"), 0.5);
  const io::NpyArray joints = io::read_npy(t.out("ar_gen") + "/sample-1/joints.npy");
  EXPECT_EQ(joints.shape.at(0), 14);
  // The viewer: both samples side by side, the schedule's segments and the window seams.
  if (render::viewer_available()) {
    const json page = viewer_data(t.out("ar_gen") + "/viewer.html");
    ASSERT_FALSE(page.is_null()) << "generate wrote no viewer.html";
    ASSERT_EQ(page.at("panels").size(), 2u);
    EXPECT_EQ(page.at("panels")[1].at("title"), "sample-1");
    EXPECT_EQ(page.at("panels")[0].at("seams"), json({6, 12}));
    EXPECT_EQ(page.at("panels")[0].at("segments")[1], json({{"text", "two people wave"}, {"start", 9}, {"frames", 5}}));
    // `view` of one sample folder finds the same timeline in the folder above.
    const std::string one = t.out("one.html");
    ASSERT_EQ(run_cli({"view", t.out("ar_gen") + "/sample-1", "--out", one}).code, 0);
    EXPECT_EQ(viewer_data(one).at("panels")[0].at("segments"), page.at("panels")[0].at("segments"));
  }
  expect_one_line_error(run_cli({"view", "--out", t.out("x.html")}), 2, "which motion");
  expect_one_line_error(run_cli({"view", t.out("missing.npz"), "--out", t.out("x.html")}), 6, "missing.npz");

  const CliResult none = run_cli({"generate", "--checkpoint", ckpt, "--prompt", "two people hug", "--frames", "12", "--memory", "memory.none",
                                  "--steps", "2", "--out", t.out("ar_none"), "--no-render"});
  ASSERT_EQ(none.code, 0) << none.err;
  EXPECT_EQ(read_json_file(t.out("ar_none") + "/generate.json").at("autoregressive").at("memory").at("type"), "memory.none");
  // A four-person scene: one output with everyone, seams measured for ordinary runs only.
  const CliResult sc = run_cli({"generate", "--checkpoint", ckpt, "--scene",
                                R"({"couples": ["two people hug", "two people wave"], "frames": 6, "then": {"text": "two people hug", "frames": 6}})",
                                "--steps", "1", "--out", t.out("ar_scene")});
  ASSERT_EQ(sc.code, 0) << sc.err;
  for (const char* f : {"P4.npz", "P4.bvh", "render.mp4"}) EXPECT_TRUE(std::filesystem::exists(t.out("ar_scene") + "/sample-0/" + f)) << f;
  EXPECT_EQ(io::read_npy(t.out("ar_scene") + "/sample-0/joints.npy").shape, (std::vector<int64_t>{12, 4, 55, 3}));
  EXPECT_EQ(read_json_file(t.out("ar_scene") + "/generate.json").at("scene").at("people"), 4);
  EXPECT_TRUE(summary.at("samples")[0].at("seams").contains("ratio"));
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--scene", R"({"couples": ["a"], "then": {"text": "b"}})", "--out", t.out("bad")}),
                        3, "couples");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--schedule", R"([{"text": "a", "frame": 3}])", "--out", t.out("bad")}), 3,
                        "frames");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--disturbances", R"([{"person": 5, "frame": 0}])",
                                 "--out", t.out("bad")}),
                        3, "person 5");
  expect_one_line_error(run_cli({"generate", "--checkpoint", ckpt, "--prompt", "a", "--schedule", schedule, "--out", t.out("bad")}), 2,
                        "exclude each other");
  expect_one_line_error(run_cli({"train", t.experiment, "--set", "training.window_frames=1", "--dry-run"}), 3, "window_frames");

  // stream: one JSON line per window, then a summary; commands from stdin (here all waiting
  // before the first window) switch the prompt, displace a person and change the length; a bad
  // line is reported and skipped.
  const std::string commands = t.dir.write("commands.jsonl", "{\"prompt\": \"two people wave\"}\nnot json\n"
                                                             "{\"disturbance\": {\"person\": 0, \"dx\": 1.0}}\n{\"frames\": 10}\n").string();
  const CliResult st = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--frames", "20", "--steps", "2",
                                "--out-dir", t.out("stream"), "--postprocess", R"([{"type": "postprocess.foot_contact_ceres", "max_iterations": 2}])"},
                               "", commands);
  ASSERT_EQ(st.code, 0) << st.err;
  std::vector<json> lines;
  std::istringstream in(st.out);
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  ASSERT_EQ(lines.size(), 4u) << st.out;  // the error, 2 windows (6 + 4), done
  EXPECT_TRUE(lines[0].contains("error"));
  EXPECT_EQ(lines[1].at("text"), "two people wave");
  EXPECT_EQ(lines[1].at("shape"), json({6, 2, 55, 3}));
  EXPECT_EQ(lines[1].at("joints").size(), 6u * 2 * 55 * 3);
  EXPECT_EQ(lines[2].at("start"), 6);
  EXPECT_EQ(lines[2].at("frames"), 4);
  EXPECT_GT(lines[2].at("seconds").get<double>(), 0.0);
  // Real time: 4 frames at the model's 30 fps over the window's compute time; the first window leads by 0.
  EXPECT_NEAR(lines[2].at("real_time_factor").get<double>(), 4.0 / 30.0 / lines[2].at("seconds").get<double>(), 1e-9);
  EXPECT_EQ(lines[1].at("lead_s"), 0.0);
  EXPECT_EQ(lines[3].at("done"), true);
  EXPECT_GT(lines[3].at("first_window_s").get<double>(), 0.0);
  EXPECT_EQ(lines[3].at("kept_up").get<bool>(), lines[3].at("smallest_lead_s").get<double>() >= 0) << lines[3].dump();
  EXPECT_EQ(lines[3].at("frames"), 10);
  EXPECT_TRUE(lines[3].at("postprocess_report")[0].contains("after")) << lines[3].dump();  // the final motion.npz was refined
  EXPECT_TRUE(std::filesystem::exists(t.out("stream") + "/window-1.npz"));
  EXPECT_TRUE(std::filesystem::exists(t.out("stream") + "/motion.npz"));
  EXPECT_EQ(read_json_file(t.out("stream") + "/stream.json").at("windows")[1].at("start"), 6);
  if (render::viewer_available()) {
    // The stream's page: one segment per prompt run, a seam where the second window starts.
    const json page = viewer_data(t.out("stream") + "/viewer.html");
    ASSERT_FALSE(page.is_null()) << "stream wrote no viewer.html";
    EXPECT_EQ(page.at("panels")[0].at("seams"), json({6}));
    EXPECT_EQ(page.at("panels")[0].at("segments"), json({{{"text", "two people wave"}, {"start", 0}, {"frames", 10}}}));
  }
  const std::string stop = t.dir.write("stop.jsonl", "{\"stop\": true}\n").string();
  const CliResult stopped = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--emit", "none"}, "", stop);
  ASSERT_EQ(stopped.code, 0) << stopped.err;
  EXPECT_EQ(json::parse(stopped.out).at("frames"), 0);
  // Generation waits passively (OpenMP threads that spin starve a training beside it) unless the
  // user chose a policy.
  const CliResult passive = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--emit", "none"}, "-u OMP_WAIT_POLICY", stop);
  EXPECT_EQ(json::parse(passive.out).at("omp_wait_policy"), "PASSIVE") << passive.err;
  const CliResult active = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--emit", "none"}, "OMP_WAIT_POLICY=ACTIVE", stop);
  EXPECT_EQ(json::parse(active.out).at("omp_wait_policy"), "ACTIVE") << active.err;
  expect_one_line_error(run_cli({"stream", "--checkpoint", ckpt, "--prompt", "a", "--emit", "xml"}), 2, "--emit");
  expect_one_line_error(run_cli({"stream", "--checkpoint", ckpt, "--prompt", "a", "--postprocess", "[]"}), 2, "--out-dir");
  // --eta: stochastic DDIM in every window, reproducible from the seed; out of range is a usage error.
  const std::string no_commands = t.dir.write("none.jsonl", "").string();
  auto first_window = [&](const std::string& eta) {
    const CliResult r = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--frames", "6", "--steps", "3",
                                 "--seed", "4", "--eta", eta, "--emit", "motion"}, "", no_commands);
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out.substr(0, r.out.find('\n'))).at("motion");
  };
  const json deterministic = first_window("0"), stochastic = first_window("1");
  EXPECT_NE(deterministic, stochastic);
  EXPECT_EQ(first_window("1"), stochastic);
  expect_one_line_error(run_cli({"stream", "--checkpoint", ckpt, "--prompt", "a", "--eta", "-0.5"}), 2, "--eta");
  // --precision bf16: the denoiser in bf16, the same window up to bf16's rounding (within 0.05
  // in the motion's own units, metres and rotation components).
  const auto bf16_window = [&](const std::string& precision) {
    const CliResult r = run_cli({"stream", "--checkpoint", ckpt, "--prompt", "two people hug", "--frames", "6", "--steps", "3", "--seed", "4",
                                 "--eta", "0", "--emit", "motion", "--precision", precision}, "", no_commands);
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out.substr(0, r.out.find('\n'))).at("motion").get<std::vector<double>>();
  };
  const std::vector<double> fp32 = bf16_window("fp32"), bf16 = bf16_window("bf16");
  ASSERT_EQ(fp32.size(), bf16.size());
  double worst = 0, differ = 0;
  for (size_t i = 0; i < fp32.size(); ++i) {
    worst = std::max(worst, std::abs(fp32[i] - bf16[i]));
    differ += fp32[i] != bf16[i];
  }
  EXPECT_GT(differ, 0) << "bf16 changed nothing";
  EXPECT_LT(worst, 0.05);
  expect_one_line_error(run_cli({"stream", "--checkpoint", ckpt, "--prompt", "a", "--precision", "fp16"}), 2, "--precision");
}

TEST(Cli, TrainSavesACheckpointOnCtrlC) {
  TinyTraining t;
  const std::string out = t.out("interrupted");
  const std::string cmd = "cd " + quote(SOURCE_DIR) + " && (" + quote(INTERACT2AR_EXE) + " train " + quote(t.experiment) + " --output-dir " + quote(out) +
                          " --set training.steps=100000 --set training.checkpoint_every=100000 >/dev/null 2>" + quote(out + ".err") +
                          " & pid=$!; for i in $(seq 1 900); do [ -s " + quote(out + "/train_log.jsonl") +
                          " ] && break; sleep 0.1; done; kill -INT $pid; wait $pid)";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(std::filesystem::exists(out + "/checkpoint.pt"));
  EXPECT_NE(read_text_file(out + ".err").find("interrupted at step"), std::string::npos) << read_text_file(out + ".err");
}

TEST(Cli, ExportAndRenderAnInterXSequence) {
  TempDir dir;
  const auto root = dir.path() / "interx";
  at::Generator gen = at::detail::createCPUGenerator(4);
  const std::string id = "G001T000A001R000";
  for (int p = 1; p <= 2; ++p) {
    data::PersonParameters pp;
    pp.root_orient = at::zeros({120, 3});
    pp.pose_body = at::randn({120, 21, 3}, gen) * 0.1;
    pp.pose_lhand = at::zeros({120, 15, 3});
    pp.pose_rhand = at::zeros({120, 15, 3});
    pp.trans = at::tensor({p == 1 ? -0.5f : 0.5f, 1.3f, 0.0f}).expand({120, 3}).contiguous();
    data::write_person_npz(root / "motions" / id / ("P" + std::to_string(p) + ".npz"), pp, 120);
  }
  data::write_texts(root, id, {"two people shake hands"});
  const std::string sequence = (root / "motions" / id).string();
  const auto out = dir.path() / "export";
  const CliResult r = run_cli({"export", sequence, "--format", "bvh", "--format", "joints", "--format", "npz", "--format", "glb",
                               "--world", "original", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"P1.bvh", "P2.bvh", "joints.npy", "P1.npz", "P2.npz", "motion.glb", "export.json"}) {
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
  const json meta = read_json_file(out / "export.json");
  EXPECT_EQ(meta["frames"], 30);  // 120 frames at 120 fps -> 30 at 30 fps
  EXPECT_EQ(meta["world"], "original");
  EXPECT_EQ(meta["texts"][0], "two people shake hands");
  const CliResult sheet = run_cli({"render", sequence, "--out", (dir.path() / "sheet.png").string(), "--width", "320",
                                   "--height", "240"});
  ASSERT_EQ(sheet.code, 0) << sheet.err;
  EXPECT_GT(std::filesystem::file_size(dir.path() / "sheet.png"), 1000u);
  expect_one_line_error(run_cli({"export", sequence, "--format", "fbx", "--out", out.string()}), 2, "unknown format 'fbx'");
  expect_one_line_error(run_cli({"render", sequence, "--out", (dir.path() / "x.avi").string()}), 2, ".mp4, .gif or .png");
  expect_one_line_error(run_cli({"render", (dir.path() / "none.npz").string(), "--out", (dir.path() / "x.png").string()}), 6,
                        "none.npz");
}

// The scaffold compiles into a plugin that loads and works as generated.
TEST(Cli, NewPluginScaffoldBuildsIntoAWorkingMemoryPlugin) {
  TempDir tree;
  tree.write("plugins/memories/CMakeLists.txt", "add_subdirectory(none)");
  const CliResult r = run_cli({"new-plugin", "memory", "my_window", "--root", tree.path().string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto dir = tree.path() / "plugins/memories/my_window";
  for (const char* f : {"my_window_memory.h", "my_window_memory.cc", "register.cc", "CMakeLists.txt", "README.md"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  EXPECT_EQ(read_text_file(tree.path() / "plugins/memories/CMakeLists.txt"), "add_subdirectory(none)\nadd_subdirectory(my_window)\n");
  expect_one_line_error(run_cli({"new-plugin", "memory", "my_window", "--root", tree.path().string()}), 6, "already exists");
  expect_one_line_error(run_cli({"new-plugin", "memory", "My-Window", "--root", tree.path().string()}), 2, "lower_snake_case");
  expect_one_line_error(run_cli({"new-plugin", "denoiser", "x", "--root", tree.path().string()}), 2, "only 'memory'");
  expect_one_line_error(run_cli({"new-plugin", "memory", "x", "--root", (tree.path() / "nope").string()}), 6, "not an interact2ar source tree");

  // Build it as interact2ar_add_plugin would: a shared library against the framework.
  const auto out = tree.path() / "built";
  std::filesystem::create_directories(out);
  const std::string compile = std::string(CXX_COMPILER) + " -std=c++17 -O1 -fPIC -shared -fvisibility=hidden " +
                              "-D_GLIBCXX_USE_CXX11_ABI=1 " + TORCH_INCLUDES + " -I" + FRAMEWORK_INCLUDE + " " +
                              quote((dir / "my_window_memory.cc").string()) + " " + quote((dir / "register.cc").string()) +
                              " -o " + quote((out / "interact2ar_memory_my_window.so").string()) + " " +
                              quote(FRAMEWORK_LIBRARY) + " 2>&1";
  ASSERT_EQ(std::system(compile.c_str()), 0) << compile;
  const CliResult inspect = run_cli({"--plugin-dir", out.string(), "memory", "inspect", "--strategy", "memory.my_window",
                                     "--history", "100", "--json"});
  ASSERT_EQ(inspect.code, 0) << inspect.err;
  EXPECT_EQ(json::parse(inspect.out)["offsets"], (json{-30, -27, -24, -21, -18, -15, -12, -9, -6, -3}));
}

}  // namespace
}  // namespace interact2ar

namespace interact2ar {
namespace {

// The evaluation commands end to end at toy size: train-evaluator, evaluate with ground truth and
// a checkpoint sampled whole and window by window (with transitions for PJ / AUJ), and metrics on
// feature arrays.
TEST(Cli, TrainEvaluatorEvaluateAndMetrics) {
  TinyTraining t;
  ASSERT_EQ(run_cli({"train", t.experiment, "--output-dir", t.out("model")}).code, 0);
  const std::string ckpt = t.out("model") + "/checkpoint.pt";
  const json tiny = read_json_file(t.experiment);
  const json ev = {{"name", "ev"}, {"seed", 1}, {"job", "train_evaluator"}, {"output_dir", t.out("ev")}, {"data", tiny.at("data")},
                   {"evaluator", {{"type", "evaluator.positions_body"}, {"cache", tiny["model"]["text_encoder"]["cache"]}, {"movement_channels", 8},
                                  {"motion_hidden", 8}, {"text_hidden", 8}, {"embedding", 8}}},
                   {"training", {{"steps", 4}, {"batch_size", 4}, {"crop_frames", 16}, {"log_every", 1}}}};
  const std::string ev_file = t.dir.write("ev.json", ev.dump(2)).string();
  const CliResult trained = run_cli({"--threads", "1", "train-evaluator", ev_file});
  ASSERT_EQ(trained.code, 0) << trained.err;
  EXPECT_TRUE(std::filesystem::exists(t.out("ev") + "/evaluator.pt"));
  EXPECT_EQ(read_json_file(t.out("ev") + "/config.resolved.json").at("training").at("threads"), 1);  // 0 resolves to --threads
  expect_one_line_error(run_cli({"train-evaluator", t.experiment, "--dry-run"}), 3, "job is \"train_evaluator\"");
  expect_one_line_error(run_cli({"train", ev_file, "--dry-run"}), 3, "job is \"train\"");
  // A learned baseline, trained by the same command and evaluated from its checkpoint.
  json im = tiny;
  im["model"].erase("denoiser");
  im["model"]["baseline"] = {{"type", "baseline.intermask"}, {"codebook", 8}, {"code_dim", 4}, {"width", 4}, {"depth", 1}, {"latent", 8},
                             {"heads", 2}, {"layers", 1}, {"ff", 8}, {"condition_dims", 8}, {"decoding_steps", 3}, {"context_frames", 4}};
  im["training"].erase("steps");
  im["training"]["stages"] = {{"vqvae", 2}, {"transformer", 2}};
  im["training"]["crop_frames"] = 16;
  im["training"]["text_pretraining"] = {{"steps", 1}};
  im["output_dir"] = t.out("intermask");
  const CliResult im_trained = run_cli({"train", t.dir.write("intermask.json", im.dump(2)).string()});
  ASSERT_EQ(im_trained.code, 0) << im_trained.err;
  json t2m = im;  // the other learned baseline: it reads the words and samples without guidance
  t2m["model"]["baseline"] = {{"type", "baseline.t2m"}, {"hidden", 8}, {"movement", 4}, {"text_hidden", 4}, {"attention", 4}, {"z", 2},
                              {"recurrent", 8}, {"token_dims", tiny["model"]["text_encoder"]["width"]}, {"context_frames", 4}};
  t2m["training"]["stages"] = {{"autoencoder", 2}, {"generator", 2}};
  t2m["training"]["condition_dropout"] = 0.0;
  t2m["output_dir"] = t.out("t2m");
  const CliResult t2m_trained = run_cli({"train", t.dir.write("t2m.json", t2m.dump(2)).string()});
  ASSERT_EQ(t2m_trained.code, 0) << t2m_trained.err;
  // generate and stream sample it window by window; the DDIM options and bf16 are not its own.
  const std::string t2m_ckpt = t.out("t2m") + "/checkpoint.pt";
  const CliResult streamed = run_cli({"stream", "--checkpoint", t2m_ckpt, "--prompt", "two people", "--frames", "20", "--window", "8", "--emit", "none"});
  ASSERT_EQ(streamed.code, 0) << streamed.err;
  expect_one_line_error(run_cli({"generate", "--checkpoint", t2m_ckpt, "--prompt", "two people", "--guidance", "2", "--out", t.out("g")}), 2,
                        "is a learned baseline");
  expect_one_line_error(run_cli({"stream", "--checkpoint", t2m_ckpt, "--prompt", "two people", "--steps", "3"}), 2, "is a learned baseline");
  expect_one_line_error(run_cli({"stream", "--checkpoint", t2m_ckpt, "--prompt", "two people", "--precision", "bf16"}), 2, "bf16");

  const json e = {
      {"name", "eval"}, {"seed", 3}, {"job", "evaluate"}, {"output_dir", t.out("eval")}, {"data", tiny.at("data")}, {"title", "Toy table"},
      {"evaluators", {{{"name", "body"}, {"checkpoint", t.out("ev") + "/evaluator.pt"}}}},
      {"methods", {{{"name", "GT"}, {"type", "ground_truth"}},
                   {{"name", "model"}, {"type", "checkpoint"}, {"checkpoint", ckpt}, {"steps", 2}},
                   {{"name", "model AR"}, {"type", "checkpoint"}, {"checkpoint", ckpt}, {"sampler", "autoregressive"},
                    {"memory", {{"type", "memory.regular"}, {"short_frames", 4}}}, {"window", 8}, {"steps", 2}},
                   {{"name", "retrieval"}, {"type", "baseline"}, {"baseline", "baseline.retrieval"}},
                   {{"name", "intermask"}, {"type", "checkpoint"}, {"checkpoint", t.out("intermask") + "/checkpoint.pt"}},
                   {{"name", "t2m"}, {"type", "checkpoint"}, {"checkpoint", t.out("t2m") + "/checkpoint.pt"}}}},
      {"protocol", {{"batch_size", 2}, {"top_k", 2}, {"replications", 3}, {"diversity_pairs", 5}, {"multimodality_texts", 2}, {"multimodality_samples", 2}}},
      {"transitions", {{"sequences", 2}, {"segments", 2}, {"segment_frames", 16}, {"window", 8}, {"inpaint_frames", 4}}},
      {"postprocess", {{{"type", "postprocess.foot_contact_ceres"}, {"max_iterations", 2}}}}};
  const std::string e_file = t.dir.write("eval.json", e.dump(2)).string();
  const CliResult r = run_cli({"evaluate", e_file});
  ASSERT_EQ(r.code, 0) << r.err;
  const json results = read_json_file(t.out("eval") + "/results.json");
  EXPECT_EQ(results.at("frames"), 16);  // the evaluator's crop
  EXPECT_EQ(results.at("samplers").at("model").at("sampler"), "whole");
  EXPECT_EQ(results.at("samplers").at("model AR").at("sampler"), "autoregressive");
  EXPECT_EQ(results.at("samplers").at("model AR").at("memory").at("short_frames"), 4);
  EXPECT_EQ(results.at("samplers").at("retrieval").at("sampler"), "baseline");
  EXPECT_EQ(results.at("samplers").at("intermask").at("steps"), 3);  // its own decoding steps, not DDIM's
  EXPECT_EQ(results.at("samplers").at("intermask").at("eta"), nullptr);
  EXPECT_EQ(results.at("samplers").at("t2m").at("guidance"), nullptr);  // it has none
  const std::string recipe = results.at("samplers").at("model").at("recipe").get<std::string>();  // how the checkpoint was trained
  for (const char* part : {"denoiser.", "text encoder trained with the model", "-frame crops", "batch "}) EXPECT_NE(recipe.find(part), std::string::npos) << recipe;
  for (const char* m : {"model", "model AR", "retrieval", "intermask", "t2m"}) {
    const json& row = results.at("results").at(m);
    EXPECT_TRUE(row.at("body").contains("multimodality")) << m;
    EXPECT_TRUE(row.at("jerk").contains("pj") && row.at("jerk").contains("auj")) << m;
    EXPECT_EQ(row.at("body").at("fid").at("replications"), 3);
    EXPECT_EQ(row.at("jerk").at("pj").at("values").size(), 3u);
  }
  EXPECT_TRUE(results.at("results").at("GT").at("jerk").contains("pj"));  // real windows of the test sequences
  EXPECT_FALSE(results.at("results").at("GT").at("body").contains("multimodality"));
  EXPECT_GT(results.at("reference_jerk").get<double>(), 0.0);
  const std::string md = read_text_file(t.out("eval") + "/table.md");
  for (const char* s : {"# Toy table", "| model AR |", "PJ ↓", "FID ↓", "Timings", "3 replications", "| DDIM steps |"}) EXPECT_NE(md.find(s), std::string::npos) << s << "\n" << md;
  const std::string findings = read_text_file(t.out("eval") + "/findings.md");
  EXPECT_NE(findings.find("Under evaluator body, the best FID is"), std::string::npos) << findings;
  EXPECT_EQ(results.at("findings").size(), static_cast<size_t>(std::count(findings.begin(), findings.end(), '\n') - 4));
  EXPECT_TRUE(std::filesystem::exists(t.out("eval") + "/side_by_side.png"));
  EXPECT_TRUE(std::filesystem::exists(t.out("eval") + "/table.csv"));
  const json resolved = read_json_file(t.out("eval") + "/config.resolved.json");
  EXPECT_EQ(resolved.at("methods")[2].at("memory").at("type"), "memory.regular");
  EXPECT_EQ(resolved.at("postprocess")[0].at("max_iterations"), 2);  // the chain, resolved with its defaults
  EXPECT_TRUE(resolved.at("methods")[1].at("postprocess").get<bool>());
  // Replication 0's embeddings are written out; `metrics` on them gives its MM Dist (no randomness in it).
  const std::string feature_dir = t.out("eval") + "/features/body/";
  for (const char* f : {"real.npy", "text.npy", "methods/0_gt.npy", "methods/1_model.npy", "methods/2_model_ar.npy"}) {
    EXPECT_TRUE(std::filesystem::exists(feature_dir + f)) << f;
  }
  const CliResult again = run_cli({"metrics", "--generated", feature_dir + "methods/1_model.npy", "--text", feature_dir + "text.npy", "--real",
                                   feature_dir + "real.npy", "--batch-size", "2", "--top-k", "2", "--draws", "3", "--json"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NEAR(json::parse(again.out).at("metrics").at("mm_dist").at("mean").get<double>(),
              results.at("results").at("model").at("body").at("mm_dist").at("values")[0].get<double>(), 1e-5);
  json bad = e;
  bad["methods"][1]["sampler"] = "sideways";
  expect_one_line_error(run_cli({"evaluate", t.dir.write("bad.json", bad.dump()).string()}), 3, "/methods/1/sampler");
  bad = e;
  bad["protocol"]["split"] = "validation";  // the splits are train, val and test
  expect_one_line_error(run_cli({"evaluate", t.dir.write("bad.json", bad.dump()).string()}), 3, "/protocol/split");
  bad = e;
  bad["methods"][3]["baseline"] = "baseline.retreival";
  expect_one_line_error(run_cli({"evaluate", t.dir.write("bad.json", bad.dump()).string()}), 4, "did you mean 'baseline.retrieval'");
  bad = e;
  bad["methods"][4]["guidance"] = 1.5;  // a learned baseline decodes with its own settings
  expect_one_line_error(run_cli({"evaluate", t.dir.write("bad.json", bad.dump()).string()}), 3, "/methods/4/guidance");

  // metrics: features as .npy; identical real and generated sets have FID 0.
  const at::Tensor features = at::randn({40, 6}, at::kDouble);
  const std::string gen = t.out("gen.npy"), text = t.out("text.npy"), samples = t.out("samples.npy");
  io::write_npy(gen, io::NpyArray::from_tensor(features));
  io::write_npy(text, io::NpyArray::from_tensor(features + 0.01));
  io::write_npy(samples, io::NpyArray::from_tensor(at::stack({features, features + 1}, 1)));
  const CliResult m = run_cli({"metrics", "--generated", gen, "--real", gen, "--text", text, "--draws", "4", "--json"});
  ASSERT_EQ(m.code, 0) << m.err;
  const json mj = json::parse(m.out);
  EXPECT_NEAR(mj.at("metrics").at("fid").at("mean").get<double>(), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(mj.at("metrics").at("r_precision_top1").at("mean").get<double>(), 1.0);  // each text sits on its motion
  EXPECT_EQ(mj.at("metrics").at("fid").at("replications"), 4);
  const CliResult table = run_cli({"metrics", "--generated", samples});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("MultiModality"), std::string::npos) << table.out;
  EXPECT_EQ(table.out.find("FID"), std::string::npos) << table.out;  // no --real: no FID
  expect_one_line_error(run_cli({"metrics", "--generated", gen, "--text", samples}), 5, "--text must be [N, D]");
  expect_one_line_error(run_cli({"metrics", "--generated", gen, "--text", t.out("nope.npy")}), 6, "nope.npy");
  expect_one_line_error(run_cli({"metrics", "--real", gen}), 2, "generated");
  expect_one_line_error(run_cli({"metrics", "--generated", gen, "--batch-size", "4", "--top-k", "5"}), 2, "--top-k");
}

// c10d groups on localhost (training/distributed.h, `launch`): a group of two sums exactly; bad
// places, a rendezvous nobody joins and a worker that dies end in clear errors, not hangs.
TEST(Cli, LaunchedWorkersFormOneGroupAndAFailureStopsThem) {
  const CliResult ok = run_cli({"launch", "--nproc-per-node", "2", "--master", "127.0.0.1:29571", "--", "bench", "allreduce", "--mb", "1",
                                "--repeats", "2"});
  ASSERT_EQ(ok.code, 0) << ok.err;
  const json line = json::parse(ok.out);
  EXPECT_EQ(line.at("world_size"), 2);
  EXPECT_EQ(line.at("sum_exact"), true);

  expect_one_line_error(run_cli({"launch", "--", "bench", "allreduce"}), 2, "--nproc-per-node is required");
  expect_one_line_error(run_cli({"launch", "--nproc-per-node", "2"}), 2, "which command");
  expect_one_line_error(run_cli({"launch", "--nproc-per-node", "2", "--master", "nohost", "--", "bench", "allreduce"}), 2, "HOST:PORT");
  expect_one_line_error(run_cli({"launch", "--nproc-per-node", "2", "--nnodes", "2", "--node-rank", "2", "--", "bench", "allreduce"}), 2,
                        "--node-rank 2");
  expect_one_line_error(run_cli({"bench", "allreduce"}, "RANK=2 WORLD_SIZE=2"), 2, "RANK='2'");
  expect_one_line_error(run_cli({"bench", "allreduce"}, "WORLD_SIZE=2 INTERACT2AR_DIST_TIMEOUT_S=-1"), 2, "INTERACT2AR_DIST_TIMEOUT_S");

  // Nobody joins rank 0: an error naming the rendezvous within a few timeouts.
  auto start = std::chrono::steady_clock::now();
  expect_one_line_error(run_cli({"bench", "allreduce"}, "WORLD_SIZE=2 RANK=0 MASTER_PORT=29572 INTERACT2AR_DIST_TIMEOUT_S=1"), 6,
                        "rank 0 of 2");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);

  // A worker killed mid-run: launch stops the other and exits as the killed one did.
  const std::string exe = quote(INTERACT2AR_EXE);
  std::string output;
  start = std::chrono::steady_clock::now();
  const int launched = testing::run_shell(
      // (procps's pkill may be absent: the newest child from /proc)
      "newest_child() { P=$1; for s in /proc/[0-9]*/stat; do set -- $(cat $s 2>/dev/null); "
      "[ \"$4\" = \"$P\" ] && echo $1; done | sort -n | tail -n 1; }; "
      "cd " + quote(SOURCE_DIR) + " && { " + exe + " launch --nproc-per-node 2 --master 127.0.0.1:29573 -- bench allreduce --mb 1 "
      "--repeats 1000000 & L=$!; sleep 4; kill -9 $(newest_child $L); wait $L; echo \"launch exit $?\"; } 2>&1",
      output);
  EXPECT_EQ(launched, 0) << output;
  EXPECT_NE(output.find("was killed by signal 9; stopping the other workers"), std::string::npos) << output;
  EXPECT_NE(output.find("launch exit 137"), std::string::npos) << output;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);

  // Without launch (as under srun), the survivor sees its peer gone and stops with an error.
  start = std::chrono::steady_clock::now();
  testing::run_shell("cd " + quote(SOURCE_DIR) + " && export WORLD_SIZE=2 MASTER_PORT=29574 INTERACT2AR_DIST_TIMEOUT_S=60; { RANK=0 " + exe +
                         " bench allreduce --mb 1 --repeats 1000000 & Z=$!; RANK=1 " + exe +
                         " bench allreduce --mb 1 --repeats 1000000 & O=$!; sleep 4; kill -9 $O; wait $Z; echo \"rank 0 exit $?\"; } 2>&1",
                     output);
  EXPECT_NE(output.find("rank 0 of 2, all-reduce"), std::string::npos) << output;
  EXPECT_NE(output.find("rank 0 exit 6"), std::string::npos) << output;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
}

}  // namespace
}  // namespace interact2ar
