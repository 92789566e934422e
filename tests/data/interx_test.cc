// The Inter-X reader on tiny datasets written in the real on-disk format.
#include <set>

#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "../framework/test_util.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"

namespace interact2ar::data {
namespace {

using testing::TempDir;

// Random but smooth-ish parameters for T frames at 120 fps.
PersonParameters random_person(int64_t T, at::Generator& gen, double x_offset) {
  PersonParameters p;
  p.root_orient = at::randn({T, 3}, gen) * 0.1;
  p.pose_body = at::randn({T, 21, 3}, gen) * 0.2;
  p.pose_lhand = at::randn({T, 15, 3}, gen) * 0.2;
  p.pose_rhand = at::randn({T, 15, 3}, gen) * 0.2;
  p.trans = at::randn({T, 3}, gen) * 0.05 + at::tensor({static_cast<float>(x_offset), 1.2f, 3.0f});
  return p;
}

class InterXTest : public ::testing::Test {
 protected:
  at::Generator gen = at::detail::createCPUGenerator(3);
  TempDir dir;
  InterXOptions options() {
    InterXOptions o;
    o.root = (dir.path() / "interx").string();
    o.cache_dir = (dir.path() / "cache").string();
    return o;
  }
  // Writes sequence `id` with T source frames; returns P1's parameters.
  PersonParameters add(const std::string& id, int64_t T, std::vector<std::string> texts = {"two people hug.", "a hug"}) {
    const std::filesystem::path root = dir.path() / "interx";
    const PersonParameters p1 = random_person(T, gen, 0.5), p2 = random_person(T, gen, -0.5);
    write_person_npz(root / "motions" / id / "P1.npz", p1, 120);
    write_person_npz(root / "motions" / id / "P2.npz", p2, 120);
    if (!texts.empty()) write_texts(root, id, texts);
    return p1;
  }
  void splits(const std::vector<std::string>& train, const std::vector<std::string>& test = {},
              const std::vector<std::string>& val = {}) {
    const std::filesystem::path root = dir.path() / "interx";
    write_split(root, "train", train);
    write_split(root, "test", test);
    write_split(root, "val", val);
  }
};

TEST_F(InterXTest, ParsesActionsFromIds) {
  EXPECT_EQ(parse_action("G001T000A016R003"), 16);
  EXPECT_EQ(parse_action("G001T000A016R03"), -1);
  EXPECT_EQ(parse_action("X001T000A016R003"), -1);
  EXPECT_EQ(interx_actions()[0], "Hug");
  EXPECT_EQ(interx_actions()[16], "High-five");
}

TEST_F(InterXTest, DownsamplesNormalisesAndKeepsTheWorldOffset) {
  const PersonParameters p1 = add("G001T000A001R000", 400);
  add("G001T000A016R001", 200, {"high five", "they high-five", "slap hands"});
  splits({"G001T000A001R000", "G001T000A016R001"});
  const InterXDataset ds = load_interx(options());
  const DatasetSplit& train = ds.splits.at("train");
  ASSERT_EQ(train.sequences.size(), 2u);
  const MotionSequence& s = train.sequences[0];
  EXPECT_EQ(s.action, 1);
  EXPECT_EQ(s.texts, (std::vector<std::string>{"two people hug.", "a hug"}));
  EXPECT_EQ(s.source_frames, 400);
  ASSERT_EQ(s.motion.sizes(), (at::IntArrayRef{100, 2, motion::kFeatures}));  // every 4th frame
  // Floor: the lowest joint of either person over the sequence is at y = 0.
  const at::Tensor joints = motion::forward_kinematics(s.motion).positions;
  EXPECT_NEAR(joints.select(-1, 1).min().item<float>(), 0.0f, 1e-5);
  // P1's pelvis starts at the horizontal origin.
  EXPECT_NEAR(joints[0][0][0][0].item<float>(), 0.0f, 1e-5);
  EXPECT_NEAR(joints[0][0][0][2].item<float>(), 0.0f, 1e-5);
  // Adding the offset back gives the file's translation of frames 0, 4, 8, ...
  const at::Tensor restored = motion::translation(s.motion.select(1, 0)) + s.world_offset;
  EXPECT_TRUE(at::allclose(restored, p1.trans.slice(0, 0, 400, 4), 1e-5, 1e-5));
  // Rotations are the file's: 6D of frame 4's root orientation.
  const at::Tensor root_back = person_parameters(s.motion, 0).root_orient;
  EXPECT_TRUE(at::allclose(root_back, p1.root_orient.slice(0, 0, 400, 4), 1e-4, 1e-4));
  EXPECT_EQ(ds.mean.sizes(), (at::IntArrayRef{motion::kFeatures}));
  EXPECT_TRUE((ds.std > 0).all().item<bool>());
}

TEST_F(InterXTest, FlatPoseArraysAreAcceptedToo) {
  add("G001T000A000R000", 200);
  // Rewrite P1 with pose_body (T, 63) and hands (T, 45), as some Inter-X files have.
  const auto file = dir.path() / "interx/motions/G001T000A000R000/P1.npz";
  io::NpzArchive a = io::read_npz(file);
  a["pose_body"] = io::NpyArray::from_tensor(a["pose_body"].tensor.reshape({200, 63}).contiguous());
  a["pose_lhand"] = io::NpyArray::from_tensor(a["pose_lhand"].tensor.reshape({200, 45}).contiguous());
  io::write_npz(file, a);
  splits({"G001T000A000R000"});
  EXPECT_EQ(load_interx(options()).splits.at("train").sequences.size(), 1u);
}

TEST_F(InterXTest, ShortSequencesAreExcludedAndLongOnesCropped) {
  add("G001T000A000R000", 80);     // 20 frames at 30 fps < 24
  add("G001T000A000R001", 1400);   // 350 frames > 300
  add("G001T000A000R002", 200);
  splits({"G001T000A000R000", "G001T000A000R001", "G001T000A000R002"});
  const InterXDataset ds = load_interx(options());
  const DatasetSplit& train = ds.splits.at("train");
  ASSERT_EQ(train.sequences.size(), 2u);
  EXPECT_EQ(train.excluded_short, 1);
  EXPECT_EQ(train.cropped, 1);
  EXPECT_EQ(train.sequences[0].motion.size(0), 300);
}

TEST_F(InterXTest, BrokenSequencesStopTheLoadOrAreSkippedAndCounted) {
  add("G001T000A000R000", 200);
  add("G001T000A000R001", 200, {});  // no text
  add("G001T000A000R002", 200);
  add("G001T000A000R003", 200);
  add("G001T000A000R004", 200);
  add("G001T000A000R005", 200, {"two people hug.", "a h\xffg"});  // a description that is not UTF-8
  const auto motions = dir.path() / "interx/motions";
  {  // P2 shorter than P1
    io::NpzArchive a = io::read_npz(motions / "G001T000A000R002/P2.npz");
    for (const char* k : {"root_orient", "pose_body", "pose_lhand", "pose_rhand", "trans"}) {
      a[k] = io::NpyArray::from_tensor(a[k].tensor.narrow(0, 0, 150).contiguous());
    }
    io::write_npz(motions / "G001T000A000R002/P2.npz", a);
  }
  {  // a NaN
    io::NpzArchive a = io::read_npz(motions / "G001T000A000R003/P1.npz");
    a["trans"].tensor[10][1] = std::nanf("");
    io::write_npz(motions / "G001T000A000R003/P1.npz", a);
  }
  std::filesystem::remove(motions / "G001T000A000R004/P2.npz");
  splits({"G001T000A000R000", "G001T000A000R001", "G001T000A000R002", "G001T000A000R003", "G001T000A000R004", "G001T000A000R005"});

  EXPECT_THROW(load_interx(options()), DataError);
  try {
    load_interx(options());
  } catch (const SequenceProblem& p) {
    EXPECT_FALSE(p.file().empty());
  }
  InterXOptions skip = options();
  skip.on_problem = "skip";
  const InterXDataset ds = load_interx(skip);
  const DatasetSplit& train = ds.splits.at("train");
  EXPECT_EQ(train.sequences.size(), 1u);
  EXPECT_EQ(train.problems.counts.at("missing_text"), 1);
  EXPECT_EQ(train.problems.counts.at("length_mismatch"), 1);
  EXPECT_EQ(train.problems.counts.at("non_finite"), 1);
  EXPECT_EQ(train.problems.counts.at("missing_motion"), 1);
  EXPECT_EQ(train.problems.counts.at("bad_text"), 1);
  EXPECT_EQ(train.problems.total(), 5);
}

TEST_F(InterXTest, SecondLoadComesFromTheCacheAndAChangedFileInvalidatesIt) {
  add("G001T000A000R000", 200);
  add("G001T000A005R001", 240);
  splits({"G001T000A000R000"}, {"G001T000A005R001"});
  const InterXDataset first = load_interx(options());
  EXPECT_FALSE(first.from_cache);
  const InterXDataset second = load_interx(options());
  EXPECT_TRUE(second.from_cache);
  EXPECT_TRUE(at::equal(first.splits.at("test").sequences[0].motion, second.splits.at("test").sequences[0].motion));
  EXPECT_EQ(second.splits.at("test").sequences[0].texts, first.splits.at("test").sequences[0].texts);
  EXPECT_TRUE(at::equal(first.std, second.std));
  add("G001T000A005R001", 280);  // rewritten: the cache must notice
  const InterXDataset third = load_interx(options());
  EXPECT_FALSE(third.from_cache);
  EXPECT_EQ(third.splits.at("test").sequences[0].motion.size(0), 70);
}

// A cache whose header still matches but whose records were damaged is rebuilt, not trusted.
TEST_F(InterXTest, ADamagedCacheWithAMatchingHeaderIsRebuilt) {
  add("G001T000A003R000", 200);
  splits({"G001T000A003R000"});
  const InterXDataset first = load_interx(options());
  std::filesystem::path cache;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "cache")) {
    if (e.path().filename() == "train.cache") cache = e.path();
  }
  ASSERT_FALSE(cache.empty());
  const std::string original = read_text_file(cache);
  // Header (24 bytes), id length (8), the 16-letter id, then the action.
  std::string bad_action = original;
  bad_action[48] = static_cast<char>(200);
  // The meta record's counters of the wrong JSON type, same length.
  std::string bad_meta = original;
  const size_t at = bad_meta.rfind("\"problems\":{}");
  ASSERT_NE(at, std::string::npos);
  bad_meta.replace(at + 11, 2, "\"\"");
  for (const std::string* damaged : {&bad_action, &bad_meta}) {
    write_file_atomic(cache, *damaged);
    const InterXDataset again = load_interx(options());
    EXPECT_FALSE(again.from_cache);
    EXPECT_EQ(again.splits.at("train").sequences[0].action, 3);
    EXPECT_TRUE(at::equal(again.splits.at("train").sequences[0].motion, first.splits.at("train").sequences[0].motion));
  }
}

TEST_F(InterXTest, MissingFoldersAndSplitsAreClearErrors) {
  EXPECT_THROW(load_interx(options()), IoError);
  add("G001T000A000R000", 200);
  EXPECT_THROW(load_interx(options()), DataError);  // no splits/
}

TEST_F(InterXTest, RandomCropsStayInsideTheSequence) {
  add("G001T000A000R000", 400);
  splits({"G001T000A000R000"});
  const InterXDataset ds = load_interx(options());
  const MotionSequence& s = ds.splits.at("train").sequences[0];
  at::Generator g = at::detail::createCPUGenerator(1);
  for (int i = 0; i < 20; ++i) {
    int64_t start = -1;
    const at::Tensor crop = random_crop(s, 30, g, &start);
    ASSERT_EQ(crop.size(0), 30);
    ASSERT_GE(start, 0);
    ASSERT_LE(start, 70);
    EXPECT_TRUE(at::equal(crop, s.motion.narrow(0, start, 30)));
  }
  EXPECT_EQ(random_crop(s, 500, g).size(0), 100);
}

TEST(CropStartHolding, KeepsTheFrameAtLeastTheMarginFromTheCropsEnds) {
  at::Generator g = at::detail::createCPUGenerator(3);
  std::set<int64_t> starts_margin, starts_any;
  for (int i = 0; i < 400; ++i) {
    const int64_t m = crop_start_holding(100, 200, 60, 20, g);
    ASSERT_GE(100 - m, 20);       // the frame at least 20 from the crop's first frame ...
    ASSERT_LE(100 - m, 59 - 20);  // ... and from its last
    starts_margin.insert(m);
    const int64_t a = crop_start_holding(100, 200, 60, 0, g);
    ASSERT_GE(a, 41);
    ASSERT_LE(a, 100);
    starts_any.insert(a);
  }
  EXPECT_EQ(starts_margin.size(), 20u);  // every allowed start is drawn: 61 ... 80
  EXPECT_EQ(*starts_margin.begin(), 61);
  EXPECT_EQ(starts_any.size(), 60u);
  // Near the sequence's ends the margin cannot hold: the frame as central as the sequence allows.
  EXPECT_EQ(crop_start_holding(5, 200, 60, 20, g), 0);
  EXPECT_EQ(crop_start_holding(195, 200, 60, 20, g), 140);
  EXPECT_EQ(crop_start_holding(10, 50, 60, 20, g), 0);  // shorter than the crop
  EXPECT_THROW(crop_start_holding(10, 200, 60, 30, g), DataError);
  EXPECT_THROW(crop_start_holding(200, 200, 60, 0, g), DataError);
}

}  // namespace
}  // namespace interact2ar::data
