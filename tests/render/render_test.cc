// Renders: sizes, content, people drawn where FK puts them, and real mp4/gif/png files.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>
#include <cstdio>

#include "../framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/render/bar_chart.h"
#include "interact2ar/render/line_plot.h"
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

// How much of colour c a pixel shows over the white background (antialiased lines blend with
// it): the same fraction a in every channel, p = 255 (1 - a) + 255 c a; -1 when the channels
// disagree (another colour, a grey grid line, a blend of two lines).
double coverage(const std::array<int, 3>& p, const std::array<double, 3>& c) {
  double a = -1;
  for (int i = 0; i < 3; ++i) {
    const double span = 255 * (1 - c[i]);
    if (span < 20) {
      if (std::abs(p[i] - 255 * c[i]) > 12) return -1;
      continue;
    }
    const double ai = (255 - p[i]) / span;
    if (a >= 0 && std::abs(ai - a) > 0.12) return -1;
    a = a < 0 ? ai : a;
  }
  return a;
}

// Rows (top to bottom) where series k's colour covers at least half a pixel in the plot area
// (left of the legend column).
std::vector<int> rows_of(const std::vector<uint8_t>& rgb, const LinePlotOptions& o, size_t k) {
  const auto c = series_color(k);
  std::vector<int> rows;
  for (int y = 31; y < o.height - 41; ++y) {
    for (int x = 62; x < o.width - 202; ++x) {
      if (coverage(pixel(rgb, o.width, x, y), c) >= 0.5) {
        rows.push_back(y);
        break;
      }
    }
  }
  return rows;
}

// Loss curves: every series in its colour on a log axis (a falling curve falls across the whole
// height; a flat one stays on one level, 1.5 of the 4 decades below the top), gaps where a value
// cannot be drawn, a PNG only once there is a curve.
TEST(LinePlot, SeriesOnALogAxisInTheirColours) {
  LinePlotOptions o;
  PlotSeries total{"total", {}}, flat{"flat term", {}}, broken{"zero term", {}};
  for (int s = 1; s <= 49; ++s) {
    total.points.emplace_back(s, std::pow(10.0, -4.0 * (s - 1) / 48.0));  // 1 .. 1e-4, a straight line on the log axis
    flat.points.emplace_back(s, std::pow(10.0, -1.5));  // off the decade grid lines
    broken.points.emplace_back(s, s % 2 ? 0.0 : 0.1);
  }
  const std::vector<uint8_t> rgb = plot_log_lines_rgb({total, flat, broken}, o);
  ASSERT_EQ(rgb.size(), static_cast<size_t>(o.width * o.height * 3));
  const std::vector<int> rows_total = rows_of(rgb, o, 0), rows_flat = rows_of(rgb, o, 1);
  ASSERT_FALSE(rows_total.empty());
  ASSERT_FALSE(rows_flat.empty());
  const double top = 30, bottom = o.height - 40;
  EXPECT_LE(rows_flat.back() - rows_flat.front(), 2);
  EXPECT_NEAR(rows_flat.front(), top + (bottom - top) * 1.5 / 4, 2);
  EXPECT_LT(rows_total.front(), top + 6);
  EXPECT_GT(rows_total.back(), bottom - 6);
  // Every other value of the third series is 0: no two drawable neighbours, so no line.
  EXPECT_TRUE(rows_of(rgb, o, 2).empty());

  TempDir dir;
  write_log_line_plot({PlotSeries{"total", {{1, 0.5}}}}, o, dir.path() / "one.png");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "one.png"));  // one point: no curve yet
  write_log_line_plot({total, flat}, o, dir.path() / "curves.png");
  EXPECT_GT(std::filesystem::file_size(dir.path() / "curves.png"), 1000u);
}

// Bars: each value's bar in its series' colour, as tall as the value on a linear axis from 0 (the
// tallest near the top, half a value half as tall), no bar where a value is missing; a series
// without one value per category is refused.
TEST(BarChart, BarsStandAsTallAsTheirValues) {
  const std::vector<std::string> actions = {"Hug", "Handshake", "Push"};
  const std::vector<BarSeries> series = {{"data", {0.4, 0.2, 0.6}}, {"model", {0.2, NAN, 0.3}}};
  BarChartOptions o;
  o.title = "mean joint speed";
  o.unit = "m/s";
  const std::vector<uint8_t> rgb = plot_bars_rgb(actions, series, o);
  const int width = bar_chart_width(actions.size(), series.size());
  ASSERT_EQ(rgb.size(), static_cast<size_t>(width * o.height * 3));
  const BarLayout l = bar_layout(series, o);
  // The height, in pixels, of series k's colour in the middle column of its bar in group i.
  auto bar_height = [&](size_t i, size_t k) {
    const int x = static_cast<int>(l.bar_left(i, k) + l.bar_width / 2);
    int n = 0;
    for (int y = 0; y < o.height; ++y) n += coverage(pixel(rgb, width, x, y), series_color(k)) >= 0.5;
    return n;
  };
  const double full = l.bottom - l.bar_top(0.6);
  EXPECT_NEAR(bar_height(2, 0), full, 2);
  EXPECT_NEAR(bar_height(0, 0), full * 0.4 / 0.6, 2);
  EXPECT_NEAR(bar_height(2, 1), full / 2, 2);
  EXPECT_EQ(bar_height(1, 1), 0);
  EXPECT_LT(l.bar_top(0.6), l.top + 0.06 * (l.bottom - l.top));
  EXPECT_THROW(plot_bars_rgb(actions, {{"short", {1.0}}}, o), DataError);
  TempDir dir;
  write_bar_chart(actions, series, o, dir.path() / "bars.png");
  EXPECT_GT(std::filesystem::file_size(dir.path() / "bars.png"), 1000u);
}

}  // namespace
}  // namespace interact2ar::render
