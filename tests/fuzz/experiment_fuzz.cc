// Experiment files end to end short of running: "extends" composition, --set overrides, sweep
// expansion and the validation of every run (each job's sections and every plugin's options,
// with the toolkit's plugins loaded), as `interact2ar run --dry-run` does.
//
// Input: parts separated by "\n#---\n": the experiment file, a file it may extend as
// "base.json", then one --set override per part.
#include "fuzz_util.h"
#include "interact2ar/experiment.h"
#include "interact2ar/job.h"
#include "interact2ar/plugin_registry.h"

namespace {

namespace fs = std::filesystem;
using namespace interact2ar;

const std::string kSeparator = "\n#---\n";

// The repository's experiments as seeds: each file, and the file it extends (when one) as base.json.
void write_seeds() {
  if (fuzz::seed_dir().empty()) return;
  int n = 0;
  for (const auto& entry : fs::recursive_directory_iterator(INTERACT2AR_SOURCE_DIR "/experiments")) {
    if (entry.path().extension() != ".json") continue;
    nlohmann::json doc = nlohmann::json::parse(fuzz::read_bytes(entry.path()), nullptr, false);
    if (!doc.is_object()) continue;
    std::string base;
    if (doc.contains("extends") && doc["extends"].is_string()) {
      base = fuzz::read_bytes(entry.path().parent_path() / doc["extends"].get<std::string>());
      doc["extends"] = "base.json";
    }
    std::string seed = doc.dump(2) + kSeparator + base;
    if (n % 3 == 0) seed += kSeparator + "seed=7" + kSeparator + "training.steps=2";
    fuzz::write_seed("seed-" + std::to_string(n++), seed);
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)fuzz::registry();
  write_seeds();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<std::string> parts = fuzz::split_parts(data, size, kSeparator);
  const fs::path dir = fuzz::scratch_dir() / "experiment";
  fuzz::write_bytes(dir / "experiment.json", parts[0]);
  fuzz::write_bytes(dir / "base.json", parts.size() > 1 ? parts[1] : "{}");
  fuzz::expect_clean_outcome([&] {
    ExperimentRunOptions o;
    for (size_t i = 2; i < parts.size(); ++i) o.overrides.push_back(Override::parse(parts[i]));
    o.dry_run = true;
    o.output_dir = (dir / "out").string();
    (void)run_experiment(dir / "experiment.json", fuzz::registry(), o);
  });
  return 0;
}
