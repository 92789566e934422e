// The browser viewer: what the page carries (read back with a decoder of the test's own), and the
// page itself run in headless Chromium (skipped, saying why, where Chromium or three.js is absent).
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cstdlib>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "../framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/statistics.h"
#include "interact2ar/render/viewer.h"

namespace interact2ar::render {
namespace {

using testing::TempDir;

// Two people walking towards each other, arms swinging, so that frames differ.
motion::MotionClip approaching_people(int64_t T) {
  at::Tensor aa = at::zeros({T, 2, 52, 3});
  const at::Tensor phase = at::linspace(0, 6.28f, T);
  aa.select(1, 1).select(1, 0).select(1, 1).fill_(3.14159f);               // P2 faces P1
  aa.select(1, 0).select(1, 16).select(1, 2).copy_(at::sin(phase) - 1.2);  // left shoulder
  aa.select(1, 1).select(1, 17).select(1, 2).copy_(1.2 - at::sin(phase));  // right shoulder
  const at::Tensor r6 = motion::axis_angle_to_rot6d(aa);
  at::Tensor trans = at::zeros({T, 2, 3});
  trans.select(-1, 1).fill_(1.0f);
  trans.select(1, 0).select(-1, 2).copy_(at::linspace(-1.5, -0.4, T));
  trans.select(1, 1).select(-1, 2).copy_(at::linspace(1.5, 0.4, T));
  motion::MotionClip clip;
  clip.motion = motion::assemble(trans, r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
  clip.texts = {"two people walk towards each other </script> @VIEWER_JS@"};
  return clip;
}

// The page's data block, parsed.
nlohmann::json page_data(const std::string& page) {
  const std::string open = "<script type=\"application/json\" id=\"viewer-data\">";
  const size_t begin = page.find(open);
  EXPECT_NE(begin, std::string::npos);
  const size_t end = page.find("</script>", begin);
  return nlohmann::json::parse(page.substr(begin + open.size(), end - begin - open.size()));
}

std::vector<float> decode_floats(const std::string& text) {
  std::vector<uint8_t> bytes;
  uint32_t bits = 0;
  int count = 0;
  for (char c : text) {
    int v = -1;
    if (c >= 'A' && c <= 'Z') v = c - 'A';
    if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
    if (c >= '0' && c <= '9') v = c - '0' + 52;
    if (c == '+') v = 62;
    if (c == '/') v = 63;
    if (v < 0) continue;  // '=' padding
    bits = (bits << 6) | static_cast<uint32_t>(v);
    if ((count += 6) >= 8) {
      count -= 8;
      bytes.push_back(static_cast<uint8_t>((bits >> count) & 0xFF));
    }
  }
  std::vector<float> out(bytes.size() / 4);
  std::memcpy(out.data(), bytes.data(), out.size() * 4);
  return out;
}

bool three_here(std::string& why) { return viewer_available(&why); }

TEST(Viewer, ThePageCarriesTheJointsTheTimelineAndTheClosestDistance) {
  std::string why;
  if (!three_here(why)) GTEST_SKIP() << why;
  const motion::MotionClip clip = approaching_people(20);
  ViewerPanel panel = viewer_panel(clip, "sample-0");
  panel.segments = {{"walk", 0, 12}, {"stop", 12, 8}};
  panel.seams = {10};
  const std::string page = viewer_html({panel, viewer_panel(clip, "again")}, "a <title>");
  EXPECT_NE(page.find("<title>a &lt;title&gt;</title>"), std::string::npos);
  // Nothing from the network: no script or link fetched, every module inlined as a data: URL.
  EXPECT_EQ(page.find(" src="), std::string::npos);
  EXPECT_EQ(page.find("<link"), std::string::npos);
  const size_t map = page.find("<script type=\"importmap\">") + 25;
  for (const auto& [name, url] : nlohmann::json::parse(page.substr(map, page.find("</script>", map) - map))["imports"].items()) {
    EXPECT_EQ(url.get<std::string>().rfind("data:text/javascript;base64,", 0), 0u) << name;
  }
  const nlohmann::json data = page_data(page);  // the prompt's "</script>" did not end the block
  ASSERT_EQ(data["panels"].size(), 2u);
  const nlohmann::json& p0 = data["panels"][0];
  EXPECT_EQ(p0["frames"], 20);
  EXPECT_EQ(p0["persons"], 2);
  EXPECT_EQ(p0["seams"], nlohmann::json::array({10}));
  EXPECT_EQ(p0["segments"][1]["text"], "stop");
  const at::Tensor fk = motion::forward_kinematics(clip.motion.to(at::kDouble)).positions;  // [T, 2, 55, 3]
  const std::vector<float> positions = decode_floats(p0["positions"]);
  ASSERT_EQ(positions.size(), static_cast<size_t>(fk.numel()));
  EXPECT_TRUE(at::allclose(at::tensor(positions).view(fk.sizes()).to(at::kDouble), fk, 0, 1e-5));
  // The closest distance: frame 0 has the people 3 m apart (pelvises), the last 0.8 m.
  const std::vector<float> closest = decode_floats(p0["closest_m"]);
  ASSERT_EQ(closest.size(), 20u);
  EXPECT_GT(closest.front(), 2.0f);
  EXPECT_LT(closest.back(), closest.front());
  EXPECT_NEAR(closest.back(), motion::closest_distance_per_frame(fk)[19].item<double>(), 1e-6);
  // The second panel: one segment, the prompt, all frames.
  EXPECT_EQ(data["panels"][1]["segments"][0]["text"], clip.texts[0]);
  EXPECT_EQ(data["panels"][1]["segments"][0]["frames"], 20);
}

TEST(Viewer, APanelAtAnotherRateIsResampledToTheFirstsAndItsTimelineScaled) {
  std::string why;
  if (!three_here(why)) GTEST_SKIP() << why;
  ViewerPanel a = viewer_panel(approaching_people(31), "30 fps");
  a.fps = 30;
  ViewerPanel b = viewer_panel(approaching_people(16), "15 fps");
  b.fps = 15;
  b.seams = {8};
  const nlohmann::json data = page_data(viewer_html({a, b}, "rates"));
  EXPECT_EQ(data["panels"][1]["frames"], 31);
  EXPECT_EQ(data["panels"][1]["seams"], nlohmann::json::array({16}));
}

TEST(Viewer, WithoutThreeJsTheErrorSaysWhatToRun) {
  TempDir empty;
  const char* before = std::getenv("INTERACT2AR_NPM_CACHE");
  const std::string saved = before != nullptr ? before : "";
  setenv("INTERACT2AR_NPM_CACHE", empty.path().c_str(), 1);
  std::string why;
  EXPECT_FALSE(viewer_available(&why));
  EXPECT_NE(why.find("scripts/setup.sh"), std::string::npos) << why;
  try {
    write_viewer(empty.path() / "viewer.html", {viewer_panel(approaching_people(4), "x")}, "x");
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("three@"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(empty.path() / "viewer.html"));
  if (before != nullptr) {
    setenv("INTERACT2AR_NPM_CACHE", saved.c_str(), 1);
  } else {
    unsetenv("INTERACT2AR_NPM_CACHE");
  }
}

// Headless Chromium on the page's #selftest: WebGL by SwiftShader, as on a machine without a GPU.
nlohmann::json run_selftest(const std::filesystem::path& page, std::string& log) {
  const std::string command = "timeout 120 chromium --headless=new --no-sandbox --disable-dev-shm-usage --use-angle=swiftshader --enable-unsafe-swiftshader "
                              "--window-size=1024,700 --virtual-time-budget=3000 --dump-dom 'file://" +
                              page.string() + "#selftest' 2>/dev/null";
  const int status = testing::run_shell(command, log);
  EXPECT_EQ(status, 0) << command;
  const std::string open = "<pre id=\"selftest\">";
  const size_t begin = log.find(open);
  if (begin == std::string::npos) return nullptr;
  const size_t end = log.find("</pre>", begin);
  const std::string text = log.substr(begin + open.size(), end - begin - open.size());
  return text.empty() ? nlohmann::json() : nlohmann::json::parse(text);
}

TEST(Viewer, InHeadlessChromiumThePageDrawsStepsAndCountsFramesWithoutErrors) {
  std::string why;
  if (!three_here(why)) GTEST_SKIP() << why;
  if (!testing::on_path("chromium")) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  TempDir dir;
  const motion::MotionClip clip = approaching_people(45);
  ViewerPanel panel = viewer_panel(clip, "walk");
  panel.seams = {15, 30};
  write_viewer(dir.path() / "viewer.html", {panel}, "walk");
  std::string dom;
  const nlohmann::json result = run_selftest(dir.path() / "viewer.html", dom);
  ASSERT_TRUE(result.is_object()) << "the page did not finish its self-test:\n" << dom.substr(0, 2000);
  EXPECT_EQ(result["errors"], nlohmann::json::array()) << result.dump();
  EXPECT_EQ(result["frames"], 45);
  EXPECT_EQ(result["frame_count_text"].get<std::string>().rfind("45 frames", 0), 0u) << result.dump();
  EXPECT_EQ(result["frame_after_step"], 22);
  EXPECT_GT(result["luminance_variance"].get<double>(), 20.0) << "the canvas is blank";
  EXPECT_GT(result["changed_pixel_fraction"].get<double>(), 0.002) << "stepping the scrubber did not change the picture";
}

TEST(Viewer, InHeadlessChromiumABrokenScriptIsCaught) {
  // The self-test's own power: a page whose motion data is cut reports the error, not success.
  std::string why;
  if (!three_here(why)) GTEST_SKIP() << why;
  if (!testing::on_path("chromium")) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  TempDir dir;
  std::string page = viewer_html({viewer_panel(approaching_people(8), "x")}, "x");
  const size_t at = page.find("\"positions\":\"");
  ASSERT_NE(at, std::string::npos);
  page.replace(at, 13, "\"positions\":\"!!");  // not base64: atob throws before the self-test
  std::ofstream(dir.path() / "viewer.html") << page;
  std::string dom;
  const nlohmann::json result = run_selftest(dir.path() / "viewer.html", dom);
  EXPECT_FALSE(result.is_object()) << result.dump();
}

}  // namespace
}  // namespace interact2ar::render
