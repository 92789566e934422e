// The BVH reader and the forward kinematics of what it read, on arbitrary text.
#include "fuzz_util.h"
#include "interact2ar/motion/bvh.h"

namespace {

// Two joints under a root with position channels, an End Site, two frames.
const char* const kSeed = R"(HIERARCHY
ROOT Pelvis
{
  OFFSET 0.0 0.9 0.0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0.0 0.1 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0.0 0.4 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0.0 0.1 0.0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0.0 0.9 0.0 0.0 0.0 0.0 10.0 0.0 0.0 0.0 5.0 0.0
0.1 0.9 0.0 5.0 0.0 0.0 12.0 0.0 0.0 0.0 6.0 -3.0
)";

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  interact2ar::fuzz::write_seed("seed.bvh", kSeed);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  interact2ar::fuzz::expect_clean_outcome([&] {
    const interact2ar::motion::BvhMotion bvh = interact2ar::motion::parse_bvh(text, "fuzz.bvh");
    (void)interact2ar::motion::bvh_positions(bvh);
  });
  return 0;
}
