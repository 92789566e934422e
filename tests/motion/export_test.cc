// Exports: BVH round trip through the toolkit's own BVH reader, Inter-X/AMASS npz, joints,
// world frames, resampling, motion files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>

#include <nlohmann/json.hpp>

#include <ATen/ATen.h>

#include "../framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/bvh.h"
#include "interact2ar/motion/exporters.h"
#include "interact2ar/motion/gltf.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/npm_packages.h"

namespace interact2ar::motion {
namespace {

using testing::TempDir;

MotionClip random_clip(int64_t T, int64_t P, uint64_t seed) {
  at::Generator gen = at::detail::createCPUGenerator(seed);
  const at::Tensor aa = at::randn({T, P, 52, 3}, gen) * 0.6;
  const at::Tensor r6 = axis_angle_to_rot6d(aa);
  MotionClip clip;
  clip.motion = assemble(at::randn({T, P, 3}, gen), r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
  clip.fps = 30;
  clip.texts = {"two people shake hands"};
  clip.world_offset = at::tensor({0.5f, -0.9f, 2.0f});
  clip.source = "test";
  return clip;
}

TEST(Bvh, RoundTripThroughOurReaderReproducesJointPositionsWithinAMillimetre) {
  const MotionClip clip = random_clip(12, 2, 1);
  const at::Tensor fk = forward_kinematics(clip.motion.to(at::kDouble)).positions;  // [T, 2, 55, 3]
  const Skeleton& sk = smplx_skeleton();
  for (int64_t p = 0; p < 2; ++p) {
    const BvhMotion bvh = parse_bvh(bvh_text(clip.motion, p, 30), "P.bvh");
    ASSERT_EQ(bvh.joints.size(), 55u);
    EXPECT_NEAR(bvh.frame_time, 1.0 / 30, 1e-8);
    const at::Tensor positions = bvh_positions(bvh);  // [T, 55, 3] in the file's joint order
    for (size_t j = 0; j < bvh.joints.size(); ++j) {
      const int64_t index = sk.index(bvh.joints[j].name);
      const double err = (positions.select(1, static_cast<int64_t>(j)) - fk.select(1, p).select(1, index)).abs().max().item<double>();
      EXPECT_LT(err, 1e-3) << "person " << p << " joint " << bvh.joints[j].name;
    }
  }
}

TEST(Bvh, HeaderUsesSmplxNamesAndTheDocumentedChannels) {
  const std::string text = bvh_text(random_clip(2, 1, 2).motion, 0, 30);
  EXPECT_EQ(text.rfind("HIERARCHY\nROOT pelvis\n{\n  OFFSET 0.000000 0.000000 0.000000\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation", 0), 0u);
  EXPECT_NE(text.find("JOINT right_thumb3"), std::string::npos);
  EXPECT_NE(text.find("End Site"), std::string::npos);
  EXPECT_NE(text.find("Frames: 2\nFrame Time: 0.03333333"), std::string::npos);
}

TEST(Bvh, MalformedFilesAreDataErrors) {
  EXPECT_THROW(parse_bvh("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "x.bvh"), DataError);
  EXPECT_THROW(parse_bvh("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n", "x.bvh"), DataError);
  EXPECT_THROW(parse_bvh("nothing", "x.bvh"), DataError);
}

// A header's counts are checked before they size anything: forged counts give one clear error,
// never an allocation the file cannot fill, a negative size or an undefined conversion.
TEST(Bvh, CountsAndNumbersTheFileCannotHoldAreRefused) {
  auto error = [](const std::string& channels, const std::string& frames, const std::string& time, const std::string& values) {
    try {
      (void)parse_bvh("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS " + channels + "\n}\nMOTION\nFrames: " + frames +
                          "\nFrame Time: " + time + "\n" + values,
                      "x.bvh");
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("1 Xrotation", "2", "0.1", "1 2\n"), "");
  EXPECT_NE(error("1 Xrotation", "1000000000000000", "0.1", "1\n").find("Frames must be a whole number"), std::string::npos);
  EXPECT_NE(error("6 Xposition Yposition Zposition Xrotation Yrotation Zrotation", "40", "0.1", "1\n").find("more values than the file holds"),
            std::string::npos);
  EXPECT_NE(error("1 Xrotation", "1e300", "0.1", "1\n").find("Frames must be a whole number"), std::string::npos);
  EXPECT_NE(error("1 Xrotation", "-3", "0.1", "1\n").find("Frames must be a whole number"), std::string::npos);
  EXPECT_NE(error("-2 Xrotation", "1", "0.1", "1\n").find("CHANNELS must be a whole number"), std::string::npos);
  EXPECT_NE(error("nan Xrotation", "1", "0.1", "1\n").find("expected a finite number, got 'nan'"), std::string::npos);
  EXPECT_NE(error("1 Xrotation", "1", "0", "1\n").find("Frame Time must be positive"), std::string::npos);
  EXPECT_NE(error("1 Xrotation", "1", "0.1", "inf\n").find("expected a finite number"), std::string::npos);
}

TEST(Export, InterXNpzJointsAndBvhFilesAgreeWithTheClip) {
  TempDir dir;
  const MotionClip clip = random_clip(8, 2, 3);
  ExportOptions o;
  o.formats = {"npz", "bvh", "joints"};
  const auto files = export_clip(clip, o, dir.path());
  EXPECT_EQ(files.size(), 5u);
  const io::NpzArchive p2 = io::read_npz(dir.path() / "P2.npz");
  EXPECT_EQ(io::npz_tensor(p2, "pose_body", "P2.npz").sizes(), (at::IntArrayRef{8, 21, 3}));
  EXPECT_EQ(io::npz_tensor(p2, "poses", "P2.npz").sizes(), (at::IntArrayRef{8, 165}));
  EXPECT_EQ(io::npz_tensor(p2, "mocap_frame_rate", "P2.npz").item<double>(), 30.0);
  EXPECT_EQ(io::npz_get(p2, "gender", "P2.npz").strings, std::vector<std::string>{"neutral"});
  EXPECT_EQ(io::npz_get(p2, "surface_model_type", "P2.npz").strings, std::vector<std::string>{"smplx"});
  // The exported axis-angles are the clip's rotations.
  const at::Tensor body = axis_angle_to_matrix(io::npz_tensor(p2, "pose_body", "P2.npz"));
  EXPECT_TRUE(at::allclose(body, rot6d_to_matrix(body_6d(clip.motion.select(1, 1))), 1e-4, 1e-4));
  // poses (T, 165): the right hand's first joint is SMPL-X joint 40.
  EXPECT_TRUE(at::allclose(io::npz_tensor(p2, "poses", "P2.npz").narrow(1, 40 * 3, 3),
                           io::npz_tensor(p2, "pose_rhand", "P2.npz").select(1, 0), 1e-6, 1e-6));
  const at::Tensor joints = io::read_npy(dir.path() / "joints.npy").tensor;
  EXPECT_EQ(joints.sizes(), (at::IntArrayRef{8, 2, 55, 3}));
  EXPECT_TRUE(at::allclose(joints, forward_kinematics(clip.motion).positions, 1e-5, 1e-5));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "export.json"));
  const std::string cmd = std::string(PYTHON3) + " -c \"import numpy as np; d = np.load('" + (dir.path() / "P1.npz").string() +
                          "', allow_pickle=False); assert d['poses'].shape == (8, 165); assert str(d['gender']) == 'neutral'\"";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

// The glb is read by an independent numpy reader (gltf_check.py) that checks the glTF rules the
// file relies on and reproduces the joint positions by node kinematics and by skinning.
int run_gltf_check(const std::filesystem::path& glb, const std::filesystem::path& joints, std::string& output) {
  return testing::run_shell(std::string(PYTHON3) + " " + GLTF_CHECK_SCRIPT + " " + glb.string() + " " + joints.string() + " " +
                                (data_dir() / "smplx_neutral_skeleton.json").string() + " 2>&1",
                            output);
}

TEST(Gltf, AnIndependentReaderFindsEveryRuleKeptAndTheJointsWithinAMillimetre) {
  TempDir dir;
  const MotionClip clip = random_clip(9, 2, 5);
  ExportOptions o;
  o.formats = {"glb", "joints"};
  export_clip(clip, o, dir.path());
  std::string output;
  EXPECT_EQ(run_gltf_check(dir.path() / "motion.glb", dir.path() / "joints.npy", output), 0) << output;
  EXPECT_NE(output.find("0 rule(s) broken"), std::string::npos) << output;
}

TEST(Gltf, TheKhronosValidatorReportsNoIssue) {
  // The official validator (npm gltf-validator, fetched by the set-up) run with node.
  std::string why;
  const std::optional<std::filesystem::path> validator = npm_package_dir("gltf-validator", &why);
  if (!validator || !testing::on_path("node")) GTEST_SKIP() << (validator ? "node is not installed" : why);
  TempDir dir;
  const MotionClip clip = random_clip(6, 2, 8);
  {
    std::ofstream(dir.path() / "motion.glb", std::ios::binary) << glb_bytes(clip.motion, 30);
  }
  std::string output;
  EXPECT_EQ(testing::run_shell("node " + std::string(GLTF_VALIDATE_SCRIPT) + " " + validator->string() + " " +
                                   (dir.path() / "motion.glb").string() + " 2>&1",
                               output),
            0)
      << output;
  EXPECT_NE(output.find("errors 0, warnings 0, infos 0, hints 0"), std::string::npos) << output;
}

TEST(Gltf, TheCheckerSeesAWrongJointAndABrokenLayout) {
  // The reference must be able to fail: joints moved by 2 mm, and a file whose BIN chunk is cut.
  TempDir dir;
  const MotionClip clip = random_clip(4, 1, 6);
  const std::string glb = glb_bytes(clip.motion, 30);
  {
    std::ofstream(dir.path() / "motion.glb", std::ios::binary) << glb;
  }
  at::Tensor joints = forward_kinematics(clip.motion.to(at::kDouble)).positions.to(at::kFloat).contiguous();
  joints[2][0][20][1] += 0.002f;
  io::write_npy(dir.path() / "joints.npy", io::NpyArray::from_tensor(joints));
  std::string output;
  EXPECT_EQ(run_gltf_check(dir.path() / "motion.glb", dir.path() / "joints.npy", output), 1) << output;
  EXPECT_NE(output.find("node forward kinematics differs"), std::string::npos) << output;
  EXPECT_NE(output.find("skinned bone tips differ"), std::string::npos) << output;
  std::string cut = glb;
  cut.resize(cut.size() - 64);
  {
    std::ofstream(dir.path() / "cut.glb", std::ios::binary) << cut;
  }
  EXPECT_EQ(run_gltf_check(dir.path() / "cut.glb", dir.path() / "joints.npy", output), 1) << output;
  EXPECT_NE(output.find("GLB header length"), std::string::npos) << output;
}

TEST(Gltf, QuaternionsStayOnOneHemisphereSoInterpolationTakesTheShortWay) {
  // A joint turning steadily through 360 degrees: consecutive keys must have a positive dot
  // product, or a player would spin the long way round between frames.
  const int64_t T = 24;
  MotionClip clip = random_clip(T, 1, 7);
  at::Tensor aa = at::zeros({T, 1, 52, 3}, at::kDouble);
  for (int64_t t = 0; t < T; ++t) aa[t][0][1][1] = 2 * 3.14159265358979 * static_cast<double>(t) / static_cast<double>(T - 1);
  const at::Tensor r6 = axis_angle_to_rot6d(aa).to(at::kFloat);
  clip.motion = assemble(at::zeros({T, 1, 3}), r6.select(-2, 0), r6.narrow(-2, 1, 21), r6.narrow(-2, 22, 30));
  const std::string glb = glb_bytes(clip.motion, 30);
  uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  const nlohmann::json doc = nlohmann::json::parse(glb.substr(20, json_length));
  const char* bin = glb.data() + 20 + json_length + 8;
  // Joint 1 (left hip) is node 1; find its rotation sampler's output.
  for (const auto& channel : doc["animations"][0]["channels"]) {
    if (channel["target"]["node"] != 1 || channel["target"]["path"] != "rotation") continue;
    const auto& accessor = doc["accessors"][doc["animations"][0]["samplers"][channel["sampler"].get<size_t>()]["output"].get<size_t>()];
    const auto& view = doc["bufferViews"][accessor["bufferView"].get<size_t>()];
    const float* q = reinterpret_cast<const float*>(bin + view["byteOffset"].get<size_t>());
    for (int64_t t = 1; t < T; ++t) {
      double d = 0;
      for (int k = 0; k < 4; ++k) d += q[4 * t + k] * q[4 * (t - 1) + k];
      EXPECT_GT(d, 0.9) << "frame " << t;
    }
    return;
  }
  FAIL() << "no rotation channel for node 1";
}

TEST(Export, OriginalWorldAddsThePreprocessingOffsetBack) {
  TempDir dir;
  const MotionClip clip = random_clip(4, 2, 4);
  ExportOptions o;
  o.formats = {"joints"};
  o.world = "original";
  export_clip(clip, o, dir.path());
  const at::Tensor original = io::read_npy(dir.path() / "joints.npy").tensor;
  EXPECT_TRUE(at::allclose(original, forward_kinematics(clip.motion).positions + clip.world_offset, 1e-5, 1e-5));
  o.world = "sideways";
  EXPECT_THROW(export_clip(clip, o, dir.path()), UsageError);
  o.world = "normalised";
  o.formats = {"fbx"};
  EXPECT_THROW(export_clip(clip, o, dir.path()), UsageError);
}

TEST(Resample, DoublesTheRateInterpolatingTranslationAndRotation) {
  const MotionClip clip = random_clip(5, 2, 5);
  const at::Tensor up = resample(clip.motion, 30, 60);
  ASSERT_EQ(up.size(0), 9);
  EXPECT_TRUE(at::allclose(up.select(0, 4), clip.motion.select(0, 2), 1e-5, 1e-5));
  EXPECT_TRUE(at::allclose(translation(up.select(0, 1)),
                           0.5 * (translation(clip.motion.select(0, 0)) + translation(clip.motion.select(0, 1))), 1e-6, 1e-6));
  // A mid-frame rotation lies between its neighbours: its angle to each is half theirs.
  const at::Tensor Ra = rot6d_to_matrix(root_6d(clip.motion.select(0, 0)));
  const at::Tensor Rb = rot6d_to_matrix(root_6d(clip.motion.select(0, 1)));
  const at::Tensor Rm = rot6d_to_matrix(root_6d(up.select(0, 1)));
  auto angle = [](const at::Tensor& A, const at::Tensor& B) { return matrix_to_axis_angle(at::matmul(A.transpose(-1, -2), B)).norm(2, -1); };
  EXPECT_TRUE(at::allclose(angle(Ra, Rm), 0.5 * angle(Ra, Rb), 1e-3, 1e-3));
  EXPECT_EQ(resample(clip.motion, 30, 15).size(0), 3);
  EXPECT_TRUE(at::equal(resample(clip.motion, 30, 30), clip.motion));
}

TEST(MotionFile, RoundTripsAndRejectsBadFiles) {
  TempDir dir;
  const MotionClip clip = random_clip(6, 3, 6);
  write_motion(dir.path() / "m.npz", clip);
  const MotionClip back = read_motion(dir.path() / "m.npz");
  EXPECT_TRUE(at::equal(back.motion, clip.motion));
  EXPECT_EQ(back.texts, clip.texts);
  EXPECT_EQ(back.fps, 30.0);
  io::NpzArchive bad;
  bad["motion"] = io::NpyArray::from_tensor(at::zeros({4, 2, 314}));
  io::write_npz(dir.path() / "bad.npz", bad);
  EXPECT_THROW(read_motion(dir.path() / "bad.npz"), DataError);
  EXPECT_THROW(read_motion(dir.path()), DataError);  // a folder that is no Inter-X sequence
}

}  // namespace
}  // namespace interact2ar::motion
