// The BVH reader and the forward kinematics of what it read, on arbitrary text.
#include "fuzz_util.h"
#include "interact2ar/motion/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] {
    const interact2ar::motion::BvhMotion bvh = interact2ar::motion::parse_bvh(text, "fuzz.bvh");
    (void)interact2ar::motion::bvh_positions(bvh);
  });
  return 0;
}
