// Job "evaluate": the evaluation protocol. For every listed method it makes motions for the test
// split's descriptions (ground truth rows, perturbed ground truth for the evaluator robustness
// study, or samples of trained checkpoints through their plugins), embeds them with every listed
// trained evaluator and writes the paper's tables.
//
// Protocol (all under "protocol"), as InterGen and Inter-X replicate it:
//   - the first `sequences` sequences of `split` (test; 0: all), each with one of its descriptions (drawn
//     with the seed), `frames` frames (0: the first evaluator's training crop);
//   - `replications` (R) independent replications: each draws a fresh real reference (a random
//     crop of every sequence, FID's "real" side), a fresh set per method (ground truth rows:
//     other random crops, so their FID is small, not 0 by construction; generated rows: new
//     samples), fresh MultiModality samples (`multimodality_texts` x `multimodality_samples`) and
//     fresh transition schedules, and computes every metric on them; each column is then mean
//     +/- kZ95 s / sqrt(R) over the replications (evaluation/metrics.h);
//   - every set is put in the ground frame of person 1's first frame before an evaluator sees
//     it (the evaluators are trained that way), so where a set stands in the room does not count.
// "transitions" (optional) adds Peak Jerk and Area Under Jerk on sequences of several
// concatenated actions: autoregressive methods follow a prompt schedule; methods without memory
// continue by inpainting (each new segment's first `inpaint_frames` fixed to the previous
// segment's last frames during sampling). The ground-truth row takes as many windows at random
// places of the test sequences; the AUJ reference is the test sequences' mean jerk.
//
// Motion statistics (motion/statistics.h: speed, acceleration, jerk, skating, penetration, closest
// approach) of every set, and of the real reference crops as the "Data" row, per replication and
// per action.
//
// Outputs: results.json (every number with its per-replication values, the motion statistics per
// action, per-method timings, the findings), features/<evaluator>/real.npy, text.npy and methods/<index>_<name>.npy (replication
// 0's embeddings: `interact2ar metrics` recomputes its numbers), table.md (the protocol, each
// row's sampling settings, one table per evaluator with bold best values and † for differences
// that are not significant, the jerk table), findings.md (report.h), table.csv (long form),
// side_by_side.png and side_by_side.html (one motion per method for the first text; the second
// the browser viewer, render/viewer.h), motion_statistics/<key>.png (per
// action, each method's statistic against the data's), and the resolved configuration
// next to them (config.resolved.json, by the experiment runner).
#include <ATen/ATen.h>
#include <c10/core/GradMode.h>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "interact2ar/autoregressive.h"
#include "interact2ar/baseline.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/evaluation/evaluator_checkpoint.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluation/report.h"
#include "interact2ar/evaluator.h"
#include "interact2ar/files.h"
#include "interact2ar/generation.h"
#include "interact2ar/io/npy.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/statistics.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/progress.h"
#include "interact2ar/render/bar_chart.h"
#include "interact2ar/render/stick_figure.h"
#include "interact2ar/render/viewer.h"
#include "interact2ar/sampling.h"
#include "interact2ar/seed.h"
#include "sections.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct EvaluatorRef {
  std::string name, checkpoint;
};

struct MethodSpec {
  std::string name;
  std::string type;                 // ground_truth | checkpoint | baseline
  nlohmann::json baseline;          // baseline plugin (type "baseline")
  std::string perturbation = "none";  // none | noise | trajectory_noise | swap_trajectories | move_and_turn
  double scale = 0.1;
  std::string checkpoint;
  std::string sampler = "auto";     // auto | whole | autoregressive
  SamplerSettings sampling = compared_as_made();
  std::string ddim_key_given;       // "steps", "guidance" or "eta" when the method sets one (a learned baseline refuses them)
  bool postprocess = true;
  // Methods are compared on the windows their models make: no seam blending unless asked for.
  static SamplerSettings compared_as_made() {
    SamplerSettings s;
    s.seam_blend_frames = 0;
    return s;
  }
  bool reference() const { return type == "ground_truth" && perturbation == "none"; }
};

struct Protocol {
  std::string split = "test";  // the split evaluated ("val" to choose sampling settings without touching the test split)
  int64_t frames = 0, sequences = 0, replications = 20, batch_size = 32, top_k = 3, diversity_pairs = 300;
  int64_t min_sequence_frames = 0;  // only sequences at least this long (set to `frames`: no crop is padded)
  int64_t multimodality_texts = 10, multimodality_samples = 5, multimodality_pairs = 10, sampling_batch = 16;
};

struct Transitions {
  bool enabled = false;
  int64_t sequences = 8, segments = 3, segment_frames = 60, window = 30, inpaint_frames = 10;
};

// Motions of one method: [N, T, P, D] world units with their [N, T] valid-frame masks.
using Motions = data::PaddedCrops;

// A random crop of `frames` of each sequence, padded, with its mask.
Motions crops(const std::vector<const data::MotionSequence*>& seqs, int64_t frames, at::Generator& gen) { return data::padded_crops(seqs, frames, &gen); }

// How far move_and_turn shifts a motion along each floor axis, at most.
constexpr float kMoveAndTurnMetres = 5.0f;

void perturb(Motions& m, const MethodSpec& method, const at::Tensor& dataset_std, at::Generator& gen) {
  if (method.perturbation == "noise" || method.perturbation == "trajectory_noise") {
    at::Tensor noise = at::randn(m.motion.sizes(), gen, at::kFloat) * dataset_std.to(at::kFloat) * method.scale;
    if (method.perturbation == "trajectory_noise") {
      noise.narrow(3, motion::kTrajectorySize, motion::kFeatures - motion::kTrajectorySize).zero_();
    }
    m.motion = m.motion + noise * m.valid.unsqueeze(-1).unsqueeze(-1).to(at::kFloat);
  } else if (method.perturbation == "move_and_turn") {
    // Each motion somewhere else in the room, facing elsewhere: what evaluation must not see.
    const int64_t N = m.motion.size(0);
    motion::GroundFrame elsewhere;
    elsewhere.yaw = at::rand({N}, gen, at::kFloat) * static_cast<float>(2 * M_PI);
    elsewhere.origin = (at::rand({N, 2}, gen, at::kFloat) * 2 - 1) * kMoveAndTurnMetres;
    m.motion = motion::from_ground_frame(m.motion, elsewhere) * m.valid.unsqueeze(-1).unsqueeze(-1).to(at::kFloat);
  } else if (method.perturbation == "swap_trajectories") {
    const at::Tensor t0 = m.motion.select(2, 0).narrow(-1, 0, motion::kTrajectorySize).clone();
    m.motion.select(2, 0).narrow(-1, 0, motion::kTrajectorySize).copy_(m.motion.select(2, 1).narrow(-1, 0, motion::kTrajectorySize));
    m.motion.select(2, 1).narrow(-1, 0, motion::kTrajectorySize).copy_(t0);
  }
}

// Where a generated method's motions come from: a checkpoint (CheckpointSource) or a baseline
// plugin (BaselineSource).
struct MotionSource {
  virtual ~MotionSource() = default;
  // One motion per prompt, [B, frames, P, D] world units.
  virtual at::Tensor sample(const std::vector<std::string>& prompts, int64_t frames, uint64_t seed, int64_t batch, ProgressBar* bar) = 0;
  // Multi-action sequences (schedules[i]: the texts of sequence i, `segment` frames each);
  // undefined when the method cannot continue a motion.
  virtual at::Tensor sample_schedule(const std::vector<std::vector<std::string>>& schedules, int64_t segment, int64_t inpaint, uint64_t seed,
                                     int64_t batch) = 0;
  nlohmann::json resolved;
};

// A loaded checkpoint and how it samples.
struct CheckpointSource : MotionSource {
  TrainedModel model;
  bool autoregressive = false;
  std::unique_ptr<MemoryStrategy> memory;
  SamplerSettings sampling;
  TrainedWindows trained;

  AutoregressiveOptions window_options(uint64_t seed) const { return sampling.window_options(trained, 1, seed); }
  SamplingOptions whole_options(int64_t frames, uint64_t seed) const { return sampling.whole_options(frames, 1, seed); }

  // One motion per prompt (autoregressive: one schedule per prompt; whole: batched).
  at::Tensor sample(const std::vector<std::string>& prompts, int64_t frames, uint64_t seed, int64_t batch, ProgressBar* bar) override {
    std::vector<at::Tensor> out;
    if (autoregressive) {
      const AutoregressiveModel m = autoregressive_model(model);
      for (size_t i = 0; i < prompts.size(); ++i) {
        const AutoregressiveOptions o = window_options(derive_seed(seed, "prompt-" + std::to_string(i)));
        out.push_back(sample_autoregressive(m, *memory, {{prompts[i], frames}}, {}, o)[0]);
        if (bar) bar->advance();
      }
      return at::stack(out);
    }
    for (size_t b0 = 0; b0 < prompts.size(); b0 += static_cast<size_t>(batch)) {
      const size_t b1 = std::min(prompts.size(), b0 + static_cast<size_t>(batch));
      const SamplingOptions o = whole_options(frames, derive_seed(seed, "batch-" + std::to_string(b0)));
      const at::Tensor x = sample_motions_for_prompts(model, std::vector<std::string>(prompts.begin() + static_cast<long>(b0), prompts.begin() + static_cast<long>(b1)), o);
      for (int64_t k = 0; k < x.size(0); ++k) out.push_back(x[k]);
      if (bar) bar->advance(static_cast<int64_t>(b1 - b0));
    }
    return at::stack(out);
  }

  // Multi-action sequences: schedules[i] is the texts of sequence i, `segment` frames each.
  at::Tensor sample_schedule(const std::vector<std::vector<std::string>>& schedules, int64_t segment, int64_t inpaint, uint64_t seed,
                             int64_t batch) override {
    std::vector<at::Tensor> out;
    if (autoregressive) {
      const AutoregressiveModel m = autoregressive_model(model);
      for (size_t i = 0; i < schedules.size(); ++i) {
        std::vector<PromptSegment> s;
        for (const std::string& t : schedules[i]) s.push_back({t, segment});
        const AutoregressiveOptions o = window_options(derive_seed(seed, "schedule-" + std::to_string(i)));
        out.push_back(sample_autoregressive(m, *memory, s, {}, o)[0]);
      }
      return at::stack(out);
    }
    // Inpainting: segment k is sampled `inpaint` frames longer, its first frames fixed to the end
    // of what came before; those frames are then dropped.
    for (size_t b0 = 0; b0 < schedules.size(); b0 += static_cast<size_t>(batch)) {
      const size_t b1 = std::min(schedules.size(), b0 + static_cast<size_t>(batch));
      at::Tensor so_far;
      for (size_t k = 0; k < schedules[b0].size(); ++k) {
        std::vector<std::string> prompts;
        for (size_t i = b0; i < b1; ++i) prompts.push_back(schedules[i][k]);
        const uint64_t segment_seed = derive_seed(seed, "segment-" + std::to_string(b0) + "-" + std::to_string(k));
        if (k == 0) {
          so_far = sample_motions_for_prompts(model, prompts, whole_options(segment, segment_seed));
        } else {
          const SamplingOptions o = whole_options(segment + inpaint, segment_seed);
          const at::Tensor known = so_far.narrow(1, so_far.size(1) - inpaint, inpaint);
          const at::Tensor next = sample_motions_for_prompts(model, prompts, o, known);
          so_far = at::cat({so_far, next.narrow(1, inpaint, segment)}, 1);
        }
      }
      for (int64_t i = 0; i < so_far.size(0); ++i) out.push_back(so_far[i]);
    }
    return at::stack(out);
  }
};

// A baseline plugin, prepared with the train split.
struct BaselineSource : MotionSource {
  std::unique_ptr<Baseline> baseline;
  at::Tensor sample(const std::vector<std::string>& prompts, int64_t frames, uint64_t seed, int64_t, ProgressBar* bar) override {
    const at::Tensor x = baseline->generate(prompts, frames, seed);
    if (x.dim() != 4 || x.size(0) != static_cast<int64_t>(prompts.size()) || x.size(1) != frames || x.size(2) != data::kInterXPersons || x.size(3) != motion::kFeatures) {
      throw DataError("baseline " + baseline->config().value("type", std::string("?")) + " returned motions of the wrong shape (expected [" +
                      std::to_string(prompts.size()) + ", " + std::to_string(frames) + ", " + std::to_string(data::kInterXPersons) + ", " +
                      std::to_string(motion::kFeatures) + "])");
    }
    if (bar) bar->advance(static_cast<int64_t>(prompts.size()));
    return x.to(at::kFloat);
  }
  at::Tensor sample_schedule(const std::vector<std::vector<std::string>>& schedules, int64_t segment, int64_t, uint64_t seed, int64_t) override {
    if (!baseline->can_continue()) return at::Tensor();
    at::Tensor so_far;
    for (size_t k = 0; k < schedules.front().size(); ++k) {
      std::vector<std::string> texts;
      for (const auto& s : schedules) texts.push_back(s[k]);
      const uint64_t sk = derive_seed(seed, "segment-" + std::to_string(k));
      so_far = k == 0 ? sample(texts, segment, sk, 0, nullptr) : at::cat({so_far, baseline->continue_motion(so_far, texts, segment, sk).to(at::kFloat)}, 1);
    }
    return so_far;
  }
};

std::unique_ptr<MotionSource> make_baseline(const MethodSpec& m, const PluginRegistry& registry, const std::string& pointer,
                                            const data::InterXDataset& ds) {
  auto s = std::make_unique<BaselineSource>();
  s->baseline = registry.create_as<Baseline>(m.baseline, pointer + "/baseline");
  const auto train = ds.splits.find("train");
  if (train == ds.splits.end()) {
    ConfigError e("a baseline method needs the dataset's train split (data.splits lacks \"train\")");
    e.set_pointer(pointer);
    throw e;
  }
  BaselineData data;
  data.train = &train->second.sequences;
  data.fps = static_cast<double>(ds.options.target_fps);
  s->baseline->prepare(data);
  s->resolved = {{"sampler", "baseline"}, {"baseline", s->baseline->config()}, {"can_continue", s->baseline->can_continue()}};
  return s;
}

// The value at `path` in a resolved configuration (null where absent).
nlohmann::json config_value(const nlohmann::json& config, std::initializer_list<const char*> path) {
  const nlohmann::json* j = &config;
  for (const char* key : path) {
    if (!j->is_object() || !j->contains(key)) return nullptr;
    j = &(*j)[key];
  }
  return *j;
}

// How a checkpoint was trained, in one line from its resolved configuration: what a reader needs
// to judge whether two rows were trained alike.
std::string training_recipe(const nlohmann::json& config) {
  auto text = [&](std::initializer_list<const char*> path, const std::string& otherwise) {
    const nlohmann::json v = config_value(config, path);
    return v.is_string() ? v.get<std::string>() : v.is_number() || v.is_boolean() ? v.dump() : otherwise;
  };
  std::ostringstream s;
  const bool baseline = !config_value(config, {"model", "baseline"}).is_null();
  const char* network = baseline ? "baseline" : "denoiser";
  s << text({"model", network, "type"}, "?") << " " << text({"model", network, "preset"}, "");
  const nlohmann::json pretraining = config_value(config, {"training", "text_pretraining", "steps"});
  if (pretraining.is_number() && pretraining.get<int64_t>() > 0) {
    s << "; text encoder pretrained " << pretraining.get<int64_t>() << " steps"
      << (config_value(config, {"training", "text_pretraining", "freeze"}) == true ? ", frozen" : ", fine-tuned");
  } else {
    s << "; text encoder trained with the model";
  }
  if (baseline) {
    const nlohmann::json stages = config_value(config, {"training", "stages"});
    s << "; stages " << (stages.is_object() ? stages.dump() : std::string("?"));
  } else {
    s << "; distance map " << text({"losses", "distance_map"}, "?");
  }
  s << "; batch " << text({"training", "batch_size"}, "?");
  const nlohmann::json window = config_value(config, {"training", "window_frames"});
  if (window.is_number() && window.get<int64_t>() > 0) {
    s << "; " << window.get<int64_t>() << "-frame windows, " << text({"training", "memory", "type"}, "?");
  } else {
    s << "; " << text({"training", "crop_frames"}, "?") << "-frame crops";
    const nlohmann::json closest = config_value(config, {"training", "closest_approach_crops"});
    if (closest.is_number() && closest.get<double>() > 0) s << " (closest approach " << closest.get<double>() << ")";
  }
  const nlohmann::json actions = config_value(config, {"data", "actions"});
  s << "; " << (actions.is_array() && !actions.empty() ? std::to_string(actions.size()) + " actions" : std::string("all actions"));
  return s.str();
}

std::unique_ptr<MotionSource> make_sampler(const MethodSpec& m, const PluginRegistry& registry, const std::string& pointer) {
  auto s = std::make_unique<CheckpointSource>();
  s->model = load_trained_model(m.checkpoint, registry);
  s->trained = trained_windows(s->model);
  s->autoregressive = m.sampler == "autoregressive" || (m.sampler == "auto" && s->trained.window_frames > 0);
  s->sampling = m.sampling;
  if (s->autoregressive) {
    s->memory = registry.create_as<MemoryStrategy>(m.sampling.resolved_memory(s->trained), pointer + "/memory");
  }
  s->resolved = {{"sampler", s->autoregressive ? "autoregressive" : "whole"}, {"window", s->sampling.resolved_window(s->trained)},
                 {"steps", s->sampling.resolved_steps(s->autoregressive)},
                 {"guidance", s->sampling.guidance}, {"eta", s->sampling.eta},
                 {"memory", s->autoregressive ? s->memory->config() : nlohmann::json(nullptr)},
                 {"seam_blend_frames", s->autoregressive ? s->sampling.seam_blend_frames : 0},
                 {"seam_anchor", s->autoregressive && s->sampling.seam_anchor},
                 {"seam_inpaint_frames", s->autoregressive ? s->sampling.seam_inpaint_frames : 0},
                 {"checkpoint_step", s->model.step}, {"recipe", training_recipe(s->model.config)}};
  if (s->model.baseline) {  // it decodes with its own method and settings, not DDIM's
    const nlohmann::json& b = s->model.baseline->config();
    s->resolved["baseline"] = b;
    s->resolved["steps"] = b.value("decoding_steps", nlohmann::json(nullptr));
    s->resolved["guidance"] = b.value("guidance", nlohmann::json(nullptr));
    s->resolved["eta"] = nullptr;
  }
  return s;
}

at::Tensor positions_of(const at::Tensor& motion) { return motion::forward_kinematics(motion.to(at::kDouble)).positions; }

// The row of the real reference crops in the motion statistics; no method may take its name.
const char* const kDataRow = "Data (real crops)";

// A set's motion statistics: per replication the mean over its motions (intervals), and per
// action the mean over every replication's motions of it.
struct StatisticsAccumulator {
  evaluation::Replications replications;
  std::map<int64_t, motion::StatisticsMean> per_action;

  // motions[i] is made for sequence i's text (its action); padded frames are left out.
  void add(const data::PaddedCrops& set, const std::vector<const data::MotionSequence*>& seqs, double fps) {
    motion::StatisticsMean replication;
    for (int64_t i = 0; i < set.motion.size(0); ++i) {
      const int64_t frames = set.valid[i].sum().item<int64_t>();
      if (frames < 4) continue;
      const motion::MotionStatistics s = motion::motion_statistics(positions_of(set.motion[i].narrow(0, 0, frames)), fps);
      replication.add(s);
      per_action[data::parse_action(seqs[static_cast<size_t>(i)]->id)].add(s);
    }
    evaluation::MetricValues values;
    const motion::MotionStatistics mean = replication.mean();
    for (const std::string& key : motion::statistics_keys()) values[key] = motion::statistic(mean, key);
    replications.add(values);
  }
  nlohmann::json per_action_json() const {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [action, mean] : per_action) {
      const auto& names = data::interx_actions();
      const std::string name = action >= 0 && action < static_cast<int64_t>(names.size()) ? names[static_cast<size_t>(action)] : std::to_string(action);
      j[name] = mean.mean().to_json();
      j[name]["motions"] = mean.count();
    }
    return j;
  }
};

// Window of the jerk curve [T-3] centred on frame `boundary`, `w` values (clamped into range).
at::Tensor jerk_window(const at::Tensor& curve, int64_t boundary, int64_t w) {
  const int64_t n = curve.size(0);
  const int64_t start = std::max<int64_t>(0, std::min(boundary - w / 2, n - w));
  return curve.narrow(0, start, std::min(w, n));
}

class EvaluateJob : public Job {
 public:
  EvaluateJob(data::InterXOptions data, std::vector<EvaluatorRef> evaluators, std::vector<MethodSpec> methods, Protocol protocol,
              Transitions transitions, nlohmann::json postprocess, std::string title)
      : data_(std::move(data)), evaluators_(std::move(evaluators)), methods_(std::move(methods)), p_(protocol), tr_(transitions),
        postprocess_(std::move(postprocess)), title_(std::move(title)) {}

  // The phases: the test set and the evaluators, the reference (texts, and per replication the
  // real crops and their embeddings), the transition schedules, then per method R replications
  // of its motions and metrics, then tables, findings and the side-by-side picture.
  nlohmann::json run(const RunContext& context) override {
    const auto t_start = Clock::now();
    c10::NoGradGuard no_grad;
    const data::InterXDataset ds = data::load_interx(data_);
    Evaluation ev{context, ds, test_sequences(ds)};
    ev.evaluators = load_evaluators(*context.registry);
    ev.frames = p_.frames > 0 ? p_.frames : ev.evaluators.front().frames;
    check_evaluators(ev);
    ev.fps = static_cast<double>(data_.target_fps);
    embed_reference(ev);
    ev.chain = PostprocessChain::build(*context.registry, postprocess_, "/postprocess");
    if (tr_.enabled) plan_transitions(ev);
    nlohmann::json results = nlohmann::json::object(), timings = nlohmann::json::object(), samplers = nlohmann::json::object();
    nlohmann::json per_action = {{kDataRow, ev.data_statistics.per_action_json()}};
    results[kDataRow] = {{"motion", ev.data_statistics.replications.to_json()}};
    std::vector<render::SheetStrip> strips;
    for (size_t mi = 0; mi < methods_.size(); ++mi) {
      const MethodSpec& method = methods_[mi];
      const auto t_method = Clock::now();
      MethodResult r = evaluate_method(ev, mi, "/methods/" + std::to_string(mi));
      if (!r.sampler.is_null()) samplers[method.name] = r.sampler;
      results[method.name] = std::move(r.metrics);
      per_action[method.name] = std::move(r.per_action);
      timings[method.name] = {{"generation_s", r.generation_seconds}, {"evaluation_s", seconds_since(t_method) - r.generation_seconds}};
      strips.push_back({r.first_motion, method.name});
      log_info("evaluate: ", method.name, " done (generation ", r.generation_seconds, " s)");
    }
    const std::vector<std::string> found = all_findings(ev, results);
    const double total = seconds_since(t_start);
    write_json_atomic(context.output_dir / "results.json",
                      {{"title", title_}, {"sequences", ev.N()}, {"frames", ev.frames}, {"fps", ev.fps}, {"replications", p_.replications},
                       {"results", results}, {"motion_per_action", per_action}, {"timings_s", timings}, {"samplers", samplers},
                       {"reference_jerk", ev.reference_jerk},
                       {"findings", found}, {"total_s", total}});
    write_file_atomic(context.output_dir / "table.md", markdown_report(ev, results, per_action, samplers, timings));
    write_file_atomic(context.output_dir / "table.csv", csv_report(results));
    write_file_atomic(context.output_dir / "findings.md", findings_report(found));
    render_side_by_side(ev, strips);
    plot_statistics(ev, per_action);
    return summary_row(ev, results, total);
  }

 private:
  // What the phases share.
  struct Evaluation {
    Evaluation(const RunContext& c, const data::InterXDataset& d, std::vector<const data::MotionSequence*> s)
        : context(c), ds(d), seqs(std::move(s)) {}
    const RunContext& context;
    const data::InterXDataset& ds;
    std::vector<const data::MotionSequence*> seqs;  // the test sequences used
    std::vector<TrainedEvaluator> evaluators;
    int64_t frames = 0;
    double fps = 30;
    std::vector<std::string> texts, mm_texts;   // one description per sequence; the MultiModality ones
    std::vector<int64_t> captions;               // caption ids of texts (R-Precision batches)
    std::vector<at::Tensor> text_emb;            // per evaluator
    std::vector<std::vector<at::Tensor>> real_emb;  // [replication][evaluator]
    PostprocessChain chain;
    std::vector<std::vector<std::vector<std::string>>> schedules;  // transitions: [replication][sequence] texts
    std::vector<at::Tensor> real_jerk;  // transitions: jerk curves [T-3, P] of the test sequences long enough for a window
    double reference_jerk = 0;
    StatisticsAccumulator data_statistics;  // of the real reference crops
    int64_t N() const { return static_cast<int64_t>(seqs.size()); }
  };

  // One replication of one method: its set, the MultiModality samples, the transition sequences.
  struct ReplicationMotions {
    Motions set;
    at::Tensor mm_motion;          // [K * S, T, P, D], undefined without MultiModality
    at::Tensor transition_motion;  // undefined without transitions (or a method that cannot continue)
  };

  struct MethodResult {
    nlohmann::json metrics = nlohmann::json::object();  // {evaluator | "jerk": {metric: Interval JSON}}
    nlohmann::json sampler;                             // the sampler's resolved settings (null for the ground truth)
    nlohmann::json per_action;                          // motion statistics per action (StatisticsAccumulator)
    at::Tensor first_motion;                            // replication 0's first motion, for the picture
    double generation_seconds = 0;
  };

  std::vector<const data::MotionSequence*> test_sequences(const data::InterXDataset& ds) const {
    const auto split = ds.splits.find(p_.split);
    if (split == ds.splits.end() || split->second.sequences.empty()) {
      DataError e("the dataset has no " + p_.split + " sequences to evaluate on (protocol.split)");
      e.set_file(data_.root);
      throw e;
    }
    std::vector<const data::MotionSequence*> seqs;
    for (const auto& s : split->second.sequences) {
      if (p_.sequences > 0 && static_cast<int64_t>(seqs.size()) >= p_.sequences) break;
      if (s.motion.size(0) < p_.min_sequence_frames) continue;
      seqs.push_back(&s);
    }
    if (static_cast<int64_t>(seqs.size()) < p_.batch_size) {
      const std::string at_least = p_.min_sequence_frames > 0 ? " of at least " + std::to_string(p_.min_sequence_frames) + " frames (protocol.min_sequence_frames)" : "";
      DataError e("the " + p_.split + " split has " + std::to_string(seqs.size()) + " sequences" + at_least +
                  ", R-Precision needs at least protocol.batch_size = " + std::to_string(p_.batch_size));
      e.set_file(data_.root);
      throw e;
    }
    return seqs;
  }

  std::vector<TrainedEvaluator> load_evaluators(const PluginRegistry& registry) const {
    std::vector<TrainedEvaluator> evaluators;
    for (const EvaluatorRef& r : evaluators_) evaluators.push_back(load_trained_evaluator(r.checkpoint, registry));
    return evaluators;
  }

  void check_evaluators(const Evaluation& ev) const {
    for (size_t e = 0; e < ev.evaluators.size(); ++e) {
      if (ev.evaluators[e].frames != ev.frames) {
        log_warn("evaluate: evaluator ", evaluators_[e].name, " was trained on ", ev.evaluators[e].frames, "-frame crops, motions here have ", ev.frames);
      }
      if (std::abs(ev.evaluators[e].fps - static_cast<double>(data_.target_fps)) > 1e-9) {
        ConfigError err("evaluator " + evaluators_[e].name + " was trained at " + std::to_string(ev.evaluators[e].fps) + " fps, the data is at " +
                        std::to_string(data_.target_fps));
        err.set_pointer("/evaluators");
        throw err;
      }
    }
  }

  // The texts (one description per test sequence, drawn with the seed) and their embeddings, and
  // per replication the real reference (a random crop of every sequence) embedded; replication
  // 0's features are written out.
  void embed_reference(Evaluation& ev) const {
    at::Generator text_gen = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/texts"));
    for (const auto* s : ev.seqs) {
      ev.texts.push_back(s->texts[static_cast<size_t>(at::randint(0, static_cast<int64_t>(s->texts.size()), {1}, text_gen).item<int64_t>())]);
    }
    ev.captions = evaluation::caption_ids(ev.texts);
    ev.mm_texts.assign(ev.texts.begin(), ev.texts.begin() + std::min<int64_t>(ev.N(), p_.multimodality_texts));
    for (size_t e = 0; e < ev.evaluators.size(); ++e) {
      ev.text_emb.push_back(embed_texts(*ev.evaluators[e].evaluator, ev.texts));
      write_features(ev.context.output_dir, evaluators_[e].name, "text", ev.text_emb.back());
    }
    for (int64_t r = 0; r < p_.replications; ++r) {
      at::Generator ref_gen = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/reference/replication-" + std::to_string(r)));
      const Motions reference = data::in_first_ground_frame(crops(ev.seqs, ev.frames, ref_gen));
      ev.data_statistics.add(reference, ev.seqs, ev.fps);
      std::vector<at::Tensor> embedded;
      for (size_t e = 0; e < ev.evaluators.size(); ++e) {
        embedded.push_back(embed_motions(*ev.evaluators[e].evaluator, reference));
        if (r == 0) write_features(ev.context.output_dir, evaluators_[e].name, "real", embedded.back());
      }
      ev.real_emb.push_back(std::move(embedded));
    }
  }

  // Per replication, sequences of `segments` test descriptions of different actions; the jerk
  // curves of the test sequences (the ground-truth row's windows) and their mean (the AUJ reference).
  void plan_transitions(Evaluation& ev) const {
    for (int64_t r = 0; r < p_.replications; ++r) {
      at::Generator g = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/transitions/replication-" + std::to_string(r)));
      std::vector<std::vector<std::string>> schedules;
      for (int64_t i = 0; i < tr_.sequences; ++i) {
        std::vector<std::string> s;
        int64_t previous_action = -1;
        for (int64_t k = 0; k < tr_.segments; ++k) {
          int64_t pick = 0;
          for (int tries = 0; tries < 64; ++tries) {  // a different action from the one before, when there is one
            pick = at::randint(0, ev.N(), {1}, g).item<int64_t>();
            if (data::parse_action(ev.seqs[static_cast<size_t>(pick)]->id) != previous_action) break;
          }
          previous_action = data::parse_action(ev.seqs[static_cast<size_t>(pick)]->id);
          s.push_back(ev.texts[static_cast<size_t>(pick)]);
        }
        schedules.push_back(s);
      }
      ev.schedules.push_back(std::move(schedules));
    }
    double sum = 0;
    int64_t count = 0;
    for (const auto* s : ev.seqs) {
      const at::Tensor c = evaluation::jerk_curves(positions_of(s->motion));
      if (c.size(0) == 0) continue;
      sum += c.mean().item<double>();
      ++count;
      if (c.size(0) >= tr_.window) ev.real_jerk.push_back(c);
    }
    ev.reference_jerk = count > 0 ? sum / static_cast<double>(count) : 0.0;
    if (ev.real_jerk.empty()) log_warn("evaluate: no test sequence is long enough for a ", tr_.window, "-frame jerk window: no ground-truth PJ / AUJ");
  }

  // R replications: each a fresh set of motions (ground truth: fresh crops), embedded by every
  // evaluator and scored; the replications' values summarised as intervals.
  MethodResult evaluate_method(const Evaluation& ev, size_t method_index, const std::string& pointer) const {
    const MethodSpec& method = methods_[method_index];
    MethodResult out;
    std::unique_ptr<MotionSource> source;
    if (method.type != "ground_truth") {
      const PluginRegistry& registry = *ev.context.registry;
      source = method.type == "baseline" ? make_baseline(method, registry, pointer, ev.ds) : make_sampler(method, registry, pointer);
      out.sampler = source->resolved;
    }
    const bool multimodality = source && p_.multimodality_samples >= 2 && !ev.mm_texts.empty();
    const int64_t per_replication = ev.N() + (multimodality ? static_cast<int64_t>(ev.mm_texts.size()) * p_.multimodality_samples : 0);
    ProgressOptions po;
    po.unit = "motion";
    ProgressBar bar("evaluate " + method.name, p_.replications * per_replication, po);
    std::vector<evaluation::Replications> scores(ev.evaluators.size());
    evaluation::Replications jerk;
    StatisticsAccumulator statistics;
    for (int64_t r = 0; r < p_.replications; ++r) {
      const auto t_generate = Clock::now();
      const ReplicationMotions motions = source ? sample_replication(ev, method, *source, r, multimodality, bar) : ground_truth_replication(ev, method, r, bar);
      out.generation_seconds += seconds_since(t_generate);
      if (r == 0) out.first_motion = motions.set.motion[0];
      statistics.add(motions.set, ev.seqs, ev.fps);
      for (size_t e = 0; e < ev.evaluators.size(); ++e) {
        const at::Tensor features = embed_motions(*ev.evaluators[e].evaluator, motions.set);
        scores[e].add(replication_scores(ev, e, r, features, motions));
        if (r == 0) {
          write_features(ev.context.output_dir, evaluators_[e].name, "methods/" + std::to_string(method_index) + "_" + file_name_slug(method.name),
                         features);
        }
      }
      if (motions.transition_motion.defined()) {
        jerk.add(jerk_values(generated_jerk_windows(motions.transition_motion), ev.reference_jerk));
      } else if (tr_.enabled && method.reference() && !ev.real_jerk.empty()) {
        jerk.add(jerk_values(real_jerk_windows(ev, r), ev.reference_jerk));
      }
    }
    bar.finish();
    for (size_t e = 0; e < ev.evaluators.size(); ++e) out.metrics[evaluators_[e].name] = scores[e].to_json();
    if (jerk.count() > 0) out.metrics["jerk"] = jerk.to_json();
    out.metrics["motion"] = statistics.replications.to_json();
    out.per_action = statistics.per_action_json();
    return out;
  }

  ReplicationMotions ground_truth_replication(const Evaluation& ev, const MethodSpec& method, int64_t r, ProgressBar& bar) const {
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/ground_truth/replication-" + std::to_string(r)));
    ReplicationMotions out;
    out.set = crops(ev.seqs, ev.frames, gen);
    perturb(out.set, method, ev.ds.std, gen);
    out.set = data::in_first_ground_frame(out.set);
    bar.advance(ev.N());
    return out;
  }

  ReplicationMotions sample_replication(const Evaluation& ev, const MethodSpec& method, MotionSource& source, int64_t r, bool multimodality,
                                        ProgressBar& bar) const {
    const std::string prefix = "evaluate/" + method.name + "/replication-" + std::to_string(r);
    auto postprocessed = [&](const at::Tensor& x) { return method.postprocess ? refine(ev.chain, x, ev.fps) : x; };
    auto in_frame = [&](const at::Tensor& x) { return motion::in_first_ground_frame(x); };
    ReplicationMotions out;
    out.set = Motions{in_frame(postprocessed(source.sample(ev.texts, ev.frames, derive_seed(ev.context.seed, prefix + "/set"), p_.sampling_batch, &bar))),
                      at::ones({ev.N(), ev.frames}, at::kBool)};
    if (multimodality) {
      std::vector<std::string> repeated;
      for (const std::string& t : ev.mm_texts)
        for (int64_t s = 0; s < p_.multimodality_samples; ++s) repeated.push_back(t);
      out.mm_motion = in_frame(postprocessed(source.sample(repeated, ev.frames, derive_seed(ev.context.seed, prefix + "/multimodality"), p_.sampling_batch, &bar)));
    }
    if (tr_.enabled) {
      out.transition_motion = source.sample_schedule(ev.schedules[static_cast<size_t>(r)], tr_.segment_frames, tr_.inpaint_frames,
                                                     derive_seed(ev.context.seed, prefix + "/transitions"), p_.sampling_batch);
      if (out.transition_motion.defined()) out.transition_motion = postprocessed(out.transition_motion);
    }
    return out;
  }

  // One replication's distribution metrics under evaluator e, from the set's embeddings
  // `features` (the same random batching and pairs for every method in replication r).
  evaluation::MetricValues replication_scores(const Evaluation& ev, size_t e, int64_t r, const at::Tensor& features,
                                              const ReplicationMotions& motions) const {
    Evaluator& evaluator = *ev.evaluators[e].evaluator;
    evaluation::ReplicationFeatures f;
    f.generated = features;
    f.texts = ev.text_emb[e];
    f.captions = ev.captions;
    f.real = ev.real_emb[static_cast<size_t>(r)][e];
    if (motions.mm_motion.defined()) {
      const Motions m{motions.mm_motion, at::ones({motions.mm_motion.size(0), ev.frames}, at::kBool)};
      f.samples = embed_motions(evaluator, m).view({static_cast<int64_t>(ev.mm_texts.size()), p_.multimodality_samples, -1});
    }
    evaluation::MetricOptions mo;
    mo.batch_size = p_.batch_size;
    mo.top_k = p_.top_k;
    mo.diversity_pairs = p_.diversity_pairs;
    mo.multimodality_pairs = p_.multimodality_pairs;
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/metrics/" + evaluators_[e].name + "/replication-" + std::to_string(r)));
    return evaluation::replication_metrics(f, mo, gen);
  }

  // The jerk windows [rows, W] of generated multi-action sequences: one row per person and
  // action change, centred on the change.
  at::Tensor generated_jerk_windows(const at::Tensor& motions) const {
    std::vector<at::Tensor> windows;
    for (int64_t i = 0; i < motions.size(0); ++i) {
      const at::Tensor curves = evaluation::jerk_curves(positions_of(motions[i]));  // [T-3, P]
      for (int64_t k = 1; k < tr_.segments; ++k) windows.push_back(jerk_window(curves, k * tr_.segment_frames, tr_.window).t());
    }
    return at::cat(windows);
  }

  // The ground truth's windows: as many as a method's, each at a random place of a random test
  // sequence (Inter-X sequences hold one action each, so these are real motion, not action changes).
  at::Tensor real_jerk_windows(const Evaluation& ev, int64_t r) const {
    at::Generator g = at::detail::createCPUGenerator(derive_seed(ev.context.seed, "evaluate/ground_truth/jerk/replication-" + std::to_string(r)));
    std::vector<at::Tensor> windows;
    for (int64_t i = 0; i < tr_.sequences * (tr_.segments - 1); ++i) {
      const at::Tensor& c = ev.real_jerk[static_cast<size_t>(at::randint(0, static_cast<int64_t>(ev.real_jerk.size()), {1}, g).item<int64_t>())];
      const int64_t start = at::randint(0, c.size(0) - tr_.window + 1, {1}, g).item<int64_t>();
      windows.push_back(c.narrow(0, start, tr_.window).t());
    }
    return at::cat(windows);
  }

  static evaluation::MetricValues jerk_values(const at::Tensor& windows, double reference) {
    const evaluation::JerkMetrics j = evaluation::jerk_metrics(windows, reference);
    return {{"pj", j.peak}, {"auj", j.area}};
  }

  std::vector<evaluation::ReportRow> report_rows() const {
    std::vector<evaluation::ReportRow> rows;
    for (const MethodSpec& m : methods_) rows.push_back({m.name, m.reference()});
    return rows;
  }

  std::vector<std::string> all_findings(const Evaluation& ev, const nlohmann::json& results) const {
    std::vector<std::string> out;
    for (size_t e = 0; e < ev.evaluators.size(); ++e) {
      for (std::string& s : evaluation::findings(report_rows(), results, evaluators_[e].name, evaluation::distribution_columns(), "Under evaluator " + evaluators_[e].name))
        out.push_back(std::move(s));
    }
    if (tr_.enabled) {
      for (std::string& s : evaluation::findings(report_rows(), results, "jerk", evaluation::jerk_columns(), "At the transitions")) out.push_back(std::move(s));
    }
    for (std::string& s : evaluation::findings(statistics_rows(), results, "motion", evaluation::statistics_columns(), "In the motion statistics"))
      out.push_back(std::move(s));
    return out;
  }

  std::string protocol_caption(const Evaluation& ev) const {
    std::string actions = "all actions";
    if (!data_.actions.empty()) {
      actions = std::to_string(data_.actions.size()) + " actions (";
      for (size_t i = 0; i < data_.actions.size(); ++i) actions += (i ? ", " : "") + data_.actions[i];
      actions += ")";
    }
    std::ostringstream md;
    const std::string long_enough = p_.min_sequence_frames > 0 ? " (those of at least " + std::to_string(p_.min_sequence_frames) + " frames)" : "";
    md << ev.N() << " " << p_.split << " sequences" << long_enough << " of " << data_.root << ", " << actions << ", " << ev.frames << " frames at " << data_.target_fps
       << " fps, every set in the ground frame of person 1's first frame. " << p_.replications
       << " replications, each a fresh set of motions per method (ground truth: fresh random crops; the real reference for FID: other fresh crops); "
       << "mean ± 1.96 s/√R over replications. R-Precision: texts rank the motions of batches of " << p_.batch_size
       << " without a repeated caption. Diversity: " << p_.diversity_pairs << " random pairs of the " << ev.N()
       << " motions. MultiModality: " << std::min<int64_t>(ev.N(), p_.multimodality_texts) << " texts × " << p_.multimodality_samples << " samples, "
       << p_.multimodality_pairs << " pairs per text. Bold: the best non-reference value (Diversity: closest to the ground truth); †: not "
       << "significantly different from it (Welch's t-test over replications, p ≥ " << evaluation::kSignificance << ").\n\n";
    return md.str();
  }

  // Every row's source and sampling settings, so the table says how each row was made.
  std::string rows_table(const nlohmann::json& samplers) const {
    std::ostringstream md;
    md << "| Method | source | sampler | DDIM steps | guidance | eta | memory | trained steps | training |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const MethodSpec& m : methods_) {
      if (!samplers.contains(m.name)) {
        md << "| " << m.name << " | ground truth" << (m.perturbation == "none" ? "" : ", " + m.perturbation) << " | – | – | – | – | – | – | – |\n";
        continue;
      }
      const nlohmann::json& s = samplers[m.name];
      auto field = [&](const char* key) { return s.contains(key) && !s[key].is_null() ? s[key].dump() : std::string("–"); };
      const std::string memory = s.contains("memory") && s["memory"].is_object() ? s["memory"].value("type", std::string("?")) : "–";
      md << "| " << m.name << " | " << (m.type == "baseline" ? m.baseline.value("type", std::string("baseline")) : m.checkpoint) << " | "
         << s.value("sampler", std::string("?")) << " | " << field("steps") << " | " << field("guidance") << " | " << field("eta") << " | " << memory
         << " | " << field("checkpoint_step") << " | " << s.value("recipe", std::string("–")) << " |\n";
    }
    return md.str() + "\n";
  }

  // The motion statistics' rows: the data (the reference), then every method.
  std::vector<evaluation::ReportRow> statistics_rows() const {
    std::vector<evaluation::ReportRow> rows = {{kDataRow, true}};
    for (const MethodSpec& m : methods_) rows.push_back({m.name, false});
    return rows;
  }

  // The actions evaluated, in the dataset's order, with their names.
  static std::vector<std::string> evaluated_actions(const nlohmann::json& per_action) {
    std::vector<std::string> actions;
    for (const std::string& name : data::interx_actions())
      if (per_action[kDataRow].contains(name)) actions.push_back(name);
    return actions;
  }

  // Per action, each row's mean joint speed and its ratio to the data's: whether a method moves
  // like the data action by action, not only on average.
  std::string speed_per_action_table(const nlohmann::json& per_action) const {
    const std::string key = motion::statistics_keys().front();
    std::ostringstream md;
    md << "| Action | motions | " << kDataRow;
    for (const MethodSpec& m : methods_) md << " | " << m.name;
    md << " |\n|---|---|---";
    for (size_t i = 0; i < methods_.size(); ++i) md << "|---";
    md << "|\n";
    for (const std::string& action : evaluated_actions(per_action)) {
      const double data_speed = per_action[kDataRow][action][key].get<double>();
      char cell[64];
      std::snprintf(cell, sizeof cell, "%.3f", data_speed);
      md << "| " << action << " | " << per_action[kDataRow][action]["motions"].get<int64_t>() << " | " << cell;
      for (const MethodSpec& m : methods_) {
        const nlohmann::json& a = per_action[m.name];
        if (!a.contains(action)) {
          md << " | –";
          continue;
        }
        const double v = a[action][key].get<double>();
        std::snprintf(cell, sizeof cell, "%.3f (%.2f×)", v, data_speed > 0 ? v / data_speed : 0.0);
        md << " | " << cell;
      }
      md << " |\n";
    }
    return md.str();
  }

  std::string statistics_report(const nlohmann::json& results, const nlohmann::json& per_action) const {
    std::ostringstream md;
    md << "## Motion statistics\n\nOn global joint positions of every set (" << kDataRow << ": the real reference crops of each replication): "
       << "mean joint speed, acceleration and jerk over the 55 joints, the per-frame largest jerk's median and 95th percentile (largest joint, "
       << "L1 over xyz), horizontal foot speed on detected contact frames, the lowest joint's depth below the floor, the deepest "
       << "overlap of the two people's body capsules, the closest distance between their joints. Bold: closest to the data; "
       << "†: not significantly different from the bold value. Per action and per statistic in results.json (motion_per_action) and "
       << "motion_statistics/<statistic>.png.\n\n";
    md << evaluation::markdown_table(statistics_rows(), results, "motion", evaluation::statistics_columns()) << "\n";
    md << "Mean joint speed (m/s) per action, pooled over the replications' motions, with each method's ratio to the data's:\n\n"
       << speed_per_action_table(per_action) << "\n";
    return md.str();
  }

  // motion_statistics/<key>.png: per action, the data's statistic and every method's, as bars.
  void plot_statistics(const Evaluation& ev, const nlohmann::json& per_action) const {
    const std::vector<std::string> actions = evaluated_actions(per_action);
    for (const evaluation::ReportColumn& column : evaluation::statistics_columns()) {
      std::vector<render::BarSeries> series;
      for (const evaluation::ReportRow& row : statistics_rows()) {
        render::BarSeries s{row.name, {}};
        for (const std::string& action : actions) {
          const nlohmann::json& a = per_action[row.name];
          s.values.push_back(a.contains(action) ? a[action][column.key].get<double>() : NAN);
        }
        series.push_back(std::move(s));
      }
      render::BarChartOptions o;
      o.title = column.label + " per action";
      render::write_bar_chart(actions, series, o, ev.context.output_dir / "motion_statistics" / (column.key + ".png"));
    }
  }

  std::string markdown_report(const Evaluation& ev, const nlohmann::json& results, const nlohmann::json& per_action, const nlohmann::json& samplers,
                              const nlohmann::json& timings) const {
    std::ostringstream md;
    md << "# " << title_ << "\n\n" << protocol_caption(ev) << rows_table(samplers);
    for (size_t e = 0; e < ev.evaluators.size(); ++e) {
      md << "## Evaluator " << evaluators_[e].name << " (" << ev.evaluators[e].evaluator->input_name() << ", " << evaluators_[e].checkpoint << ")\n\n";
      md << evaluation::markdown_table(report_rows(), results, evaluators_[e].name, evaluation::distribution_columns()) << "\n";
    }
    if (tr_.enabled) {
      md << "## Transitions: Peak Jerk and Area Under Jerk\n\n" << tr_.sequences << " sequences of " << tr_.segments << " actions × "
         << tr_.segment_frames << " frames per replication; windows of " << tr_.window
         << " frames centred on each action change; jerk in FlowMDM's per-frame units (m/frame³, L1 over xyz, maximum over joints, "
         << "each person a curve). Ground truth: as many windows at random places of the evaluated sequences. AUJ reference: their "
         << "mean jerk, " << ev.reference_jerk << ".\n\n";
      md << evaluation::markdown_table(report_rows(), results, "jerk", evaluation::jerk_columns()) << "\n";
    }
    md << statistics_report(results, per_action);
    md << "Timings (s, all replications):\n\n| Method | generation | evaluation |\n|---|---|---|\n";
    for (const MethodSpec& m : methods_) {
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %.1f | %.1f |\n", m.name.c_str(), timings[m.name]["generation_s"].get<double>(),
                    timings[m.name]["evaluation_s"].get<double>());
      md << line;
    }
    return md.str();
  }

  std::string findings_report(const std::vector<std::string>& found) const {
    std::string md = "# Findings: " + title_ + "\n\nWritten by the evaluate job from results.json; each sentence carries the numbers it rests on "
                     "(mean ± 1.96 s/√R; Welch's t-test over replications, significant at p < " + std::to_string(evaluation::kSignificance).substr(0, 4) + ").\n\n";
    for (const std::string& s : found) md += s + "\n";
    return md;
  }

  // side_by_side.png: replication 0's motion for the first test text, one strip per method.
  void render_side_by_side(const Evaluation& ev, const std::vector<render::SheetStrip>& strips) const {
    render::StripSheetOptions o;
    o.frames = 6;
    o.columns = 1;
    o.title = "\"" + ev.texts.front() + "\"";
    render::render_strip_sheet(strips, ev.context.output_dir / "side_by_side.png", o);
    std::vector<render::ViewerPanel> panels;
    for (const render::SheetStrip& strip : strips) {
      render::ViewerPanel panel;
      panel.title = strip.label;
      panel.motion = strip.motion;
      panel.fps = ev.fps;
      panel.texts = {ev.texts.front()};
      panels.push_back(std::move(panel));
    }
    render::write_viewer_if_available(ev.context.output_dir / "side_by_side.html", std::move(panels), o.title);
  }

  std::string csv_report(const nlohmann::json& results) const {
    std::ostringstream csv;
    csv << "method,evaluator,metric,mean,ci95,replications\n";
    for (const MethodSpec& m : methods_) {
      for (const auto& [group, metrics] : results[m.name].items()) {
        for (const auto& [key, value] : metrics.items()) {
          csv << '"' << m.name << "\"," << group << "," << key << "," << value["mean"].get<double>() << "," << value["ci95"].get<double>() << ","
              << value["replications"].get<int64_t>() << "\n";
        }
      }
    }
    return csv.str();
  }

  nlohmann::json summary_row(const Evaluation& ev, const nlohmann::json& results, double total) const {
    nlohmann::json summary = {{"methods", static_cast<int64_t>(methods_.size())}, {"evaluators", static_cast<int64_t>(ev.evaluators.size())},
                              {"sequences", ev.N()}, {"seconds", total}, {"table", (ev.context.output_dir / "table.md").string()}};
    // The headline numbers flat, so a sweep's summary.md is itself a table (Table 3).
    for (const MethodSpec& m : methods_) {
      for (const auto& [group, metrics] : results[m.name].items()) {
        for (const char* key : {"r_precision_top3", "fid", "mm_dist", "pj", "auj"}) {
          if (metrics.contains(key)) summary[m.name + " " + group + " " + key] = metrics[key]["mean"].get<double>();
        }
      }
    }
    return summary;
  }

  static at::Tensor embed_texts(Evaluator& e, const std::vector<std::string>& texts) {
    std::vector<at::Tensor> out;
    for (size_t b = 0; b < texts.size(); b += 64) {
      out.push_back(e.embed_text(std::vector<std::string>(texts.begin() + static_cast<long>(b), texts.begin() + static_cast<long>(std::min(texts.size(), b + 64)))));
    }
    return at::cat(out).to(at::kDouble);
  }
  static at::Tensor embed_motions(Evaluator& e, const Motions& m) {
    std::vector<at::Tensor> out;
    for (int64_t b = 0; b < m.motion.size(0); b += 64) {
      const int64_t n = std::min<int64_t>(64, m.motion.size(0) - b);
      out.push_back(e.embed_motion(m.motion.narrow(0, b, n), m.valid.narrow(0, b, n)));
    }
    return at::cat(out).to(at::kDouble);
  }
  // features/<evaluator>/<name>.npy (float32 [N, E]): the same numbers through `interact2ar
  // metrics`, or into another codebase's metric scripts.
  static void write_features(const fs::path& out, const std::string& evaluator, const std::string& name, const at::Tensor& features) {
    // write_npy writes atomically and creates the folders.
    io::write_npy(out / "features" / file_name_slug(evaluator) / (name + ".npy"), io::NpyArray::from_tensor(features.to(at::kFloat).contiguous()));
  }
  static at::Tensor refine(const PostprocessChain& chain, const at::Tensor& motions, double fps) {
    if (chain.empty()) return motions;
    std::vector<at::Tensor> out;
    for (int64_t i = 0; i < motions.size(0); ++i) out.push_back(chain.apply(motions[i], fps).motion);
    return at::stack(out);
  }
  data::InterXOptions data_;
  std::vector<EvaluatorRef> evaluators_;
  std::vector<MethodSpec> methods_;
  Protocol p_;
  Transitions tr_;
  nlohmann::json postprocess_;
  std::string title_;
};

MethodSpec read_method(const nlohmann::json& j, const std::string& pointer, const PluginRegistry& registry, nlohmann::json& resolved) {
  OptionReader r(j, pointer, "method");
  MethodSpec m;
  m.name = r.require<std::string>("name", "the row's name in the tables");
  m.type = r.choice("type", "checkpoint", {"ground_truth", "checkpoint", "baseline"},
                    "where the motions come from: the ground truth, a trained checkpoint, or a baseline plugin");
  if (m.type == "ground_truth") {
    m.perturbation = r.choice("perturbation", m.perturbation, {"none", "noise", "trajectory_noise", "swap_trajectories", "move_and_turn"},
                              "ground truth as it is, with Gaussian noise (scale x the dataset's std) on the whole representation or on the trajectory (root translation and orientation) only, with the two people's trajectories swapped, or each motion moved and turned in the room (which evaluation must not see)");
    m.scale = r.get<double>("scale", m.scale, "noise scale relative to the dataset's per-feature std", Bounds::at_least(0));
  } else if (m.type == "baseline") {
    m.baseline = registry.resolve(r.raw("baseline", nullptr, "the baseline plugin and its options"), pointer + "/baseline", PluginKind::kBaseline);
    r.set_resolved("baseline", m.baseline);
    m.postprocess = r.get<bool>("postprocess", m.postprocess, "apply the experiment's postprocess chain to this method's samples");
  } else {
    m.checkpoint = r.require<std::string>("checkpoint", "checkpoint.pt of a trained model (interact2ar train)");
    m.sampler = r.choice("sampler", m.sampler, {"auto", "whole", "autoregressive"},
                         "whole sequences, window by window with memory, or auto (autoregressive for models trained in windows)");
    for (const char* key : {"steps", "guidance", "eta"})
      if (m.ddim_key_given.empty() && r.has(key)) m.ddim_key_given = key;
    m.sampling = SamplerSettings::read(r, SamplerSettings::Keys::kAll, m.sampling);
    if (!m.sampling.memory.is_null()) {
      m.sampling.memory = registry.resolve(m.sampling.memory, pointer + "/memory", PluginKind::kMemory);
      r.set_resolved("memory", m.sampling.memory);
    }
    m.postprocess = r.get<bool>("postprocess", m.postprocess, "apply the experiment's postprocess chain to this method's samples");
    std::error_code ec;
    if (!fs::exists(m.checkpoint, ec)) r.fail("checkpoint", "no checkpoint at " + m.checkpoint + " (train it first; see the experiment's description)");
    // Read only when it matters: a learned baseline decodes with its own settings.
    if (!m.ddim_key_given.empty()) {
      const nlohmann::json config = checkpoint_configuration(m.checkpoint);
      if (config.is_object() && config.contains("model") && config["model"].is_object() && config["model"].contains(kBaselineKey)) {
        r.fail(m.ddim_key_given, m.checkpoint + " is a learned baseline, which decodes with its own settings (model.baseline in its configuration)");
      }
    }
  }
  r.finish();
  resolved = r.resolved();
  return m;
}

}  // namespace

namespace {

std::vector<EvaluatorRef> read_evaluators(OptionReader& experiment) {
  const nlohmann::json ev = experiment.raw("evaluators", nlohmann::json::array(), "[{\"name\", \"checkpoint\"}]: trained evaluators (interact2ar train-evaluator)");
  if (!ev.is_array() || ev.empty()) experiment.fail("evaluators", "evaluators must be a non-empty array of {\"name\", \"checkpoint\"}");
  std::vector<EvaluatorRef> evaluators;
  nlohmann::json resolved = nlohmann::json::array();
  std::set<std::string> names;
  for (size_t i = 0; i < ev.size(); ++i) {
    OptionReader r(ev[i], "/evaluators/" + std::to_string(i), "evaluator");
    EvaluatorRef ref{r.require<std::string>("name", "the evaluator's name in the tables"),
                     r.require<std::string>("checkpoint", "evaluator.pt of interact2ar train-evaluator")};
    r.finish();
    std::error_code ec;
    if (!fs::exists(ref.checkpoint, ec)) r.fail("checkpoint", "no evaluator checkpoint at " + ref.checkpoint + " (train it first with interact2ar train-evaluator)");
    if (!names.insert(ref.name).second || ref.name == "jerk") r.fail("name", "evaluator name \"" + ref.name + "\" is used twice (or is the reserved \"jerk\")");
    evaluators.push_back(ref);
    resolved.push_back(r.resolved());
  }
  experiment.set_resolved("evaluators", resolved);
  return evaluators;
}

std::vector<MethodSpec> read_methods(OptionReader& experiment, const PluginRegistry& registry) {
  const nlohmann::json ms = experiment.raw("methods", nlohmann::json::array(), "the rows: [{\"name\", \"type\": \"ground_truth\" | \"checkpoint\", ...}]");
  if (!ms.is_array() || ms.empty()) experiment.fail("methods", "methods must be a non-empty array");
  std::vector<MethodSpec> methods;
  nlohmann::json resolved_methods = nlohmann::json::array();
  std::set<std::string> names;
  for (size_t i = 0; i < ms.size(); ++i) {
    nlohmann::json resolved;
    methods.push_back(read_method(ms[i], "/methods/" + std::to_string(i), registry, resolved));
    if (methods.back().name == kDataRow) {
      ConfigError e(std::string("method name \"") + kDataRow + "\" is the motion statistics' data row; choose another");
      e.set_pointer("/methods/" + std::to_string(i) + "/name");
      throw e;
    }
    if (!names.insert(methods.back().name).second) {
      ConfigError e("method name \"" + methods.back().name + "\" is used twice");
      e.set_pointer("/methods/" + std::to_string(i) + "/name");
      throw e;
    }
    resolved_methods.push_back(resolved);
  }
  experiment.set_resolved("methods", resolved_methods);
  return methods;
}

Protocol read_protocol(OptionReader& experiment) {
  OptionReader p(experiment.raw("protocol", nlohmann::json::object(), "sizes of the protocol"), "/protocol", "protocol");
  Protocol pr;
  pr.frames = p.get<int64_t>("frames", pr.frames, "frames per motion (0: the first evaluator's training crop)", Bounds::at_least(0));
  pr.split = p.choice("split", pr.split, {"test", "val", "train"},
                      "the split evaluated: test for the tables, val to choose sampling settings (guidance, steps) without touching the test split");
  pr.sequences = p.get<int64_t>("sequences", pr.sequences, "sequences of the split used (0: all)", Bounds::at_least(0));
  pr.min_sequence_frames = p.get<int64_t>("min_sequence_frames", pr.min_sequence_frames,
                                          "only sequences at least this long (0: all; set to frames so that no real crop is padded)", Bounds::at_least(0));
  pr.replications = p.get<int64_t>("replications", pr.replications,
                                   "independent replications R: each generates a fresh set for every method and computes every metric on it",
                                   Bounds::at_least(2));
  pr.batch_size = p.get<int64_t>("batch_size", pr.batch_size, "R-Precision batch (each motion against its text and batch_size - 1 others)", Bounds::at_least(2));
  pr.top_k = p.get<int64_t>("top_k", pr.top_k, "R-Precision top-1 .. top-k", Bounds::at_least(1));
  pr.diversity_pairs = p.get<int64_t>("diversity_pairs", pr.diversity_pairs, "random pairs for Diversity", Bounds::at_least(1));
  pr.multimodality_texts = p.get<int64_t>("multimodality_texts", pr.multimodality_texts, "texts sampled several times for MultiModality", Bounds::at_least(0));
  pr.multimodality_samples = p.get<int64_t>("multimodality_samples", pr.multimodality_samples, "samples per text for MultiModality (< 2: none)", Bounds::at_least(0));
  pr.multimodality_pairs = p.get<int64_t>("multimodality_pairs", pr.multimodality_pairs, "random sample pairs per text for MultiModality", Bounds::at_least(1));
  pr.sampling_batch = p.get<int64_t>("sampling_batch", pr.sampling_batch, "prompts sampled in one batched DDIM run (whole-sequence sampling)", Bounds::at_least(1));
  if (pr.top_k > pr.batch_size) p.fail("top_k", "top_k must not exceed batch_size");
  p.finish();
  experiment.set_resolved("protocol", p.resolved());
  return pr;
}

Transitions read_transitions(OptionReader& experiment) {
  Transitions tr;
  const nlohmann::json tj = experiment.raw("transitions", nullptr, "Peak Jerk / Area Under Jerk on multi-action sequences (null: not measured)");
  if (tj.is_null()) return tr;
  OptionReader t(tj, "/transitions", "transitions");
  tr.enabled = true;
  tr.sequences = t.get<int64_t>("sequences", tr.sequences, "multi-action sequences per method", Bounds::at_least(1));
  tr.segments = t.get<int64_t>("segments", tr.segments, "actions per sequence", Bounds::at_least(2));
  tr.segment_frames = t.get<int64_t>("segment_frames", tr.segment_frames, "frames per action", Bounds::at_least(8));
  tr.window = t.get<int64_t>("window", tr.window, "frames of the jerk window centred on each action change", Bounds::at_least(1));
  tr.inpaint_frames = t.get<int64_t>("inpaint_frames", tr.inpaint_frames, "frames fixed to the previous segment's end (methods without memory)", Bounds::at_least(1));
  if (tr.inpaint_frames >= tr.segment_frames) t.fail("inpaint_frames", "inpaint_frames must be smaller than segment_frames");
  if (tr.window > tr.segment_frames) t.fail("window", "window must not exceed segment_frames");
  t.finish();
  experiment.set_resolved("transitions", t.resolved());
  return tr;
}

}  // namespace

JobSpec evaluate_job_spec() {
  JobSpec spec;
  spec.name = "evaluate";
  spec.description = "evaluate methods (ground truth, perturbed ground truth, trained checkpoints) with trained evaluators; tables like the paper's";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    const std::string title = experiment.get<std::string>("title", "Evaluation", "heading of table.md");
    const data::InterXOptions data = read_data_section(experiment, "the dataset (data/interx.h options); its protocol.split (test) is evaluated");
    const std::vector<EvaluatorRef> evaluators = read_evaluators(experiment);
    const std::vector<MethodSpec> methods = read_methods(experiment, registry);
    const Protocol protocol = read_protocol(experiment);
    const Transitions transitions = read_transitions(experiment);
    nlohmann::json postprocess = experiment.raw("postprocess", nlohmann::json::array(), "postprocess steps applied to every generated method's samples (postprocess.h)");
    const PostprocessChain check = PostprocessChain::build(registry, postprocess, "/postprocess");  // validated before anything runs
    experiment.set_resolved("postprocess", check.config());
    postprocess = check.config();
    return std::make_unique<EvaluateJob>(data, evaluators, methods, protocol, transitions, postprocess, title);
  };
  return spec;
}

}  // namespace interact2ar
