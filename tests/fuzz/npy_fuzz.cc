// The .npy parser on arbitrary bytes; what it reads must survive a write and a read back.
#include "fuzz_util.h"
#include "npy_seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::vector<std::string> seeds = interact2ar::fuzz::seed_npy_files();
  for (size_t i = 0; i < seeds.size(); ++i) interact2ar::fuzz::write_seed("seed-" + std::to_string(i) + ".npy", seeds[i]);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] {
    const interact2ar::io::NpyArray a = interact2ar::io::parse_npy(bytes, "fuzz.npy");
    (void)interact2ar::io::parse_npy(interact2ar::io::serialize_npy(a), "fuzz.npy (written back)");
  });
  return 0;
}
