#include "interact2ar/synth/dataset.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <numeric>
#include <random>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/logging.h"
#include "interact2ar/parallel.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/synth/actions.h"
#include "interact2ar/threads.h"

namespace interact2ar::synth {

namespace fs = std::filesystem;

namespace {

constexpr double kChoreographyFps = 30.0;
constexpr int64_t kUpsample = 4;  // written at 120 fps, Inter-X's rate

// One person at 120 fps: root_orient, pose_body, hands, trans from poses at 30 fps, rotations
// interpolated (nlerp) and translations linearly between the 30 fps keys.
data::PersonParameters to_parameters(const std::vector<Pose>& keys) {
  const auto n = static_cast<int64_t>(keys.size());
  const int64_t T = (n - 1) * kUpsample + 1;
  at::Tensor aa = at::empty({T, 55, 3}, at::kFloat), trans = at::empty({T, 3}, at::kFloat);
  float* a = aa.data_ptr<float>();
  float* tr = trans.data_ptr<float>();
  for (int64_t k = 0; k < T; ++k) {
    const int64_t i = std::min(k / kUpsample, n - 1), i1 = std::min(i + 1, n - 1);
    const double f = static_cast<double>(k - i * kUpsample) / kUpsample;
    const Pose& p0 = keys[static_cast<size_t>(i)];
    const Pose& p1 = keys[static_cast<size_t>(i1)];
    const Vec3 t = p0.trans + (p1.trans - p0.trans) * f;
    tr[3 * k] = static_cast<float>(t.x);
    tr[3 * k + 1] = static_cast<float>(t.y);
    tr[3 * k + 2] = static_cast<float>(t.z);
    for (size_t j = 0; j < 55; ++j) {
      const Vec3 v = (f == 0 ? p0.local[j] : nlerp(p0.local[j], p1.local[j], f)).axis_angle();
      float* dst = a + (k * 55 + static_cast<int64_t>(j)) * 3;
      dst[0] = static_cast<float>(v.x);
      dst[1] = static_cast<float>(v.y);
      dst[2] = static_cast<float>(v.z);
    }
  }
  data::PersonParameters p;
  p.root_orient = aa.select(1, 0);
  p.pose_body = aa.narrow(1, 1, 21);
  p.pose_lhand = aa.narrow(1, 25, 15);
  p.pose_rhand = aa.narrow(1, 40, 15);
  p.trans = trans;
  return p;
}

void keep_worst(PlausibilityReport& worst, const PlausibilityReport& r) {
  worst.frames += r.frames;
  worst.min_foot_height = std::min(worst.min_foot_height, r.min_foot_height);
  worst.contact_frames += r.contact_frames;
  worst.contact_speed_mean = std::max(worst.contact_speed_mean, r.contact_speed_mean);
  worst.contact_speed_max = std::max(worst.contact_speed_max, r.contact_speed_max);
  worst.min_pelvis_distance = std::min(worst.min_pelvis_distance, r.min_pelvis_distance);
  worst.max_joint_speed = std::max(worst.max_joint_speed, r.max_joint_speed);
  worst.max_joint_acceleration = std::max(worst.max_joint_acceleration, r.max_joint_acceleration);
  if (r.joint_limit_excess > worst.joint_limit_excess) {
    worst.joint_limit_excess = r.joint_limit_excess;
    worst.joint_limit_joint = r.joint_limit_joint;
  }
}

// The folder may be new, empty, or an earlier synthetic dataset (synth.json): never a user's data.
void check_output_folder(const fs::path& out) {
  std::error_code ec;
  if (!fs::exists(out, ec)) return;
  if (!fs::is_directory(out, ec)) throw IoError("output exists and is not a folder", out.string());
  if (fs::exists(out / "synth.json", ec)) return;
  if (fs::directory_iterator(out, ec) != fs::directory_iterator()) {
    throw IoError("output folder is not empty and holds no synthetic dataset (synth.json); choose another --out", out.string());
  }
}

}  // namespace

int64_t SynthDatasetOptions::preset_sequences(const std::string& preset) {
  if (preset == "quickstart") return 1500;
  if (preset == "interx") return 11388;
  if (preset == "custom") return 0;
  ConfigError e("unknown preset '" + preset + "' (quickstart, interx, custom)");
  e.set_pointer("/preset");
  throw e;
}

int64_t SynthDatasetOptions::resolved_sequences() const {
  const int64_t n = sequences > 0 ? sequences : preset_sequences(preset);
  if (n <= 0) throw ConfigError("the custom preset needs a number of sequences (--sequences N)");
  return n;
}

nlohmann::json SynthDatasetOptions::to_json() const {
  return {{"out", out.string()},
          {"preset", preset},
          {"sequences", resolved_sequences()},
          {"seed", seed},
          {"compress", compress},
          {"max_attempts", max_attempts},
          {"source_fps", kChoreographyFps * kUpsample},
          {"choreography_fps", kChoreographyFps},
          {"limits",
           {{"floor_penetration_m", limits.floor_penetration},
            {"contact_height_m", limits.contact_height},
            {"contact_speed_mean_mps", limits.contact_speed_mean},
            {"contact_speed_max_mps", limits.contact_speed_max},
            {"max_joint_speed_mps", limits.max_joint_speed},
            {"max_joint_acceleration_mps2", limits.max_joint_acceleration},
            {"joint_limit_tolerance_rad", limits.joint_limit_tolerance}}}};
}

nlohmann::json SynthDatasetReport::to_json() const {
  return {{"sequences", sequences}, {"groups", groups}, {"splits", split_sequences}, {"retries", retries},
          {"seconds", seconds}, {"worst", worst.to_json()}};
}

int64_t synth_group_count(int64_t sequences) {
  // About one take of every action per group and at most 60 groups (Inter-X's performers are a
  // few dozen pairs); at least 20, so that val and test get whole groups even in tiny datasets.
  return std::clamp<int64_t>(sequences / kSynthActions, 20, 60);
}

std::vector<int64_t> synth_sequence_groups(int64_t sequences, int64_t groups, uint64_t seed) {
  // Balanced (group sizes differ by at most one) and shuffled, so that every group performs a
  // random mix of actions and no action lives in one split only.
  std::vector<int64_t> group(static_cast<size_t>(sequences));
  for (int64_t i = 0; i < sequences; ++i) group[static_cast<size_t>(i)] = i % groups + 1;
  std::mt19937_64 rng(derive_seed(seed, "groups"));
  std::shuffle(group.begin(), group.end(), rng);
  return group;
}

std::vector<std::string> synth_sequence_ids(int64_t sequences, uint64_t seed) {
  // Action round-robin, group shuffled, take = how many times that group did that action before.
  const std::vector<int64_t> group_of = synth_sequence_groups(sequences, synth_group_count(sequences), seed);
  std::vector<std::string> ids(static_cast<size_t>(sequences));
  std::map<std::pair<int64_t, int64_t>, int64_t> takes;
  for (int64_t i = 0; i < sequences; ++i) {
    const int64_t g = group_of[static_cast<size_t>(i)], a = i % kSynthActions;
    ids[static_cast<size_t>(i)] = synth_sequence_id(g, takes[{g, a}]++, a);
  }
  return ids;
}

uint64_t synth_sequence_seed(uint64_t seed, const std::string& id, int64_t attempt) {
  return derive_seed(seed, attempt == 0 ? id : id + "#" + std::to_string(attempt));
}

std::string synth_sequence_id(int64_t group, int64_t take, int64_t action) {
  char id[96];
  std::snprintf(id, sizeof id, "G%03lldT%03lldA%03lldR%03lld", static_cast<long long>(group), static_cast<long long>(take),
                static_cast<long long>(action), 0LL);
  return id;
}

std::map<int64_t, std::string> synth_group_splits(int64_t groups, uint64_t seed) {
  std::vector<int64_t> order(static_cast<size_t>(groups));
  std::iota(order.begin(), order.end(), 1);
  std::mt19937_64 rng(derive_seed(seed, "splits"));
  std::shuffle(order.begin(), order.end(), rng);
  const int64_t val = std::max<int64_t>(1, std::llround(0.05 * static_cast<double>(groups)));
  const int64_t test = std::max<int64_t>(1, std::llround(0.15 * static_cast<double>(groups)));
  std::map<int64_t, std::string> split;
  for (int64_t i = 0; i < groups; ++i) {
    split[order[static_cast<size_t>(i)]] = i < val ? "val" : i < val + test ? "test" : "train";
  }
  return split;
}

SynthDatasetReport write_synthetic_interx(const SynthDatasetOptions& o) {
  if (o.out.empty()) throw UsageError("synthetic dataset: no output folder");
  const int64_t N = o.resolved_sequences();
  if (o.max_attempts < 1) throw ConfigError("max_attempts must be at least 1");
  check_output_folder(o.out);
  const auto start = std::chrono::steady_clock::now();
  const Rig rig;
  const int64_t groups = synth_group_count(N);
  const std::map<int64_t, std::string> group_split = synth_group_splits(groups, o.seed);
  const std::vector<std::string> ids = synth_sequence_ids(N, o.seed);

  SynthDatasetReport report;
  report.sequences = N;
  report.groups = groups;
  report.worst.min_foot_height = 1e9;
  report.worst.min_pelvis_distance = 1e9;
  std::mutex mutex;
  std::atomic<int64_t> retries{0};
  ProgressOptions po;
  po.unit = "seq";
  po.log_interval_seconds = 10;
  ProgressBar progress("synth", N, po);
  std::exception_ptr failure;
  interact2ar::parallel_for(tbb::blocked_range<int64_t>(0, N, 4), [&](const tbb::blocked_range<int64_t>& range) {
    ScopedTorchThreads single(1);
    for (int64_t i = range.begin(); i != range.end(); ++i) {
      try {
        const std::string& id = ids[static_cast<size_t>(i)];
        const int64_t action = i % kSynthActions;
        SynthSequence seq;
        PlausibilityReport plausibility;
        bool ok = false;
        std::string why;
        for (int64_t attempt = 0; attempt < o.max_attempts && !ok; ++attempt) {
          seq = choreograph(rig, action, synth_sequence_seed(o.seed, id, attempt), kChoreographyFps);
          plausibility = measure_plausibility(rig, {seq.people[0], seq.people[1]}, kChoreographyFps);
          const std::vector<std::string> v = plausibility.violations(o.limits, seq.min_pelvis_distance);
          ok = v.empty();
          if (!ok) {
            why = v.front();
            ++retries;
            log_debug("synth: ", id, " attempt ", attempt, " rejected: ", why);
          }
        }
        if (!ok) {
          throw DataError("the choreography of " + data::interx_actions()[static_cast<size_t>(action)] + " (" + id + ") failed the plausibility checks " +
                          std::to_string(o.max_attempts) + " times; last: " + why);
        }
        const fs::path dir = o.out / "motions" / id;
        fs::create_directories(dir);
        for (int p = 0; p < 2; ++p) {
          data::write_person_npz(dir / (p == 0 ? "P1.npz" : "P2.npz"), to_parameters(seq.people[static_cast<size_t>(p)]),
                                 kChoreographyFps * kUpsample, false, o.compress, 1);
        }
        data::write_texts(o.out, id, seq.texts);
        std::lock_guard<std::mutex> lock(mutex);
        keep_worst(report.worst, plausibility);
        progress.advance();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        return;
      }
    }
  });
  if (failure) std::rethrow_exception(failure);
  progress.finish();
  std::map<std::string, std::vector<std::string>> splits = {{"train", {}}, {"val", {}}, {"test", {}}};
  for (const std::string& id : ids) splits[group_split.at(std::stoll(id.substr(1, 3)))].push_back(id);
  for (const auto& [name, list] : splits) {
    data::write_split(o.out, name, list);
    report.split_sequences[name] = static_cast<int64_t>(list.size());
  }
  report.retries = retries.load();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_json_atomic(o.out / "synth.json", {{"generator_version", kSynthGeneratorVersion}, {"options", o.to_json()}, {"report", report.to_json()}});
  return report;
}

}  // namespace interact2ar::synth
