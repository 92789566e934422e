// Renders: sizes, content, people drawn where FK puts them, and real mp4/gif/png files.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cstdio>

#include "../framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/render/stick_figure.h"

namespace interact2ar::render {
namespace {

using testing::TempDir;

// Two people in rest pose 1.2 m apart, P2 turned to face P1, standing on the floor.
motion::MotionClip two_people(int64_t T) {
  at::Tensor aa = at::zeros({T, 2, 52, 3});
  aa.select(1, 0).select(1, 0).select(1, 1).fill_(1.5708f);
  aa.select(1, 1).select(1, 0).select(1, 1).fill_(-1.5708f);
  const at::Tensor r6 = motion::axis_angle_to_rot6d(aa);
  at::Tensor trans = at::zeros({T, 2, 3});
  trans.select(1, 0).select(1, 0).fill_(-0.6f);
  trans.select(1, 1).select(1, 0).fill_(0.6f);
  trans.select(-1, 1).fill_(1.3f);
  trans.select(-1, 2).copy_(at::linspace(0, 0.3, T).view({T, 1}).expand({T, 2}));
  motion::MotionClip clip;
  clip.motion = motion::assemble(trans, r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
  clip.texts = {"two people stand facing each other"};
  return clip;
}

std::array<int, 3> pixel(const std::vector<uint8_t>& rgb, int width, int x, int y) {
  const size_t i = (static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

// Whether a pixel of `color` lies within `radius` pixels of (u, v).
bool color_near(const std::vector<uint8_t>& rgb, int width, int height, double u, double v, std::array<double, 3> color,
                int radius = 3) {
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const int x = static_cast<int>(u) + dx, y = static_cast<int>(v) + dy;
      if (x < 0 || y < 0 || x >= width || y >= height) continue;
      const auto p = pixel(rgb, width, x, y);
      bool same = true;
      for (int c = 0; c < 3; ++c) same = same && std::abs(p[static_cast<size_t>(c)] - color[static_cast<size_t>(c)] * 255) < 30;
      if (same) return true;
    }
  }
  return false;
}

TEST(Render, PeopleAreDrawnWhereForwardKinematicsPutsThemInTheirColours) {
  const motion::MotionClip clip = two_people(10);
  const at::Tensor joints = motion::forward_kinematics(clip.motion.to(at::kDouble)).positions;
  RenderOptions o;
  o.width = 320;
  o.height = 240;
  const Camera cam = fit_camera(joints, o.width, o.height);
  const std::vector<uint8_t> rgb = render_frame_rgb(joints[5], cam, o, 5, 10, 30);
  ASSERT_EQ(rgb.size(), 320u * 240u * 3u);
  for (int64_t p = 0; p < 2; ++p) {
    for (int64_t j : {0, 15, 20, 21, 7, 8}) {  // pelvis, head, wrists, ankles
      const at::Tensor q = joints[5][p][j].contiguous();
      double u, v;
      ASSERT_TRUE(cam.project(q.data_ptr<double>(), &u, &v));
      EXPECT_TRUE(u > 0 && u < 320 && v > 0 && v < 240) << "joint " << j << " outside the image";
      EXPECT_TRUE(color_near(rgb, 320, 240, u, v, person_color(p))) << "person " << p << " joint " << j;
    }
  }
  // P1 is left of P2 in the picture (camera in front-left) and both differ from the background.
  double u1, v1, u2, v2;
  ASSERT_TRUE(cam.project(joints[5][0][0].contiguous().data_ptr<double>(), &u1, &v1));
  ASSERT_TRUE(cam.project(joints[5][1][0].contiguous().data_ptr<double>(), &u2, &v2));
  EXPECT_LT(u1, u2);
  EXPECT_FALSE(color_near(rgb, 320, 240, 5, 120, person_color(0), 2));
}

TEST(Render, CameraKeepsEveryJointOfTheClipInView) {
  motion::MotionClip clip = two_people(30);
  clip.motion.select(1, 1).select(-1, 2).add_(at::linspace(0, 3, 30).view({30}));  // P2 walks 3 m away
  const at::Tensor joints = motion::forward_kinematics(clip.motion.to(at::kDouble)).positions.contiguous();
  const Camera cam = fit_camera(joints, 320, 240);
  const double* p = joints.data_ptr<double>();
  for (int64_t i = 0; i < joints.numel() / 3; ++i) {
    double u, v;
    ASSERT_TRUE(cam.project(p + 3 * i, &u, &v));
    ASSERT_TRUE(u >= 0 && u <= 320 && v >= 0 && v <= 240) << u << " " << v;
  }
}

TEST(Render, WritesMp4GifAndContactSheetFiles) {
  TempDir dir;
  const motion::MotionClip clip = two_people(12);
  RenderOptions o;
  o.width = 160;
  o.height = 120;
  render_clip(clip, dir.path() / "clip.mp4", o);
  render_clip(clip, dir.path() / "clip.gif", o);
  render_clip(clip, dir.path() / "sheet.png", o);
  for (const char* name : {"clip.mp4", "clip.gif", "sheet.png"}) {
    EXPECT_GT(std::filesystem::file_size(dir.path() / name), 500u) << name;
  }
  const std::string probe = "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,width,height "
                            "-of csv=p=0 '" + (dir.path() / "clip.mp4").string() + "'";
  FILE* pipe = popen(probe.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buf[128] = {0};
  ASSERT_NE(std::fgets(buf, sizeof buf, pipe), nullptr);
  pclose(pipe);
  EXPECT_EQ(std::string(buf), "160,120,12\n");
  // No temporary files left behind.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 3);
  EXPECT_THROW(render_clip(clip, dir.path() / "clip.avi", o), UsageError);
}

}  // namespace
}  // namespace interact2ar::render
