// postprocess.foot_contact_ceres, loaded from its plugin library, on ground-truth synthetic
// sequences with injected foot skating and floor penetration: both drop by at least 80% while
// the joints stay within a few centimetres of the clean motion; what it must not touch stays
// bit-identical; a clean motion barely moves; options and inputs are checked.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>

#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/quality.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/synth/actions.h"

namespace interact2ar {
namespace {

constexpr double kFps = 30.0;

PluginRegistry& registry() {
  // Libraries stay loaded for the whole process: objects made by a plugin must not outlive it.
  static PluginRegistry* r = [] {
    auto* reg = new PluginRegistry;
    reg->load_library(POSTPROCESS_FOOT_CONTACT_CERES_PLUGIN);
    return reg;
  }();
  return *r;
}

std::unique_ptr<Postprocess> make(nlohmann::json config = nlohmann::json::object()) {
  config["type"] = "postprocess.foot_contact_ceres";
  return registry().create_as<Postprocess>(config, "/postprocess/0");
}

at::Tensor clean_motion(int64_t action, uint64_t seed) {
  static const synth::Rig rig;
  const synth::SynthSequence s = synth::choreograph(rig, action, seed, kFps);
  return synth::poses_to_motion({s.people[0], s.people[1]});  // [T, 2, 315]
}

at::Tensor positions(const at::Tensor& motion) { return motion::forward_kinematics(motion.to(at::kDouble)).positions; }

// Skating: a horizontal wobble of the root (3 cm, 2 Hz) slides planted feet; penetration: the
// root sinks 4 cm over the middle half of the clip.
at::Tensor corrupt(const at::Tensor& clean) {
  at::Tensor x = clean.clone();
  const int64_t T = x.size(0);
  at::Tensor r = motion::translation(x);
  for (int64_t t = 0; t < T; ++t) {
    const double s = static_cast<double>(t) / kFps;
    const double u = static_cast<double>(t) / static_cast<double>(T - 1);
    const double sink = 0.04 * std::pow(std::sin(M_PI * u), 2.0) * (u > 0.25 && u < 0.75 ? 1.0 : 0.5);
    r[t].select(1, 0).add_(0.03 * std::sin(2 * M_PI * 2.0 * s));
    r[t].select(1, 2).add_(0.03 * std::cos(2 * M_PI * 2.0 * s));
    r[t].select(1, 1).sub_(sink);
  }
  return x;
}

void expect_repairs(int64_t action, uint64_t seed, bool give_contacts, const nlohmann::json& options = nlohmann::json::object()) {
  SCOPED_TRACE("action " + std::to_string(action) + ", seed " + std::to_string(seed) + (give_contacts ? ", contacts given" : ", contacts detected"));
  const at::Tensor clean = clean_motion(action, seed), noisy = corrupt(clean);
  const at::Tensor pc = positions(clean), pn = positions(noisy);
  const at::Tensor contacts = motion::detect_foot_contacts(pc, kFps, {});
  ASSERT_GT(contacts.to(at::kDouble).mean().item<double>(), 0.2) << "the clean motion should stand on its feet";
  const PostprocessResult out = make(options)->apply(noisy, kFps, give_contacts ? contacts : at::Tensor());
  ASSERT_TRUE(out.motion.sizes().equals(noisy.sizes()));
  const at::Tensor pr = positions(out.motion);
  const motion::QualityReport before = motion::measure_quality(pn, contacts, kFps), after = motion::measure_quality(pr, contacts, kFps),
                              truth = motion::measure_quality(pc, contacts, kFps);
  // The corruption is real: skating well above the clean motion's, feet below the floor.
  ASSERT_GT(before.foot_skating, truth.foot_skating + 0.2);
  ASSERT_GT(before.penetration_mean, 0.005);
  EXPECT_LE(after.foot_skating - truth.foot_skating, 0.2 * (before.foot_skating - truth.foot_skating))
      << "skating " << before.foot_skating << " -> " << after.foot_skating << " m/s (clean " << truth.foot_skating << ")";
  EXPECT_LE(after.penetration_mean, 0.2 * before.penetration_mean) << before.penetration_mean << " -> " << after.penetration_mean;
  EXPECT_LE(after.penetration_max, 0.2 * before.penetration_max) << before.penetration_max << " -> " << after.penetration_max;
  const double to_clean = motion::mean_joint_displacement(pr, pc);
  EXPECT_LT(to_clean, 0.04) << "mean distance to the clean joints, m";
  // The report says the same as an independent measurement.
  EXPECT_NEAR(out.report.at("after").at("foot_skating_m_per_s").get<double>(), after.foot_skating, 1e-6);
  EXPECT_NEAR(out.report.at("mean_joint_displacement_m").get<double>(), motion::mean_joint_displacement(pr, pn), 1e-6);
  EXPECT_EQ(out.report.at("contacts"), give_contacts ? "given" : "detected");
}

TEST(FootContactCeres, RemovesInjectedSkatingAndPenetrationOnGroundTruth) {
  expect_repairs(1, 3, true);    // Handshake: approach, then stand
  expect_repairs(13, 5, true);   // Walk towards: long walks
  // Dance, contacts detected on the corrupted motion: its feet slide at about 0.4 m/s, above the
  // default speed threshold (0.25 m/s, for the milder skating of generated motion), so the
  // threshold is raised as a user would.
  expect_repairs(21, 2, false, {{"contacts", {{"speed", 0.6}}}});
}

// Skating of the size generated motion shows (0.1-0.3 m/s): the root circles on the floor at
// 1 Hz around where it was, radius speed / 2 pi, so every planted foot slides at `speed` m/s.
at::Tensor inject_skating(const at::Tensor& clean, double speed) {
  at::Tensor x = clean.clone();
  at::Tensor r = motion::translation(x);
  const double radius = speed / (2 * M_PI);
  for (int64_t t = 0; t < x.size(0); ++t) {
    const double phase = 2 * M_PI * static_cast<double>(t) / kFps;
    r[t].select(1, 0).add_(radius * std::cos(phase));
    r[t].select(1, 2).add_(radius * std::sin(phase));
  }
  return x;
}

// The feet the clean synthetic motion plants (it holds a stance foot still on the floor): low
// and slower than 5 cm/s. Stricter than any detector's threshold, and taken on the clean motion,
// so the skating below is measured where the feet truly stand, not where a detector looked.
at::Tensor true_contacts(const at::Tensor& clean_positions) {
  motion::ContactOptions strict;
  strict.speed = 0.05;
  strict.release_margin = 0;
  strict.min_frames = 1;
  strict.relative_speed = 0;
  return motion::detect_foot_contacts(clean_positions, kFps, strict);
}

// With contacts detected on the skating motion (the defaults, nothing raised): skating on the
// true contacts falls by at least 80%, the joints stay within 5 cm of the clean motion and the
// jerk does not rise above the skating input's.
TEST(FootContactCeres, DetectedContactsCatchTheSkatingOfGeneratedMotion) {
  const std::vector<std::pair<int64_t, uint64_t>> clips = {{1, 3}, {13, 5}, {21, 2}, {29, 4}};  // Handshake, Walk towards, Dance, Chat
  for (const auto& [action, seed] : clips) {
    const at::Tensor clean = clean_motion(action, seed), pc = positions(clean), truth = true_contacts(pc);
    ASSERT_GT(truth.to(at::kDouble).mean().item<double>(), 0.2) << "action " << action << " should stand on its feet";
    for (double speed : {0.1, 0.2, 0.3}) {
      SCOPED_TRACE("action " + std::to_string(action) + ", skating " + std::to_string(speed) + " m/s");
      const at::Tensor noisy = inject_skating(clean, speed), pn = positions(noisy);
      const PostprocessResult out = make()->apply(noisy, kFps, at::Tensor());
      const at::Tensor pr = positions(out.motion);
      const motion::QualityReport before = motion::measure_quality(pn, truth, kFps), after = motion::measure_quality(pr, truth, kFps);
      ASSERT_NEAR(before.foot_skating, speed, 0.02);
      EXPECT_LE(after.foot_skating, 0.2 * before.foot_skating) << "skating on true contacts " << before.foot_skating << " -> " << after.foot_skating;
      EXPECT_LT(motion::mean_joint_displacement(pr, pc), 0.05) << "mean distance to the clean joints, m";
      EXPECT_LE(after.jerk, before.jerk) << "jerk " << before.jerk << " -> " << after.jerk << " m/s^3";
    }
  }
}

TEST(FootContactCeres, TouchesOnlyRootTranslationAndLegRotations) {
  const at::Tensor noisy = corrupt(clean_motion(7, 1));
  const at::Tensor out = make()->apply(noisy, kFps, at::Tensor()).motion;
  // Root orientation, upper body, foot (joints 10, 11) and hands: bit-identical.
  EXPECT_TRUE(at::equal(motion::root_6d(out), motion::root_6d(noisy)));
  EXPECT_TRUE(at::equal(motion::hands_6d(out), motion::hands_6d(noisy)));
  const std::vector<int64_t> legs = {1, 2, 4, 5, 7, 8};
  for (int64_t j = 1; j <= 21; ++j) {
    const bool leg = std::find(legs.begin(), legs.end(), j) != legs.end();
    if (!leg) {
      EXPECT_TRUE(at::equal(motion::body_6d(out).select(2, j - 1), motion::body_6d(noisy).select(2, j - 1))) << "joint " << j;
    }
  }
  EXPECT_FALSE(at::equal(motion::translation(out), motion::translation(noisy)));
}

TEST(FootContactCeres, LeavesACleanMotionAlmostAlone) {
  const at::Tensor clean = clean_motion(29, 4);  // Chat: standing
  const PostprocessResult out = make()->apply(clean, kFps, at::Tensor());
  EXPECT_LT(out.report.at("mean_joint_displacement_m").get<double>(), 0.005);
}

TEST(FootContactCeres, HandlesAnyNumberOfPeople) {
  const at::Tensor two = corrupt(clean_motion(1, 3));
  const at::Tensor three = at::cat({two, two.narrow(1, 0, 1)}, 1);
  const PostprocessResult out = make()->apply(three, kFps, at::Tensor());
  ASSERT_EQ(out.motion.size(1), 3);
  EXPECT_EQ(out.report.at("people").size(), 3u);
  // Person 3 is a copy of person 1 and is solved the same way.
  EXPECT_TRUE(at::allclose(out.motion.select(1, 2), out.motion.select(1, 0), 1e-5, 1e-6));
}

TEST(FootContactCeres, RejectsBadOptionsAndInputs) {
  EXPECT_THROW(make({{"contact_weight", -1.0}}), ConfigError);
  EXPECT_THROW(make({{"max_iterations", 0}}), ConfigError);
  EXPECT_THROW(make({{"smoothing", 1.0}}), ConfigError);               // unknown key
  EXPECT_THROW(make({{"contacts", {{"speeed", 0.1}}}}), ConfigError);  // unknown nested key
  try {
    make({{"contacts", {{"toe_height", -0.1}}}});
    FAIL() << "negative toe_height accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/postprocess/0/contacts/toe_height"), std::string::npos) << e.what();
  }
  auto step = make();
  EXPECT_THROW(step->apply(at::zeros({10, 2, 300}), kFps, at::Tensor()), DataError);
  EXPECT_THROW(step->apply(at::zeros({10, 2, 315}), 0.0, at::Tensor()), DataError);
  EXPECT_THROW(step->apply(clean_motion(1, 3), kFps, at::zeros({5, 2, 4}, at::kBool)), DataError);
}

TEST(PostprocessChain, BuildsFromJsonAndRunsInOrder) {
  EXPECT_TRUE(PostprocessChain::build(registry(), nullptr, "/postprocess").empty());
  EXPECT_THROW(PostprocessChain::build(registry(), {{"type", "postprocess.foot_contact_ceres"}}, "/postprocess"), ConfigError);
  EXPECT_THROW(PostprocessChain::build(registry(), nlohmann::json::array({{{"type", "postprocess.nope"}}}), "/postprocess"), Error);
  const PostprocessChain chain = PostprocessChain::build(
      registry(), nlohmann::json::array({{{"type", "postprocess.foot_contact_ceres"}}, {{"type", "postprocess.foot_contact_ceres"}}}), "/postprocess");
  ASSERT_EQ(chain.config().size(), 2u);
  EXPECT_EQ(chain.config()[0].at("max_iterations"), 30);
  const PostprocessResult r = chain.apply(corrupt(clean_motion(1, 3)), kFps);
  ASSERT_EQ(r.report.size(), 2u);
  EXPECT_EQ(r.report[1].at("type"), "postprocess.foot_contact_ceres");
  // The second pass starts from the first one's output: its "before" is the first's "after".
  EXPECT_NEAR(r.report[1].at("before").at("penetration_mean_m").get<double>(), r.report[0].at("after").at("penetration_mean_m").get<double>(), 1e-4);
}

TEST(PostprocessArgument, ReadsInlineJsonAndFiles) {
  EXPECT_EQ(read_postprocess_argument("[{\"type\": \"postprocess.foot_contact_ceres\"}]").size(), 1u);
  EXPECT_EQ(read_postprocess_argument("{\"type\": \"postprocess.foot_contact_ceres\"}").size(), 1u);
  EXPECT_EQ(read_postprocess_argument("{\"postprocess\": []}").size(), 0u);
  EXPECT_THROW(read_postprocess_argument("not json"), UsageError);
  EXPECT_THROW(read_postprocess_argument("{\"a\": 1}"), UsageError);
}

}  // namespace
}  // namespace interact2ar
