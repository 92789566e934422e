// The .npz reader (libzip underneath, then the .npy parser) on arbitrary bytes.
#include "fuzz_util.h"
#include "interact2ar/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] { (void)interact2ar::io::parse_npz(bytes, "fuzz.npz"); });
  return 0;
}
