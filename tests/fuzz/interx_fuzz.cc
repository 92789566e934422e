// The Inter-X reader (split lists, text files, per-person npz files, the processed-data cache)
// on a tiny synthetic dataset in which one file is replaced by the input. The input's first byte
// picks the file; the rest is its content.
#include <algorithm>

#include "fuzz_util.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/synth/dataset.h"

namespace {

namespace fs = std::filesystem;
using namespace interact2ar;

enum Target : uint8_t { kSplit, kText, kPerson, kCache, kTargets };

struct Dataset {
  fs::path root, cache_dir;
  std::string id;                 // the sequence whose files are replaced
  fs::path files[kTargets];
  std::string originals[kTargets];
};

data::InterXOptions options_for(const Dataset& d, bool cache) {
  data::InterXOptions o;
  o.root = d.root.string();
  o.splits = {"train"};
  o.use_cache = cache;
  o.cache_dir = d.cache_dir.string();
  o.min_frames = 4;
  return o;
}

const Dataset& dataset() {
  static const Dataset d = [] {
    Dataset d;
    d.root = fuzz::scratch_dir() / "interx";
    d.cache_dir = fuzz::scratch_dir() / "cache";
    synth::SynthDatasetOptions s;
    s.out = d.root;
    s.preset = "custom";
    s.sequences = 6;
    synth::write_synthetic_interx(s);
    const std::string split = fuzz::read_bytes(d.root / "splits" / "train.txt");
    d.id = split.substr(0, split.find('\n'));
    d.files[kSplit] = d.root / "splits" / "train.txt";
    d.files[kText] = d.root / "texts" / (d.id + ".txt");
    d.files[kPerson] = d.root / "motions" / d.id / "P1.npz";
    // The cache key holds the inputs' sizes and times: fixed times keep it stable across runs.
    for (const auto& entry : fs::recursive_directory_iterator(d.root)) {
      if (entry.is_regular_file()) fs::last_write_time(entry.path(), fs::file_time_type{});
    }
    (void)data::load_interx(options_for(d, true));
    for (const auto& entry : fs::directory_iterator(d.cache_dir)) {
      if (entry.path().extension() == ".cache") d.files[kCache] = entry.path();
    }
    for (int t = 0; t < kTargets; ++t) {
      d.originals[t] = fuzz::read_bytes(d.files[t]);
      fuzz::write_seed("seed-" + std::to_string(t), std::string(1, static_cast<char>(t)) + d.originals[t]);
    }
    return d;
  }();
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)dataset();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const Dataset& d = dataset();
  const int target = data[0] % kTargets;
  std::string content(reinterpret_cast<const char*>(data) + 1, size - 1);
  // A cache whose header (magic, version, key of the inputs) does not match is rebuilt unread:
  // the original header keeps mutated caches reaching the decoder.
  if (target == kCache && content.size() >= 16) content.replace(0, 16, d.originals[kCache].substr(0, 16));
  fuzz::write_bytes(d.files[target], content);
  if (target != kCache) fs::last_write_time(d.files[target], fs::file_time_type{});
  for (const std::string& problems : {"error", "skip"}) {
    data::InterXOptions o = options_for(d, target == kCache);
    o.on_problem = problems;
    fuzz::expect_clean_outcome([&] { (void)data::load_interx(o); });
  }
  fuzz::write_bytes(d.files[target], d.originals[target]);
  fs::last_write_time(d.files[target], fs::file_time_type{});
  return 0;
}
