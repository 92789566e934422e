// The .npz reader (libzip underneath, then the .npy parser) on arbitrary bytes.
#include "fuzz_util.h"
#include "npy_seeds.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  namespace fuzz = interact2ar::fuzz;
  if (fuzz::seed_dir().empty()) return 0;
  for (const bool compress : {false, true}) {
    const std::filesystem::path file = fuzz::scratch_dir() / (compress ? "deflated.npz" : "stored.npz");
    interact2ar::io::write_npz(file, fuzz::seed_archive(), compress);
    fuzz::write_seed(file.filename().string(), fuzz::read_bytes(file));
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] { (void)interact2ar::io::parse_npz(bytes, "fuzz.npz"); });
  return 0;
}
