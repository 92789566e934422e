// The Inter-X dataset: reader, preprocessing, processed cache.
//
// On disk (the real dataset's layout, which `interact2ar data synth` also writes):
//   motions/<id>/P1.npz, P2.npz   root_orient (T,3), pose_body (T,21,3) or (T,63),
//                                 pose_lhand, pose_rhand (T,15,3) or (T,45), trans (T,3),
//                                 betas, gender; SMPL-X axis-angle, 120 fps, flat hands
//   texts/<id>.txt                one description per line
//   splits/{train,val,test}.txt   one id per line
// Ids are GgggTtttAaaaRrrr; A indexes the 40 actions of interx_actions.json.
//
// Preprocessing, as the dataset's authors do:
//   1. every 4th frame (120 -> 30 fps; `source_fps / target_fps` in general);
//   2. neutral shape: betas are ignored, FK uses the SMPL-X neutral skeleton;
//   3. floor: h = the lowest y of any joint of either person over the whole sequence;
//   4. horizontal origin: (px, pz) = x and z of P1's pelvis (trans + rest[0]) in the first frame;
//   the vector (px, h, pz) is subtracted from both persons' trans and kept per sequence as
//   `world_offset`, so the original world frame can be restored exactly (export --world original);
//   5. length: sequences shorter than min_frames are excluded (counted), longer ones cropped to
//   their first max_frames frames.
// Sequences with problems (P1/P2 lengths differ, non-finite values, missing or unreadable files,
// missing text, malformed ids) stop the load with a DataError naming the file, or are skipped and
// counted, by option — never silently.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/errors.h"
#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar::data {

struct INTERACT2AR_API InterXOptions {
  std::string root;                  // dataset folder
  int64_t source_fps = 120;
  int64_t target_fps = 30;           // must divide source_fps
  int64_t min_frames = 24;           // at target_fps
  int64_t max_frames = 300;
  std::string on_problem = "error";  // "error" or "skip"
  bool use_cache = true;
  std::string cache_dir;             // "" = ~/.cache/interact2ar/datasets/<hash of root>
  std::vector<std::string> splits = {"train", "val", "test"};
  // Only sequences of these action classes (names as in interx_actions(), e.g. "Handshake");
  // empty: all. For training and evaluating on a subset at small scale.
  std::vector<std::string> actions;

  static InterXOptions read(OptionReader& reader);
  nlohmann::json to_json() const;
};

struct INTERACT2AR_API MotionSequence {
  std::string id;
  int64_t action = -1;
  std::vector<std::string> texts;
  at::Tensor motion;        // [T, P, 315] float32 at target_fps, normalised world frame
  at::Tensor world_offset;  // [3] float32: (px, h, pz) subtracted from every translation
  int64_t source_frames = 0;  // frames in the files, before downsampling and cropping
};

struct INTERACT2AR_API ProblemCounts {
  std::map<std::string, int64_t> counts;   // kind -> sequences
  std::vector<std::string> examples;       // first few "id: what", for reports
  int64_t total() const;
  void add(const std::string& kind, const std::string& example);
};

struct INTERACT2AR_API DatasetSplit {
  std::string name;
  std::vector<MotionSequence> sequences;
  ProblemCounts problems;   // skipped sequences by kind (with on_problem = skip)
  int64_t excluded_short = 0;
  int64_t cropped = 0;
};

struct INTERACT2AR_API InterXDataset {
  InterXOptions options;
  std::vector<std::string> actions;            // 40 names
  std::map<std::string, DatasetSplit> splits;
  at::Tensor mean, std;                        // [315] over every train frame and person
  bool from_cache = false;
};

// Loads the requested splits (from the cache when valid), computing statistics on "train".
INTERACT2AR_API InterXDataset load_interx(const InterXOptions& options);

// What is wrong with one sequence; kind() is "length_mismatch", "non_finite", "missing_motion",
// "bad_motion", "missing_text", "bad_text" (a description that is not UTF-8) or "bad_id".
class INTERACT2AR_API SequenceProblem : public DataError {
 public:
  SequenceProblem(std::string kind, std::string message, const std::string& file);
  ~SequenceProblem() override;
  const std::string& kind() const { return kind_; }

 private:
  std::string kind_;
};

// Reads and preprocesses one sequence. SequenceProblem on any problem. Returns a sequence with
// an undefined `motion` when it is shorter than min_frames (excluded, not a problem).
INTERACT2AR_API MotionSequence load_interx_sequence(const std::filesystem::path& root, const std::string& id,
                                                    const InterXOptions& options, size_t action_count);

// The action index of an id GgggTtttAaaaRrrr, or -1 when malformed.
INTERACT2AR_API int64_t parse_action(const std::string& id);

// Inter-X action names (interx_actions.json), in the dataset's order.
INTERACT2AR_API const std::vector<std::string>& interx_actions();

// One person's SMPL-X parameters as Inter-X stores them (axis-angle, flat hands).
struct INTERACT2AR_API PersonParameters {
  at::Tensor root_orient;  // [T, 3]
  at::Tensor pose_body;    // [T, 21, 3]
  at::Tensor pose_lhand;   // [T, 15, 3]
  at::Tensor pose_rhand;   // [T, 15, 3]
  at::Tensor trans;        // [T, 3]
};

// Person p of a representation [T, P, 315] as parameters (6D -> axis-angle).
INTERACT2AR_API PersonParameters person_parameters(const at::Tensor& motion, int64_t person);

// Writes P<n>.npz in Inter-X form: the five arrays above as float32, pose_* as (T, J, 3),
// betas zeros (10,), gender "neutral" (a unicode array, loads with allow_pickle=False). With
// `amass_extras`: also poses (T, 165), mocap_frame_rate and surface_model_type "smplx".
INTERACT2AR_API void write_person_npz(const std::filesystem::path& file, const PersonParameters& person,
                                      double fps, bool amass_extras = false, bool compress = true, int level = 0);
INTERACT2AR_API void write_texts(const std::filesystem::path& root, const std::string& id,
                                 const std::vector<std::string>& texts);
INTERACT2AR_API void write_split(const std::filesystem::path& root, const std::string& split,
                                 const std::vector<std::string>& ids);

// People per Inter-X sequence (P1.npz and P2.npz).
inline constexpr int64_t kInterXPersons = 2;

// Padded crops of `frames` frames of each sequence with their valid-frame masks: motion
// [N, frames, P, D] (P: the sequences' people, all alike), valid [N, frames] (a prefix per row).
// A random start drawn from `generator`, or the first frames when it is null.
struct INTERACT2AR_API PaddedCrops {
  at::Tensor motion, valid;
};
INTERACT2AR_API PaddedCrops padded_crops(const std::vector<const MotionSequence*>& sequences, int64_t frames, at::Generator* generator);
// The crops, each in the ground frame of P1's first frame (motion::in_first_ground_frame), the
// padding left at 0: how every set is put before an evaluator sees it, in training and evaluation.
INTERACT2AR_API PaddedCrops in_first_ground_frame(const PaddedCrops& crops);

// A random window of `frames` frames ([frames, P, D], or the whole sequence when shorter).
INTERACT2AR_API at::Tensor random_crop(const MotionSequence& sequence, int64_t frames, at::Generator& generator,
                                       int64_t* start = nullptr);

// The start of a `frames`-frame crop of a `length`-frame sequence that holds frame `frame` at
// least `margin` frames from either end of the crop, uniformly among such starts (0 when the
// sequence is no longer than the crop). Where no start meets the margin (the frame too near an
// end of the sequence), the feasible start that brings the frame nearest the crop's middle.
// margin 0: uniformly among all crops holding the frame. Needs 0 <= frame < length and
// 0 <= 2 * margin < frames.
INTERACT2AR_API int64_t crop_start_holding(int64_t frame, int64_t length, int64_t frames, int64_t margin,
                                           at::Generator& generator);

}  // namespace interact2ar::data
