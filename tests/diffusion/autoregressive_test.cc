// Autoregressive sampling (autoregressive.h) with a denoiser that records what it is given: the
// memory frames it sees are exactly the frames the strategy defines, taken from what was
// generated before (displaced where a disturbance says), and the text follows the schedule.
#include <torch/torch.h>

#include <gtest/gtest.h>

#include "interact2ar/autoregressive.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {
namespace {

constexpr int64_t kD = 315;

// Predicts x0 = 0.5 * x_t + 0.1 * (position in the window): arbitrary but deterministic, so the
// generated frames differ from each other and from one window to the next.
class RecordingDenoiser : public Denoiser {
 public:
  struct Call {
    at::Tensor memory, offsets, valid, x_t;
    int64_t batch = 0, frames = 0;
  };
  std::vector<Call> calls;

  at::Tensor forward(const DenoiserInput& in) override {
    calls.push_back({in.memory.defined() ? in.memory.clone() : at::Tensor(), in.memory_offsets.defined() ? in.memory_offsets.clone() : at::Tensor(),
                     in.memory_valid.defined() ? in.memory_valid.clone() : at::Tensor(), in.x_t.clone(), in.x_t.size(0), in.x_t.size(1)});
    const at::Tensor ramp = at::arange(in.x_t.size(1), at::kFloat).view({1, -1, 1, 1}) * 0.1;
    return in.x_t * 0.5 + ramp;
  }
  torch::nn::Module& module() override { return module_; }
  int64_t features() const override { return kD; }
  int64_t condition_dims() const override { return 4; }

 private:
  torch::nn::Module module_;
};

struct Fixture {
  PluginRegistry registry;
  RecordingDenoiser denoiser;
  std::vector<std::string> encoded;
  AutoregressiveModel model;
  Fixture() {
    registry.load_directory(PLUGIN_DIR);
    model.denoiser = &denoiser;
    model.encode = [this](const std::string& text) {
      encoded.push_back(text);
      return at::full({1, 4}, static_cast<float>(text.size()));
    };
    model.mean = at::linspace(-1, 1, kD);
    model.std = at::full({kD}, 2.0);
  }
  at::Tensor normalised(const at::Tensor& world) const { return (world - model.mean) / model.std; }
};

TEST(Autoregressive, MemoryIsExactlyTheStrategysFramesOfTheHistory) {
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(
      nlohmann::json{{"type", "memory.mixed"}, {"short_frames", 3}, {"long_frames", 6}, {"stride", 2}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 5;
  o.steps = 2;
  o.guidance = 2.0;  // two halves per call: both must carry the same memory
  o.samples = 2;
  std::vector<WindowRecord> records;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { records.push_back(r); };
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"two people hug", 23}}, {}, o, hooks);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{2, 23, 2, kD}));
  ASSERT_EQ(records.size(), 5u);  // 5 + 5 + 5 + 5 + 3
  EXPECT_EQ(records.back().frames, 3);
  ASSERT_EQ(f.denoiser.calls.size(), 10u);  // 2 DDIM steps per window
  const at::Tensor history = f.normalised(out);
  for (size_t k = 0; k < records.size(); ++k) {
    const int64_t start = static_cast<int64_t>(k) * 5;
    const std::vector<int64_t> expected = memory->frame_indices(start);
    EXPECT_EQ(records[k].memory_indices, expected);
    const RecordingDenoiser::Call& call = f.denoiser.calls[2 * k];
    ASSERT_EQ(call.batch, 4);
    ASSERT_TRUE(call.memory.defined());
    ASSERT_EQ(call.memory.size(1), static_cast<int64_t>(expected.size()));
    for (size_t m = 0; m < expected.size(); ++m) {
      const int64_t frame = expected[m];
      EXPECT_EQ(call.offsets[0][static_cast<int64_t>(m)].item<int64_t>(), frame - start);
      const bool valid = frame >= 0;
      for (int64_t b = 0; b < 4; ++b) {
        EXPECT_EQ(call.valid[b][static_cast<int64_t>(m)].item<bool>(), valid) << "window " << k << " frame " << frame;
        const at::Tensor seen = call.memory[b][static_cast<int64_t>(m)];
        const at::Tensor truth = valid ? history[b % 2][frame] : at::zeros_like(seen);
        EXPECT_TRUE(at::allclose(seen, truth, 1e-5, 1e-5)) << "window " << k << " frame " << frame << " sample " << b;
      }
    }
  }
  // Windows are not independent: with memory the second window's first call saw real frames.
  EXPECT_TRUE(f.denoiser.calls[2].valid.any().item<bool>());
}

TEST(Autoregressive, NoMemoryMeansNoPrefixAndTheSameWindowsEverywhere) {
  Fixture f;
  const auto none = f.registry.create_as<MemoryStrategy>(nlohmann::json("memory.none"), "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 1;
  o.guidance = 1.0;
  const at::Tensor out = sample_autoregressive(f.model, *none, {{"two people hug", 12}}, {}, o);
  ASSERT_EQ(out.size(1), 12);
  for (const auto& call : f.denoiser.calls) EXPECT_FALSE(call.memory.defined());
}

TEST(Autoregressive, TheScheduleSwitchesTheTextAtWindowBoundaries) {
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 4}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 1;
  std::vector<std::string> texts;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { texts.push_back(r.text); };
  // 6 frames of A then 6 of B: windows start at 0, 4, 8 -> A, A, B (the switch waits for a boundary).
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"A", 6}, {"B", 6}}, {}, o, hooks);
  EXPECT_EQ(out.size(1), 12);
  EXPECT_EQ(texts, (std::vector<std::string>{"A", "A", "B"}));
  EXPECT_EQ(f.encoded, (std::vector<std::string>{"A", "B"}));  // each text encoded once
}

TEST(Autoregressive, ADisturbanceDisplacesTheHistoryTheModelSees) {
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 4}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 1;
  std::vector<at::Tensor> seen;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { seen.push_back(r.memory.defined() ? r.memory.clone() : at::Tensor()); };
  // Person 1 moves 0.5 m along x and 0.25 m along z before the window at frame 8 (event at 6).
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"two people hug", 12}}, {{1, 6, 0.5, 0.25, 0.0}}, o, hooks);
  ASSERT_EQ(seen.size(), 3u);
  at::Tensor displaced = out.narrow(1, 4, 4).clone();  // frames 4..7, what window 2's memory holds
  displaced.select(2, 1).select(-1, 0).add_(0.5);
  displaced.select(2, 1).select(-1, 2).add_(0.25);
  EXPECT_TRUE(at::allclose(seen[2][0], f.normalised(displaced)[0], 1e-5, 1e-5));
  // Window 1 (start 4) saw the undisplaced frames 0..3; the output keeps what was generated.
  EXPECT_TRUE(at::allclose(seen[1][0], f.normalised(out.narrow(1, 0, 4))[0], 1e-5, 1e-5));
}

TEST(Autoregressive, ATurnRotatesAboutThePelvisAndKeepsItInPlace) {
  at::Tensor history = at::zeros({1, 3, 2, kD});
  // Identity root orientation in 6D: the first two columns of I.
  history.narrow(-1, 3, 6).copy_(at::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
  history.select(2, 0).select(1, 2).narrow(-1, 0, 3).copy_(at::tensor({1.f, 0.f, 2.f}));  // last frame of person 0
  history.select(2, 0).select(1, 0).narrow(-1, 0, 3).copy_(at::tensor({2.f, 0.f, 2.f}));  // 1 m along +x of it
  const at::Tensor before = history.clone();
  apply_disturbance(history, {0, 0, 0.0, 0.0, 90.0});
  // The last frame (the pivot) stays; the earlier one turns 90 degrees about y: +x -> -z.
  EXPECT_TRUE(at::allclose(history[0][2][0].narrow(0, 0, 3), before[0][2][0].narrow(0, 0, 3), 1e-5, 1e-5));
  EXPECT_TRUE(at::allclose(history[0][0][0].narrow(0, 0, 3), at::tensor({1.f, 0.f, 1.f}), 1e-5, 1e-5)) << history[0][0][0].narrow(0, 0, 3);
  EXPECT_TRUE(at::equal(history.select(2, 1), before.select(2, 1)));  // the other person is untouched
  // The root turns with it: R_y(90) has columns (0, 0, -1) and (0, 1, 0).
  EXPECT_TRUE(at::allclose(history[0][1][0].narrow(0, 3, 6), at::tensor({0.f, 0.f, -1.f, 0.f, 1.f, 0.f}), 1e-5, 1e-5))
      << history[0][1][0].narrow(0, 3, 6);
}

TEST(Autoregressive, APrefixIsContinuedFromAndNotReturned) {
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 1;
  o.prefix = at::randn({1, 7, 2, kD});
  std::vector<WindowRecord> records;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { records.push_back(r); };
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"a", 8}}, {}, o, hooks);
  ASSERT_EQ(out.size(1), 8);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].memory_indices, (std::vector<int64_t>{4, 5, 6}));  // the prefix's last frames
  EXPECT_TRUE(at::allclose(records[0].memory[0], f.normalised(o.prefix.narrow(1, 4, 3))[0], 1e-5, 1e-5));
  EXPECT_TRUE(records[0].memory_valid.all().item<bool>());
}

// A prefix of plausible poses (unit 6D rotations) placed anywhere in the room: [1, H, 2, 315].
at::Tensor placed_prefix(int64_t H) {
  at::manual_seed(3);
  const at::Tensor r = at::rand({1, H, 2, 3}) * 4.0 - 2.0;
  const at::Tensor root = motion::axis_angle_to_rot6d(at::randn({1, H, 2, 3}));
  const at::Tensor body = motion::axis_angle_to_rot6d(at::randn({1, H, 2, 21, 3}) * 0.3);
  const at::Tensor hands = motion::axis_angle_to_rot6d(at::randn({1, H, 2, 30, 3}) * 0.3);
  return motion::assemble(r, root, body, hands);
}

TEST(Autoregressive, AGroundFrameModelSeesItsMemoryInTheFrameOfTheLastFrameMade) {
  Fixture f;
  f.model.canonical_crops = true;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 1;
  o.prefix = placed_prefix(7);
  std::vector<WindowRecord> records;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { records.push_back(r); };
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"a", 8}}, {}, o, hooks);
  ASSERT_EQ(records.size(), 2u);
  const motion::GroundFrame frame = motion::ground_frame_of(o.prefix.select(1, 6));
  const at::Tensor expected = f.normalised(motion::to_ground_frame(o.prefix, frame).narrow(1, 4, 3));
  EXPECT_TRUE(at::allclose(records[0].memory[0], expected[0], 1e-4, 1e-4));
  // The second window's memory is the first window in the frame of its own last frame.
  const at::Tensor made = out.narrow(1, 0, 4);
  const motion::GroundFrame second = motion::ground_frame_of(made.select(1, 3));
  EXPECT_TRUE(at::allclose(records[1].memory[0], f.normalised(motion::to_ground_frame(made, second).narrow(1, 1, 3))[0], 1e-4, 1e-4));
}

TEST(Autoregressive, AGroundFrameModelContinuesAMovedHistoryMovedTheSameWay) {
  // Where in the room the history stands, and which way it faces, does not change what such a
  // model makes of it: moving the history moves the continuation rigidly with it.
  const at::Tensor prefix = placed_prefix(6);
  motion::GroundFrame move;
  move.yaw = at::full({1}, 1.1);
  move.origin = at::tensor({0.7f, -1.3f}).view({1, 2});
  const at::Tensor moved = motion::from_ground_frame(prefix, move);
  for (bool canonical : {true, false}) {
    Fixture f;
    f.model.canonical_crops = canonical;
    const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 4}}, "test");
    AutoregressiveOptions o;
    o.window_frames = 5;
    o.steps = 2;
    o.prefix = prefix;
    const at::Tensor a = sample_autoregressive(f.model, *memory, {{"a", 10}}, {}, o);
    o.prefix = moved;
    const at::Tensor b = sample_autoregressive(f.model, *memory, {{"a", 10}}, {}, o);
    // Compare joint positions: b must be a moved the same way.
    const at::Tensor pa = motion::forward_kinematics(motion::from_ground_frame(a, move).to(at::kDouble)).positions;
    const at::Tensor pb = motion::forward_kinematics(b.to(at::kDouble)).positions;
    const double gap = (pa - pb).abs().max().item<double>();
    if (canonical) EXPECT_LT(gap, 1e-3);
    else EXPECT_GT(gap, 0.1);  // a model in the stored frame sees a different memory
  }
}

TEST(Autoregressive, AFourPersonSceneJoinsTheMiddleCoupleOnBothHistories) {
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 2}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 3;
  o.steps = 1;
  std::vector<WindowRecord> records;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { records.push_back(r); };
  FourPersonScene scene;
  scene.first_text = "two people shake hands";
  scene.second_text = "two people hug";
  scene.frames = 6;
  scene.then_text = "one person pushes the other";
  scene.then_frames = 3;
  scene.spacing_m = 2.0;
  const at::Tensor out = sample_four_person_scene(f.model, *memory, scene, o, hooks);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{1, 9, 4, kD}));
  ASSERT_EQ(records.size(), 5u);  // 2 + 2 windows for the couples, 1 for (B, C)
  EXPECT_EQ(records[4].text, "one person pushes the other");
  // (B, C)'s memory: B's and C's last two frames of the first part, side by side.
  const at::Tensor bc_history = at::cat({out.narrow(2, 1, 1), out.narrow(2, 2, 1)}, 2).narrow(1, 4, 2);
  EXPECT_TRUE(at::allclose(records[4].memory[0], f.normalised(bc_history)[0], 1e-5, 1e-5));
  // The couples stand spacing_m apart: C, D's part is (C, D)'s own motion moved by 2 m along x.
  const at::Tensor cd_generated = records[2].window[0];  // (C, D) before the move
  EXPECT_TRUE(at::allclose(out[0].narrow(0, 0, 3).narrow(1, 2, 2).select(-1, 0), cd_generated.select(-1, 0) + 2.0, 1e-5, 1e-5));
  // A and D hold their last pose while B and C interact.
  for (int64_t t = 6; t < 9; ++t) {
    EXPECT_TRUE(at::equal(out[0][t][0], out[0][5][0]));
    EXPECT_TRUE(at::equal(out[0][t][3], out[0][5][3]));
  }
  EXPECT_THROW(read_four_person_scene(nlohmann::json::parse(R"({"couples": ["a"], "then": {"text": "b"}})"), "--scene"), ConfigError);
  EXPECT_THROW(read_four_person_scene(nlohmann::json::parse(R"({"couples": ["a", "b"], "then": {"txt": "c"}})"), "--scene"), ConfigError);
  const FourPersonScene read = read_four_person_scene(
      nlohmann::json::parse(R"({"couples": ["a", "b"], "frames": 30, "then": {"text": "c", "frames": 45}, "spacing_m": 3})"), "--scene");
  EXPECT_EQ(read.then_frames, 45);
  EXPECT_EQ(read.spacing_m, 3.0);
}

TEST(Autoregressive, SeamsAreMeasuredAtWindowStartsAgainstTheInside) {
  // A person walking at constant speed along x: every velocity jump is 0 except where a 5 cm
  // step is added from frame 10 on (a seam of a 10-frame window).
  at::Tensor x = at::zeros({30, 2, kD});
  x.narrow(-1, 3, 6).copy_(at::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
  x.narrow(-1, 9, 21 * 6).view({30, 2, 21, 6}).copy_(at::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
  x.narrow(-1, 135, 30 * 6).view({30, 2, 30, 6}).copy_(at::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
  for (int64_t t = 0; t < 30; ++t) x[t].select(-1, 0).fill_(0.02 * static_cast<double>(t) + (t >= 10 ? 0.05 : 0.0) + 0.001 * (t % 2));
  const nlohmann::json seams = measure_seams(x, 10, 30.0);
  EXPECT_EQ(seams.at("boundaries"), 2);
  // Frame 10: the 5 cm step less the wobble's 2 mm (opposite signs); frame 20: the wobble alone.
  EXPECT_NEAR(seams.at("boundary_mean_m").get<double>(), (0.048 + 0.002) / 2, 1e-4);
  EXPECT_GT(seams.at("ratio").get<double>(), 5.0);
  // A step shows again on the next frame (the velocity falls back): frames 11-13 and 21-23.
  EXPECT_NEAR(seams.at("after_mean_m").get<double>(), (0.048 + 5 * 0.002) / 6, 1e-4);
  EXPECT_GT(seams.at("after_ratio").get<double>(), 2.0);
  // Jerk: the wobble's third difference is 4 mm every frame (108 m/s^3 at 30 fps); the three
  // stencils over frame 10 see the step too (|5 - 0.4|, |-10 + 0.4|, |5 - 0.4| cm), those over
  // frame 20 the wobble alone: (4.6 + 9.6 + 4.6 + 3 x 0.4) / 6 cm, 900 m/s^3.
  EXPECT_NEAR(seams.at("jerk_inside_m_per_s3").get<double>(), 0.004 * 27000, 0.5);
  EXPECT_NEAR(seams.at("jerk_seam_m_per_s3").get<double>(), 0.2 / 6 * 27000, 2.0);
  EXPECT_NEAR(seams.at("jerk_ratio").get<double>(), (0.2 / 6) / 0.004, 0.05);
  // Without the step the seams are like the rest.
  for (int64_t t = 10; t < 30; ++t) x[t].select(-1, 0).sub_(0.05);
  EXPECT_NEAR(measure_seams(x, 10, 30.0).at("ratio").get<double>(), 1.0, 0.05);
  EXPECT_NEAR(measure_seams(x, 10, 30.0).at("jerk_ratio").get<double>(), 1.0, 0.01);
}

TEST(Autoregressive, SeamBlendingContinuesTheHistoryAndFadesOut) {
  // History: a person walking 2 cm per frame along x, 6 frames; the window continues the walk
  // 5 cm off and turned 0.3 rad further, the kind of step a model makes at a seam.
  at::Tensor history = placed_prefix(6), window = placed_prefix(6);
  const at::Tensor pose = history.select(1, 0).narrow(-1, 1, motion::kFeatures - 1).unsqueeze(1);  // y, z and rotations
  history.narrow(-1, 1, motion::kFeatures - 1).copy_(pose.expand({-1, 6, -1, -1}));
  window.narrow(-1, 1, motion::kFeatures - 1).copy_(pose.expand({-1, 6, -1, -1}));
  for (int64_t t = 0; t < 6; ++t) {
    history.select(1, t).select(-1, 0).fill_(0.02 * static_cast<double>(t));
    window.select(1, t).select(-1, 0).fill_(0.02 * static_cast<double>(t + 6) + 0.05);
  }
  at::Tensor root = window.narrow(-1, 3, 6);
  root.copy_(motion::matrix_to_rot6d(at::matmul(motion::axis_rotation(1, at::full({1, 6, 2}, 0.3)), motion::rot6d_to_matrix(root))));
  const at::Tensor out = blend_seam(history, window, 4);
  // The first frame is the constant-velocity continuation of the history.
  const at::Tensor continued = 2 * history.select(1, 5) - history.select(1, 4);
  EXPECT_TRUE(at::allclose(out.select(1, 0), continued, 1e-5, 1e-5));
  const at::Tensor r6 = out.narrow(-1, 3, motion::kFeatures - 3).reshape({-1, 6});
  EXPECT_TRUE(at::allclose(motion::matrix_to_rot6d(motion::rot6d_to_matrix(r6)), r6, 1e-5, 1e-5));  // still rotations
  // Same speed as the history, so only the 5 cm offset fades, along the Hermite curve
  // h00(u) = 2u^3 - 3u^2 + 1 (u = t / 4): the window is reached at frame 4 and kept from there.
  for (int64_t t = 1; t < 4; ++t) {
    const double u = static_cast<double>(t) / 4.0, h00 = 2 * u * u * u - 3 * u * u + 1;
    EXPECT_NEAR(out[0][t][0][0].item<double>(), 0.02 * static_cast<double>(t + 6) + 0.05 * (1.0 - h00), 1e-5) << t;
  }
  EXPECT_TRUE(at::equal(out.narrow(1, 4, 2), window.narrow(1, 4, 2)));
  // Off, or without two frames of history to continue: the window as it was.
  EXPECT_TRUE(at::equal(blend_seam(history, window, 0), window));
  EXPECT_TRUE(at::equal(blend_seam(history.narrow(1, 0, 1), window, 4), window));
  // Measured: the seam is gone, and what is spread over the next frames is well below the step.
  const nlohmann::json raw = measure_seams(at::cat({history, window}, 1)[0], 6, 30.0);
  const nlohmann::json blended = measure_seams(at::cat({history, out}, 1)[0], 6, 30.0);
  const double step = raw.at("boundary_mean_m").get<double>();
  EXPECT_GT(step, 0.05);
  EXPECT_LT(blended.at("boundary_mean_m").get<double>(), 0.05 * step);
  EXPECT_LT(blended.at("after_mean_m").get<double>(), 0.6 * step);
}

TEST(Autoregressive, SeamAnchoringStartsEveryWindowWhereTheHistoryWasGoing) {
  // One DDIM step, so a window is the denoiser's prediction from the same noise with and without
  // anchoring; anchored, each person's window is shifted so that its first frame continues the
  // last two frames before it, and nothing else changes.
  const auto run = [](bool anchor) {
    Fixture f;
    const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
    AutoregressiveOptions o;
    o.window_frames = 4;
    o.steps = 1;
    o.prefix = placed_prefix(7);
    o.seam_anchor = anchor;
    return at::cat({o.prefix, sample_autoregressive(f.model, *memory, {{"a", 12}}, {}, o)}, 1);
  };
  const at::Tensor plain = run(false), anchored = run(true);
  const auto translation = [](const at::Tensor& m, int64_t t) { return m.select(1, t).narrow(-1, motion::kTranslationOffset, motion::kTranslationSize); };
  for (int64_t start : {7, 11, 15}) {
    const at::Tensor continued = 2 * translation(anchored, start - 1) - translation(anchored, start - 2);
    EXPECT_TRUE(at::allclose(translation(anchored, start), continued, 1e-4, 1e-4)) << start;
    EXPECT_GT((translation(plain, start) - (2 * translation(plain, start - 1) - translation(plain, start - 2))).abs().max().item<double>(), 0.05)
        << "the model alone must jump for this test to mean anything";
    for (int64_t j = 1; j < 4; ++j) {
      EXPECT_TRUE(at::allclose(translation(anchored, start + j) - translation(anchored, start), translation(plain, start + j) - translation(plain, start),
                               1e-4, 1e-4));
    }
  }
  const int64_t rest = motion::kFeatures - motion::kTranslationSize;
  EXPECT_TRUE(at::allclose(anchored.narrow(-1, motion::kTranslationSize, rest), plain.narrow(-1, motion::kTranslationSize, rest)));
}

TEST(Autoregressive, SeamInpaintingStartsEachWindowOnTheLastFramesMadeAndKeepsTheRest) {
  // Windows of 4 with 2 fixed frames make 2 new frames each, and the denoiser sees all 4; the
  // memory is what a window starting at the fixed frames would see in training (the regular 3
  // frames before them), and the fixed frames themselves are not output again.
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 2;
  o.prefix = placed_prefix(7);
  o.seam_inpaint_frames = 2;
  std::vector<WindowRecord> records;
  AutoregressiveHooks hooks;
  hooks.on_window = [&](const WindowRecord& r) { records.push_back(r); };
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"a", 7}}, {}, o, hooks);
  ASSERT_EQ(out.size(1), 7);
  ASSERT_EQ(records.size(), 4u);  // 2 + 2 + 2 + 1 frames
  const at::Tensor history = at::cat({o.prefix, out}, 1);
  for (size_t w = 0; w < records.size(); ++w) {
    const int64_t start = 2 * static_cast<int64_t>(w), fixed_at = 7 + start - 2;
    EXPECT_EQ(records[w].start, start);
    EXPECT_EQ(records[w].frames, w + 1 < records.size() ? 2 : 1);
    EXPECT_EQ(records[w].memory_indices, (std::vector<int64_t>{fixed_at - 3, fixed_at - 2, fixed_at - 1})) << w;
    EXPECT_TRUE(at::allclose(records[w].memory[0], f.normalised(history.narrow(1, fixed_at - 3, 3))[0], 1e-5, 1e-5)) << w;
  }
  // Each call: the 2 fixed frames and the new ones (1 in the last window), 2 DDIM steps a window.
  ASSERT_EQ(f.denoiser.calls.size(), 8u);
  for (size_t c = 0; c < 8; ++c) EXPECT_EQ(f.denoiser.calls[c].frames, c < 6 ? 4 : 3) << c;
  // Off, the same schedule takes two windows of 4 frames.
  f.denoiser.calls.clear();
  o.seam_inpaint_frames = 0;
  records.clear();
  sample_autoregressive(f.model, *memory, {{"a", 7}}, {}, o, hooks);
  EXPECT_EQ(records.size(), 2u);
  // As many fixed frames as the window, or with seam anchoring, is refused.
  o.seam_inpaint_frames = 4;
  EXPECT_THROW(sample_autoregressive(f.model, *memory, {{"a", 7}}, {}, o), ConfigError);
  o.seam_inpaint_frames = 1;
  o.seam_anchor = true;
  EXPECT_THROW(sample_autoregressive(f.model, *memory, {{"a", 7}}, {}, o), ConfigError);
}

TEST(Autoregressive, AModelTrainedWithGivenFramesSeesTheFixedFramesCleanInEveryCall) {
  // Trained with given frames, the denoiser's input holds the fixed frames as they were made (both
  // guidance halves, every step); a model trained without sees them noised, as DDIM leaves them.
  Fixture f;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 4;
  o.steps = 3;
  o.guidance = 2.0;
  o.prefix = placed_prefix(7);
  o.seam_inpaint_frames = 2;
  f.model.seam_given_frames = 2;
  const at::Tensor out = sample_autoregressive(f.model, *memory, {{"a", 6}}, {}, o);
  const at::Tensor history = at::cat({o.prefix, out}, 1);
  ASSERT_EQ(f.denoiser.calls.size(), 9u);  // 3 windows of 2 new frames, 3 steps each
  for (size_t c = 0; c < f.denoiser.calls.size(); ++c) {
    const int64_t fixed_at = 7 + 2 * static_cast<int64_t>(c / 3) - 2;
    const at::Tensor seen = f.denoiser.calls[c].x_t.narrow(1, 0, 2);  // [2 halves, 2, P, D]
    const at::Tensor made = f.normalised(history.narrow(1, fixed_at, 2));
    EXPECT_TRUE(at::allclose(seen, made.expand_as(seen), 1e-5, 1e-5)) << "call " << c;
  }
  f.denoiser.calls.clear();
  f.model.seam_given_frames = 0;
  const at::Tensor plain = sample_autoregressive(f.model, *memory, {{"a", 6}}, {}, o);
  const at::Tensor made = f.normalised(at::cat({o.prefix, plain}, 1).narrow(1, 5, 2));
  EXPECT_FALSE(at::allclose(f.denoiser.calls[0].x_t.narrow(1, 0, 2), made.expand({2, -1, -1, -1}), 1e-2, 1e-2));
}

TEST(Autoregressive, SeamMeasuresFollowTheWindowsOfSeamInpainting) {
  // Windows of 6 with 2 fixed frames start at 0, 6, 10, 14 and 18: a 5 cm step at each of those
  // seams, and a walk at constant speed elsewhere, puts every step on a seam.
  at::Tensor x = at::zeros({20, 2, kD});
  x.narrow(-1, 3, motion::kFeatures - 3).view({20, 2, -1, 6}).copy_(at::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
  for (int64_t t = 0; t < 20; ++t) {
    const int64_t seams_passed = t < 6 ? 0 : 1 + (t - 6) / 4;
    x[t].select(-1, 0).fill_(0.02 * static_cast<double>(t) + 0.05 * static_cast<double>(seams_passed));
  }
  const nlohmann::json inpainted = measure_seams(x, 6, 30.0, 2), uniform = measure_seams(x, 6, 30.0);
  EXPECT_EQ(inpainted.at("boundaries"), 4);
  EXPECT_NEAR(inpainted.at("boundary_mean_m").get<double>(), 0.05, 1e-5);
  EXPECT_EQ(uniform.at("boundaries"), 3);  // seams at 6 and 12 read as windows of 6: one step missed, one seam misplaced
  EXPECT_LT(uniform.at("boundary_mean_m").get<double>(), 0.04);
  // A continued motion's prefix is the first window, of its own length: 6 reads as above; 8 puts
  // the seams at 8, 12 and 16, between the steps.
  EXPECT_EQ(measure_seams(x, 6, 30.0, 2, 6), inpainted);
  const nlohmann::json longer_first = measure_seams(x, 6, 30.0, 2, 8);
  EXPECT_EQ(longer_first.at("boundaries"), 3);
  EXPECT_LT(longer_first.at("boundary_mean_m").get<double>(), 1e-5);
}

// Offers a memory cache: which calls the sampler makes one for, and which forwards receive it.
class CachingDenoiser : public RecordingDenoiser {
 public:
  struct Cache : MemoryCache {
    at::Tensor memory;
  };
  int caches_made = 0;
  std::vector<std::shared_ptr<const MemoryCache>> handed;  // per forward (kept alive: pointers stay distinct)
  std::vector<bool> made_from_this_memory;

  std::shared_ptr<const MemoryCache> cache_memory(const DenoiserInput& in) override {
    ++caches_made;
    auto cache = std::make_shared<Cache>();
    cache->memory = in.memory;
    return cache;
  }
  at::Tensor forward(const DenoiserInput& in) override {
    handed.push_back(in.memory_cache);
    if (in.memory_cache) made_from_this_memory.push_back(in.memory.is_same(static_cast<const Cache&>(*in.memory_cache).memory));
    return RecordingDenoiser::forward(in);
  }
};

TEST(Autoregressive, AMemoryCacheIsMadeOncePerWindowForEveryCallOfIt) {
  Fixture f;
  CachingDenoiser caching;
  f.model.denoiser = &caching;
  const auto memory = f.registry.create_as<MemoryStrategy>(nlohmann::json{{"type", "memory.regular"}, {"short_frames", 3}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 5;
  o.steps = 3;
  o.guidance = 2.0;  // both halves in one batch: one cache for the doubled batch
  sample_autoregressive(f.model, *memory, {{"two people hug", 20}}, {}, o);
  ASSERT_EQ(caching.handed.size(), 12u);  // 4 windows x 3 steps
  EXPECT_EQ(caching.caches_made, 4);      // the first window's memory is there, all invalid
  for (size_t window = 0; window < 4; ++window) {
    const auto& first = caching.handed[3 * window];
    ASSERT_NE(first, nullptr) << "window " << window;
    for (size_t step = 1; step < 3; ++step) EXPECT_EQ(caching.handed[3 * window + step], first) << "window " << window;
    if (window > 0) {
      EXPECT_NE(first, caching.handed[3 * (window - 1)]) << "a window reused the last one's memory";
    }
  }
  ASSERT_EQ(caching.made_from_this_memory.size(), 12u);
  for (const bool same : caching.made_from_this_memory) EXPECT_TRUE(same);
}

// A denoiser that offers no cache: the sampler's other path, to compare the cached one with.
class WithoutCache : public Denoiser {
 public:
  explicit WithoutCache(Denoiser& inner) : inner_(inner) {}
  at::Tensor forward(const DenoiserInput& in) override { return inner_.forward(in); }
  torch::nn::Module& module() override { return inner_.module(); }
  int64_t features() const override { return inner_.features(); }
  int64_t condition_dims() const override { return inner_.condition_dims(); }

 private:
  Denoiser& inner_;
};

TEST(Autoregressive, StepFreeMemoryCachedGivesTheUncachedMotion) {
  Fixture f;
  auto network = f.registry.create_as<Denoiser>(
      nlohmann::json{{"type", "denoiser.multihead"}, {"condition_dims", 4}, {"memory_conditioning", "step_free"}, {"encoder_latent", 16},
                     {"encoder_heads", 2}, {"encoder_ff", 16}, {"trajectory_latent", 8}, {"trajectory_heads", 2}, {"trajectory_ff", 8},
                     {"body_latent", 8}, {"body_heads", 2}, {"body_ff", 8}, {"hands_latent", 8}, {"hands_heads", 2}, {"hands_ff", 8}},
      "test");
  network->module().eval();
  {
    torch::NoGradGuard no_grad;
    torch::manual_seed(5);
    for (auto& p : network->module().parameters()) p.normal_(0, 0.2);  // away from the zero start: outputs depend on everything
  }
  const auto memory = f.registry.create_as<MemoryStrategy>(
      nlohmann::json{{"type", "memory.mixed"}, {"short_frames", 3}, {"long_frames", 6}, {"stride", 2}}, "test");
  AutoregressiveOptions o;
  o.window_frames = 5;
  o.steps = 3;
  o.guidance = 2.5;
  o.samples = 2;
  f.model.denoiser = network.get();
  const at::Tensor cached = sample_autoregressive(f.model, *memory, {{"two people hug", 17}}, {}, o);
  WithoutCache uncached_network(*network);
  f.model.denoiser = &uncached_network;
  const at::Tensor uncached = sample_autoregressive(f.model, *memory, {{"two people hug", 17}}, {}, o);
  ASSERT_GT((uncached.narrow(1, 5, 12) - uncached.narrow(1, 0, 12)).abs().max().item<float>(), 1e-3) << "windows that all look alike";
  EXPECT_TRUE(at::allclose(cached, uncached, 1e-4, 1e-5)) << (cached - uncached).abs().max().item<float>();
}

TEST(Autoregressive, BadSchedulesAndEventsAreConfigErrors) {
  Fixture f;
  const auto none = f.registry.create_as<MemoryStrategy>(nlohmann::json("memory.none"), "test");
  AutoregressiveOptions o;
  o.steps = 1;
  EXPECT_THROW(sample_autoregressive(f.model, *none, {}, {}, o), ConfigError);
  EXPECT_THROW(sample_autoregressive(f.model, *none, {{"a", 0}}, {}, o), ConfigError);
  EXPECT_THROW(sample_autoregressive(f.model, *none, {{"a", 40}}, {{2, 0, 1, 0, 0}}, o), ConfigError);
  EXPECT_THROW(read_prompt_schedule(nlohmann::json::parse(R"([{"text": "a", "frame": 3}])"), "--schedule"), ConfigError);
  EXPECT_THROW(read_disturbances(nlohmann::json::parse(R"([{"person": 0, "frame": 3, "dy": 1}])"), "--disturbances"), ConfigError);
  const auto schedule = read_prompt_schedule(nlohmann::json::parse(R"([{"text": "a", "frames": 3}, {"text": "b", "frames": 5}])"), "s");
  ASSERT_EQ(schedule.size(), 2u);
  EXPECT_EQ(schedule[1].frames, 5);
}

}  // namespace
}  // namespace interact2ar
