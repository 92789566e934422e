// Loading a trained model from an arbitrary file, as generate, evaluate and stream do (seed: a
// tiny checkpoint trained at start-up). A checkpoint is a torch archive (a zip with a pickle);
// the toolkit must refuse a damaged one with its own error naming the file.
#include "fuzz_util.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/experiment.h"
#include "interact2ar/job.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/synth/dataset.h"
#include "interact2ar/text/glove.h"

namespace {

namespace fs = std::filesystem;
using namespace interact2ar;

// A two-step training of the smallest model on a six-sequence dataset.
std::string tiny_checkpoint() {
  const fs::path dir = fuzz::scratch_dir() / "train";
  synth::SynthDatasetOptions data;
  data.out = dir / "data";
  data.preset = "custom";
  data.sequences = 6;
  synth::write_synthetic_interx(data);
  fuzz::write_bytes(dir / "wink.json", R"({"dimensions":2,"words":["two","people"],"vectors":{"two":[0.5,1,1.1,0],"people":[2,3,3.6,1]}})");
  text::convert_wink_embeddings(dir / "wink.json", dir / "glove.bin");
  const nlohmann::json experiment = {
      {"name", "tiny"}, {"seed", 1}, {"job", "train"},
      {"data", {{"root", data.out.string()}, {"cache", false}, {"min_frames", 4}}},
      {"model", {{"text_encoder", {{"type", "text_encoder.glove_transformer"}, {"cache", (dir / "glove.bin").string()}, {"width", 8}, {"heads", 1},
                                   {"ff", 8}, {"layers", 1}, {"pooled_dims", 4}}},
                 {"denoiser", {{"type", "denoiser.intergen"}, {"condition_dims", 4}, {"blocks", 1}, {"heads", 1}, {"latent", 8}, {"ff", 8}}}}},
      {"training", {{"steps", 2}, {"batch_size", 2}, {"crop_frames", 8}}}};
  fuzz::write_bytes(dir / "tiny.json", experiment.dump());
  ExperimentRunOptions o;
  o.output_dir = (dir / "run").string();
  (void)run_experiment(dir / "tiny.json", fuzz::registry(), o);
  return fuzz::read_bytes(dir / "run" / "checkpoint.pt");
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)fuzz::registry();
  if (!fuzz::seed_dir().empty()) fuzz::write_seed("seed-0", tiny_checkpoint());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fs::path file = fuzz::scratch_dir() / "checkpoint.pt";
  fuzz::write_bytes(file, std::string(reinterpret_cast<const char*>(data), size));
  fuzz::expect_clean_outcome([&] { (void)load_trained_model(file, fuzz::registry()); });
  return 0;
}
