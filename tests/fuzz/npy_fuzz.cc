// The .npy parser on arbitrary bytes (seeds: the arrays of the test data's P1.npz files).
#include "fuzz_util.h"
#include "interact2ar/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] {
    const interact2ar::io::NpyArray a = interact2ar::io::parse_npy(bytes, "fuzz.npy");
    // What was read must survive a write and a read back.
    (void)interact2ar::io::parse_npy(interact2ar::io::serialize_npy(a), "fuzz.npy (written back)");
  });
  return 0;
}
