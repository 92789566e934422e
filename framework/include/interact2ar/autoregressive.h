// Autoregressive generation: a motion of any length, window by window, each window denoised with
// guided DDIM conditioned on memory frames of what was generated before it (memory_strategy.h).
//
// Window k covers frames kn .. kn+n-1 (the last one may be shorter). Before it is denoised:
//   1. disturbance events whose frame lies at or before the window start and that have not been
//      applied yet displace (and optionally turn) their person's whole history in the ground
//      plane, about the person's last pelvis position: what the model conditions on is the
//      displaced state, so the motion continues from there. The output keeps the frames already
//      generated where they were; the disturbance shows as the jump it is;
//   2. the memory strategy picks its frames of the (normalised) history;
//   3. the condition is the prompt of the schedule segment the window starts in (temporal
//      composition: the text switches at window boundaries, memory carries the past across).
// With `memory.none` every window is generated independently (the paper's Interact2Ar*).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <nlohmann/json.hpp>

#include "interact2ar/export.h"
#include "interact2ar/sampling.h"

namespace interact2ar {

class LearnedBaseline;

class Denoiser;
class MemoryStrategy;
struct TrainedModel;

// One prompt of a schedule: `frames` frames of `text`.
struct INTERACT2AR_API PromptSegment {
  std::string text;
  int64_t frames = 0;
};

// A displacement of one person, applied before the first window starting at or after `frame`.
struct INTERACT2AR_API DisturbanceEvent {
  int64_t person = 0;
  int64_t frame = 0;
  double dx = 0, dz = 0;   // metres in the ground plane (x, z; y is up)
  double yaw_deg = 0;      // turn about the vertical axis through the person's pelvis
};

struct INTERACT2AR_API AutoregressiveOptions {
  int64_t window_frames = SamplerSettings::kWindowFrames;  // n
  int64_t steps = SamplerSettings::kWindowSteps;           // DDIM steps per window
  double guidance = SamplerSettings::kGuidance;
  double eta = SamplerSettings::kEta;  // DDIM stochasticity per window (0: deterministic)
  int64_t samples = 1;
  uint64_t seed = 0;
  // Seam blending (inertialization, as game animation blends between clips): the offset of a
  // window's first frame from the constant-velocity continuation of the history (its last two
  // frames), and of its first velocity from the history's, are added to the window and faded
  // to 0 over this many frames by a cubic Hermite curve, so position and velocity are continuous
  // at the seam and the model's jump is spread over the blend. 0: off, the windows as the model
  // makes them. Frames past the blend, and so the window's own motion, are kept.
  int64_t seam_blend_frames = 0;
  // Seam anchoring, inside the sampler: at every DDIM step each person's predicted window is
  // shifted (root translation, all frames alike) so that its first frame continues the history's
  // last velocity. The model's own pose and motion inside the window are kept, and the later steps
  // denoise around the anchored start; off: the start where the model puts it.
  bool seam_anchor = false;
  // Seam inpainting: every window after the first starts this many frames early, with those frames
  // fixed, on every x0 prediction, to the last frames made, and only its n - k frames after them
  // are kept. Its memory and ground frame are those of a window starting where the fixed frames
  // start, as in training. 0: off. Must be below window_frames and excludes seam_anchor; learned
  // baselines continue from the history their own way and ignore it.
  int64_t seam_inpaint_frames = 0;
  // Frames to continue from, [samples, H0, P, 315] world units (undefined: start from nothing).
  // They are memory, not output: windows start at H0, H0 + n, ...; event frames count from 0
  // at the prefix's first frame.
  at::Tensor prefix;
  // The denoiser's forwards in bf16 (CPU autocast, autocast.h: each weight cast once per call of
  // sample_autoregressive), everything else (memory, ground frames, blending) in fp32.
  bool bf16 = false;
};

// What one window saw and made, for callers that stream or inspect (tests check the memory).
struct INTERACT2AR_API WindowRecord {
  int64_t index = 0, start = 0, frames = 0;
  std::string text;
  std::vector<int64_t> memory_indices;  // absolute frames the strategy picked (invalid ones < 0 or masked)
  at::Tensor memory;                    // [K, M, P, D] normalised frames fed to the denoiser
  at::Tensor memory_valid;              // [K, M]
  at::Tensor window;                    // [K, n, P, D] generated frames, world units
  double seconds = 0;
};

// The model pieces the sampler needs, so tests can pass a denoiser of their own.
struct INTERACT2AR_API AutoregressiveModel {
  Denoiser* denoiser = nullptr;
  // Or a learned baseline (learned_baseline.h): each window continues the history made so far
  // with the baseline's own method (its context, not the memory strategy; no DDIM settings).
  LearnedBaseline* baseline = nullptr;
  std::function<at::Tensor(const std::string&)> encode;  // prompt -> pooled condition [1, C]
  at::Tensor mean, std;                                   // [D] normalisation
  int64_t persons = 2;  // people per motion (TrainedModel::persons)
  // Trained on windows in the ground frame of the frame before them (TrainedModel's flag): the
  // memory is then given in the frame of the last frame made, and each window turned back.
  bool canonical_crops = false;
  // Trained with leading window frames given clean (TrainedModel's): seam inpainting's fixed frames
  // then also enter the denoiser's input clean at every step, not only its x0 predictions.
  int64_t seam_given_frames = 0;
};

// Before window `record.index` is generated the hook may change `events` (a stream adds events
// and prompt changes between windows); after, `on_window` sees the record.
struct INTERACT2AR_API AutoregressiveHooks {
  std::function<void(int64_t window_index, int64_t start, std::vector<PromptSegment>& schedule, std::vector<DisturbanceEvent>& events)>
      before_window;
  std::function<void(const WindowRecord& record)> on_window;
};

// [samples, sum of segment frames, P, 315] world units. Throws ConfigError for an empty schedule,
// a segment without frames or an event naming a person who is not there.
INTERACT2AR_API at::Tensor sample_autoregressive(const AutoregressiveModel& model, const MemoryStrategy& memory,
                                                 std::vector<PromptSegment> schedule, std::vector<DisturbanceEvent> events,
                                                 const AutoregressiveOptions& options, const AutoregressiveHooks& hooks = {});

// The same for a trained model (its text encoder and normalisation).
INTERACT2AR_API AutoregressiveModel autoregressive_model(TrainedModel& model);

// The seam blending of AutoregressiveOptions::seam_blend_frames: `window` [K, n, P, 315] (world
// units) continuing `history` [K, H, P, 315]; returned blended (6D parts re-orthonormalised).
// Unchanged when H < 2 or `blend_frames` < 1.
INTERACT2AR_API at::Tensor blend_seam(const at::Tensor& history, const at::Tensor& window, int64_t blend_frames);

// Displaces person `event.person` of `history` [K, H, P, 315] (world units) in place: every frame
// translated by (dx, 0, dz) and turned by yaw_deg about the vertical through the last frame's pelvis.
INTERACT2AR_API void apply_disturbance(at::Tensor& history, const DisturbanceEvent& event);

// A sequential four-person scene: couples (A, B) and (C, D) act on their prompts side by side,
// `spacing_m` apart along x, each with its own memory; then (B, C) interact on `then`, their
// memory built from B's and C's histories, while A and D hold their last pose.
struct INTERACT2AR_API FourPersonScene {
  std::string first_text, second_text;  // (A, B) and (C, D)
  int64_t frames = 60;                   // of the first part
  std::string then_text;                 // (B, C)
  int64_t then_frames = 60;
  double spacing_m = 2.5;
};

// [samples, frames + then_frames, 4, 315] world units, people A, B, C, D.
INTERACT2AR_API at::Tensor sample_four_person_scene(const AutoregressiveModel& model, const MemoryStrategy& memory,
                                                    const FourPersonScene& scene, const AutoregressiveOptions& options,
                                                    const AutoregressiveHooks& hooks = {});

// How smooth the seams between windows are: the velocity jump |p(t) - 2 p(t-1) + p(t-2)| of every
// joint (metres per frame, mean over joints and people) at the first frame of each window after
// the first, against the same on the frames that are neither a seam nor just after one.
// {"boundary_mean_m", "inside_mean_m", "ratio", "after_mean_m", "after_ratio", "boundaries"};
// ratio 1 means the seams are as smooth as the rest. "after" is the 3 frames following each seam
// (a position step shows there too, and seam blending spreads a jump over them): a blend that only
// moved the jump would show in after_ratio. The same for jerk, |p(t) - 3 p(t-1) + 3 p(t-2) -
// p(t-3)| x fps^3 (m/s^3, mean over joints and people, as MotionStatistics::mean_jerk): on the
// three frames whose difference spans a seam against those inside one window
// ("jerk_seam_m_per_s3", "jerk_inside_m_per_s3", "jerk_ratio"). motion: [T, P, 315]. With seam
// inpainting (fixed_frames), windows after the first add window_frames - fixed_frames frames each.
// The first window has first_window_frames frames (0: window_frames; a continued motion's prefix).
INTERACT2AR_API nlohmann::json measure_seams(const at::Tensor& motion, int64_t window_frames, double fps, int64_t fixed_frames = 0,
                                             int64_t first_window_frames = 0);

// JSON forms (strict: unknown keys are errors naming `pointer`):
//   schedule: [{"text": "...", "frames": N}, ...]
//   events:   [{"person": 0, "frame": 60, "dx": 0.5, "dz": 0, "yaw_deg": 0}, ...]
INTERACT2AR_API std::vector<PromptSegment> read_prompt_schedule(const nlohmann::json& j, const std::string& pointer);
INTERACT2AR_API std::vector<DisturbanceEvent> read_disturbances(const nlohmann::json& j, const std::string& pointer);
//   scene:    {"couples": ["text A-B", "text C-D"], "frames": 60,
//              "then": {"text": "text B-C", "frames": 60}, "spacing_m": 2.5}
INTERACT2AR_API FourPersonScene read_four_person_scene(const nlohmann::json& j, const std::string& pointer);

}  // namespace interact2ar
