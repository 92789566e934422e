#include "interact2ar/autoregressive.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>

#include <chrono>

#include "interact2ar/autocast.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/options.h"
#include "interact2ar/seed.h"
#include "interact2ar/text_encoder.h"

namespace interact2ar {

namespace {

[[noreturn]] void config_error(const std::string& message, const std::string& pointer) {
  ConfigError e(message);
  e.set_pointer(pointer);
  throw e;
}

// The segment a frame lies in: the last one whose start is <= frame.
size_t segment_at(const std::vector<PromptSegment>& schedule, int64_t frame) {
  int64_t start = 0;
  for (size_t i = 0; i < schedule.size(); ++i) {
    if (frame < start + schedule[i].frames) return i;
    start += schedule[i].frames;
  }
  return schedule.size() - 1;
}

int64_t total_frames(const std::vector<PromptSegment>& schedule) {
  int64_t n = 0;
  for (const auto& s : schedule) n += s.frames;
  return n;
}

void check_schedule(const std::vector<PromptSegment>& schedule) {
  if (schedule.empty()) config_error("the prompt schedule is empty", "/schedule");
  for (size_t i = 0; i < schedule.size(); ++i) {
    if (schedule[i].frames < 1) config_error("a schedule segment needs frames >= 1", "/schedule/" + std::to_string(i) + "/frames");
  }
}

// The frame [K, P, D] after `history` [K, H >= 1, P, D] if it kept the velocity of its last two
// frames (its last frame when H = 1): where seam blending and seam anchoring start a window.
at::Tensor constant_velocity_continuation(const at::Tensor& history) {
  const int64_t H = history.size(1);
  const at::Tensor last = history.select(1, H - 1);
  return H < 2 ? last : 2 * last - history.select(1, H - 2);
}

}  // namespace

void apply_disturbance(at::Tensor& history, const DisturbanceEvent& event) {
  if (history.size(1) == 0) return;
  at::Tensor person = history.select(2, event.person);  // [K, H, D] view
  at::Tensor r = person.narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);
  if (event.yaw_deg != 0) {
    const at::Tensor yaw = motion::axis_rotation(1, at::full({}, event.yaw_deg * M_PI / 180.0, history.options().dtype(at::kDouble)))
                               .to(history.scalar_type());  // [3, 3] about y
    // Pivot: the pelvis of the last frame (trans + rest offset of the root), per sample.
    const at::Tensor rest0 = motion::smplx_skeleton().rest[0].to(history.scalar_type());
    const at::Tensor pivot = (r.select(1, r.size(1) - 1) + rest0).unsqueeze(1);  // [K, 1, 3]
    const at::Tensor pelvis = r + rest0;
    const at::Tensor turned = at::matmul(pelvis - pivot, yaw.transpose(0, 1)) + pivot;
    r.copy_(turned - rest0);
    at::Tensor root = person.narrow(-1, motion::kRootOffset, motion::kRootSize);
    root.copy_(motion::matrix_to_rot6d(at::matmul(yaw, motion::rot6d_to_matrix(root))));
  }
  r.select(-1, 0).add_(event.dx);
  r.select(-1, 2).add_(event.dz);
}

at::Tensor blend_seam(const at::Tensor& history, const at::Tensor& window, int64_t blend_frames) {
  if (blend_frames < 1 || history.size(1) < 2 || window.size(1) < 1) return window;
  const int64_t H = history.size(1), n = window.size(1), k = std::min(blend_frames, n);
  const at::Tensor last = history.select(1, H - 1), velocity = last - history.select(1, H - 2);  // [K, P, D]
  // The offset of the window's first frame from the history's continuation, and of its first
  // velocity from the history's last (0 for a one-frame window).
  const at::Tensor d_position = (constant_velocity_continuation(history) - window.select(1, 0)).unsqueeze(1);  // [K, 1, P, D]
  const at::Tensor d_velocity = (n >= 2 ? velocity - (window.select(1, 1) - window.select(1, 0)) : at::zeros_like(velocity)).unsqueeze(1);
  // Cubic Hermite fade over k frames: offset and velocity offset at frame 0, both 0 at frame k,
  // so position and velocity are continuous at the seam and where the blend ends.
  const at::Tensor u = at::arange(k, window.options()).div(static_cast<double>(k)).view({1, k, 1, 1});
  const at::Tensor h00 = 2 * u.pow(3) - 3 * u.square() + 1, h10 = u.pow(3) - 2 * u.square() + u;
  at::Tensor out = window.clone();
  at::Tensor head = out.narrow(1, 0, k);
  head.add_(d_position * h00 + d_velocity * (h10 * static_cast<double>(k)));
  // Blended 6D values are put back on the rotation manifold before anyone reads them.
  const int64_t rotations = motion::kFeatures - motion::kRootOffset;
  at::Tensor r6 = head.narrow(-1, motion::kRootOffset, rotations);
  const at::Tensor blocks = r6.reshape({r6.size(0), r6.size(1), r6.size(2), rotations / 6, 6});
  r6.copy_(motion::matrix_to_rot6d(motion::rot6d_to_matrix(blocks)).reshape(r6.sizes()));
  return out;
}

namespace {

// Shifts the translation of every frame of the window prediction `x0` [K, n, P, D] (normalised by
// `mean`, `std`) by one offset per person, so that its first frame lands on `continuation`: the
// window keeps its own motion and starts where the history was going.
void anchor_window_start(at::Tensor& x0, const at::Tensor& continuation, const at::Tensor& mean, const at::Tensor& std) {
  const at::Tensor t_mean = mean.narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);
  const at::Tensor t_std = std.narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);
  at::Tensor translation = x0.narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);  // [K, n, P, 3] view, normalised
  const at::Tensor first = translation.select(1, 0) * t_std + t_mean;                              // [K, P, 3], world units
  translation.add_(((continuation - first) / t_std).unsqueeze(1));
}

// What one window is made from; world units.
struct WindowInputs {
  at::Tensor history;    // [K, H, P, D]: the frames before the window, for memory and ground frame
  at::Tensor known;      // [K, k, P, D]: the window's first k frames, fixed (k may be 0)
  at::Tensor condition;  // [1, C]: the prompt's
  int64_t start = 0;     // the window's first frame, counted as the memory strategy counts
  int64_t frames = 0;    // frames of the window, the known ones included
};

// One window by guided DDIM; the memory the strategy picked for it goes to `selected`.
at::Tensor diffusion_window(const AutoregressiveModel& model, const MemoryStrategy& memory, const WindowInputs& window_inputs,
                            const diffusion::CosineSchedule& schedule, const diffusion::DdimOptions& ddim, bool anchor_start,
                            at::Generator& gen, Bf16Calls& bf16, MemorySelection& selected) {
  const at::Tensor& history = window_inputs.history;
  const at::Tensor& known = window_inputs.known;
  const int64_t K = history.size(0), P = model.persons, D = model.denoiser->features();
  const at::Tensor mean = model.mean.to(at::kFloat), std = model.std.to(at::kFloat);
  // A model trained on windows in the ground frame of the frame before them sees its memory,
  // and makes its window, in the frame of the last frame made so far (motion/ground_frame.h).
  motion::GroundFrame frame;
  at::Tensor seen = history, seen_known = known;
  if (model.canonical_crops && history.size(1) > 0) {
    frame = motion::ground_frame_of(history.select(1, history.size(1) - 1));
    seen = motion::to_ground_frame(history, frame);
    if (known.size(1) > 0) seen_known = motion::to_ground_frame(known, frame);
  }
  const at::Tensor normalised = (seen - mean) / std;
  selected = memory.select(normalised, at::full({K}, window_inputs.start, at::kLong));
  const int64_t M = selected.frames.defined() ? selected.frames.size(1) : 0;
  const at::Tensor given = known.size(1) > 0 ? (seen_known - mean) / std : at::Tensor();  // [K, k, P, D], normalised as x0 is
  // A model trained with given frames (seam_given_frames) sees them clean in its input too.
  const bool given_in_input = given.defined() && model.seam_given_frames > 0;
  // The memory is the same in every call of the window: built once for the batch of the
  // sampler's calls (both guidance halves, unless they are paired calls), with whatever the
  // denoiser caches of it (cache_memory). The calls only read it, so both halves may run at once.
  const int64_t repeat = diffusion::denoiser_batch(ddim, K) / K;
  DenoiserInput remembered;  // every call replaces x_t, timesteps, condition and keep_condition
  remembered.x_t = at::zeros({K * repeat, window_inputs.frames, P, D});
  remembered.timesteps = at::zeros({K * repeat}, at::kLong);
  remembered.condition = window_inputs.condition.expand({K * repeat, window_inputs.condition.size(1)});
  if (M > 0) {
    remembered.memory = selected.frames.to(at::kFloat).repeat({repeat, 1, 1, 1});
    remembered.memory_offsets = selected.offsets.repeat({repeat, 1});
    remembered.memory_valid = selected.valid.repeat({repeat, 1});
    bf16.run_void([&] { remembered.memory_cache = model.denoiser->cache_memory(remembered); });
  }
  const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
    DenoiserInput in = remembered;
    in.x_t = x;
    if (given_in_input) {
      in.x_t = x.clone();
      in.x_t.narrow(1, 0, given.size(1)).copy_(given.repeat({repeat, 1, 1, 1}));
    }
    in.timesteps = t;
    in.condition = window_inputs.condition.expand({x.size(0), window_inputs.condition.size(1)});
    in.keep_condition = keep;
    return bf16.run([&] { return model.denoiser->forward(in); }).to(at::kFloat);
  };
  diffusion::DdimOptions sampler = ddim;
  if (given.defined()) {
    sampler.constrain = [given](at::Tensor& x0, int64_t) { x0.narrow(1, 0, given.size(1)).copy_(given); };
  } else if (anchor_start && seen.size(1) > 0) {
    const at::Tensor continuation =  // [K, P, 3], in the window's frame
        constant_velocity_continuation(seen).narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);
    sampler.constrain = [continuation, mean, std](at::Tensor& x0, int64_t) { anchor_window_start(x0, continuation, mean, std); };
  }
  const at::Tensor window = diffusion::ddim_sample(schedule, call, {K, window_inputs.frames, P, D}, sampler, gen) * std + mean;
  return frame.yaw.defined() ? motion::from_ground_frame(window, frame) : window;
}

}  // namespace

at::Tensor sample_autoregressive(const AutoregressiveModel& model, const MemoryStrategy& memory, std::vector<PromptSegment> schedule,
                                 std::vector<DisturbanceEvent> events, const AutoregressiveOptions& options,
                                 const AutoregressiveHooks& hooks) {
  check_schedule(schedule);
  if (options.window_frames < 1) config_error("window_frames must be >= 1", "/window_frames");
  if (options.seam_inpaint_frames < 0 || options.seam_inpaint_frames >= options.window_frames) {
    config_error("seam_inpaint_frames must be in [0, window_frames - 1 = " + std::to_string(options.window_frames - 1) + "], got " +
                     std::to_string(options.seam_inpaint_frames),
                 "/seam_inpaint_frames");
  }
  if (options.seam_inpaint_frames > 0 && options.seam_anchor) {
    config_error("seam_inpaint_frames and seam_anchor exclude each other (the fixed frames already start the window)", "/seam_inpaint_frames");
  }
  if ((model.denoiser == nullptr && model.baseline == nullptr) || !model.encode) {
    throw std::invalid_argument("sample_autoregressive: no denoiser, learned baseline or text encoder");
  }
  c10::NoGradGuard no_grad;
  Bf16Calls bf16(options.bf16);
  const int64_t K = options.samples, P = model.persons, D = model.denoiser ? model.denoiser->features() : motion::kFeatures, n = options.window_frames;
  at::Generator gen = at::detail::createCPUGenerator(options.seed);
  at::manual_seed(options.seed);
  const diffusion::CosineSchedule diffusion_schedule;
  diffusion::DdimOptions ddim;
  ddim.steps = options.steps;
  ddim.guidance = options.guidance;
  ddim.eta = options.eta;
  if (model.denoiser) diffusion::pair_halves(ddim);  // a learned baseline samples its own way

  at::Tensor output = at::zeros({K, 0, P, D});   // what is returned: frames stay where they were made
  at::Tensor history = at::zeros({K, 0, P, D});  // what memory sees: disturbances displace it
  if (options.prefix.defined()) {
    if (options.prefix.dim() != 4 || options.prefix.size(0) != K || options.prefix.size(2) != P || options.prefix.size(3) != D) {
      throw DataError("autoregressive: the prefix must be [" + std::to_string(K) + ", H, " + std::to_string(P) + ", " + std::to_string(D) + "]");
    }
    history = options.prefix.to(at::kFloat).clone();
  }
  const int64_t offset = history.size(1);  // window starts and the schedule count from here
  std::vector<bool> applied;
  std::string cached_text;
  at::Tensor condition;
  for (int64_t k = 0, start = 0, frames = 0; start < total_frames(schedule); ++k, start += frames) {
    const auto t0 = std::chrono::steady_clock::now();
    if (hooks.before_window) {
      hooks.before_window(k, start, schedule, events);
      if (total_frames(schedule) <= start) break;  // the hook ended the motion here (a stream's "stop")
      check_schedule(schedule);
    }
    applied.resize(events.size(), false);
    for (size_t e = 0; e < events.size(); ++e) {
      if (applied[e] || events[e].frame > offset + start) continue;
      if (events[e].person < 0 || events[e].person >= P) {
        config_error("disturbance person " + std::to_string(events[e].person) + " is not one of the " + std::to_string(P) + " people",
                     "/events/" + std::to_string(e) + "/person");
      }
      apply_disturbance(history, events[e]);
      applied[e] = true;
    }
    const int64_t total = total_frames(schedule);
    // Seam inpainting: the window starts `fixed` frames early (at most all but one made so far,
    // so that a ground frame and memory remain) and makes n - fixed new ones.
    const int64_t fixed = model.baseline ? 0 : std::min(options.seam_inpaint_frames, std::max<int64_t>(history.size(1) - 1, 0));
    frames = std::min(n - fixed, total - start);
    const PromptSegment& segment = schedule[segment_at(schedule, start)];
    MemorySelection selected;  // a learned baseline takes its own context from the history
    at::Tensor window;
    if (model.baseline) {
      const std::vector<std::string> texts(static_cast<size_t>(K), segment.text);
      const uint64_t window_seed = derive_seed(options.seed, "window-" + std::to_string(k));
      window = history.size(1) > 0 ? model.baseline->continue_motion(history, texts, frames, window_seed)
                                   : model.baseline->generate(texts, frames, window_seed);
    } else {
      if (segment.text != cached_text || !condition.defined()) {
        condition = model.encode(segment.text).to(at::kFloat);  // [1, C]
        cached_text = segment.text;
      }
      const int64_t H = history.size(1);
      const WindowInputs inputs{history.narrow(1, 0, H - fixed), history.narrow(1, H - fixed, fixed), condition, offset + start - fixed,
                                fixed + frames};
      window = diffusion_window(model, memory, inputs, diffusion_schedule, ddim, options.seam_anchor, gen, bf16, selected).narrow(1, fixed, frames);
    }
    window = blend_seam(history, window, options.seam_blend_frames);
    output = at::cat({output, window}, 1);
    history = at::cat({history, window}, 1);

    WindowRecord record;
    record.index = k;
    record.start = start;
    record.frames = frames;
    record.text = segment.text;
    if (!model.baseline) record.memory_indices = memory.frame_indices(offset + start - fixed);
    if (selected.frames.defined() && selected.frames.size(1) > 0) {
      record.memory = selected.frames;
      record.memory_valid = selected.valid;
    }
    record.window = window;
    record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (hooks.on_window) hooks.on_window(record);
  }
  return output.contiguous();
}

at::Tensor sample_four_person_scene(const AutoregressiveModel& model, const MemoryStrategy& memory, const FourPersonScene& scene,
                                    const AutoregressiveOptions& options, const AutoregressiveHooks& hooks) {
  if (scene.frames < 1 || scene.then_frames < 1) config_error("a scene needs frames >= 1 in both parts", "/scene");
  AutoregressiveModel pair = model;
  pair.persons = 2;
  AutoregressiveOptions o = options;
  o.prefix = at::Tensor();
  // Each couple with its own seed, so the two are not the same draw.
  o.seed = options.seed * 3 + 1;
  const at::Tensor ab = sample_autoregressive(pair, memory, {{scene.first_text, scene.frames}}, {}, o, hooks);
  o.seed = options.seed * 3 + 2;
  at::Tensor cd = sample_autoregressive(pair, memory, {{scene.second_text, scene.frames}}, {}, o, hooks);
  cd.narrow(-1, motion::kTranslationOffset, 1).add_(scene.spacing_m);  // side by side along x
  // (B, C): their histories side by side are the new couple's memory.
  o.seed = options.seed * 3 + 3;
  o.prefix = at::cat({ab.narrow(2, 1, 1), cd.narrow(2, 0, 1)}, 2);
  const at::Tensor bc = sample_autoregressive(pair, memory, {{scene.then_text, scene.then_frames}}, {}, o, hooks);
  // A and D hold their last pose while B and C interact.
  const at::Tensor a_hold = ab.narrow(2, 0, 1).narrow(1, scene.frames - 1, 1).expand({-1, scene.then_frames, -1, -1});
  const at::Tensor d_hold = cd.narrow(2, 1, 1).narrow(1, scene.frames - 1, 1).expand({-1, scene.then_frames, -1, -1});
  const at::Tensor first = at::cat({ab, cd}, 2);                                                           // A, B, C, D
  const at::Tensor second = at::cat({a_hold, bc.narrow(2, 0, 1), bc.narrow(2, 1, 1), d_hold}, 2);        // A, B, C, D
  return at::cat({first, second}, 1).contiguous();
}

FourPersonScene read_four_person_scene(const nlohmann::json& j, const std::string& pointer) {
  OptionReader r(j, pointer, "scene");
  FourPersonScene scene;
  const auto couples = r.require<std::vector<std::string>>("couples", "the prompts of couples (A, B) and (C, D)");
  if (couples.size() != 2 || couples[0].empty() || couples[1].empty()) r.fail("couples", "needs exactly two non-empty prompts");
  scene.first_text = couples[0];
  scene.second_text = couples[1];
  scene.frames = r.get<int64_t>("frames", scene.frames, "frames of the couples' part", Bounds::at_least(1));
  OptionReader then(r.raw("then", nlohmann::json::object(), "what (B, C) then do together"), r.pointer_of("then"), "scene");
  scene.then_text = then.require<std::string>("text", "the prompt of (B, C)");
  scene.then_frames = then.get<int64_t>("frames", scene.then_frames, "frames of the (B, C) part", Bounds::at_least(1));
  then.finish();
  if (scene.then_text.empty()) then.fail("text", "the prompt is empty");
  scene.spacing_m = r.get<double>("spacing_m", scene.spacing_m, "distance between the two couples along x (m)", Bounds::at_least(0));
  r.finish();
  return scene;
}

namespace {

// The window frame t belongs to: the first has `first` frames, each later one `later` new ones
// (with seam inpainting, window_frames - fixed_frames: it makes the rest again).
int64_t window_of(int64_t t, int64_t first, int64_t later) { return t < first ? 0 : 1 + (t - first) / later; }

// Mean |third difference| x fps^3 over the frames whose stencil (t-3 .. t) spans a window seam,
// and over those inside one window: {seam, inside}.
std::pair<double, double> seam_jerk(const at::Tensor& p, int64_t first, int64_t later, double fps) {
  const int64_t T = p.size(0);
  if (T < 4) return {0.0, 0.0};
  const at::Tensor d3 = (p.narrow(0, 3, T - 3) - 3 * p.narrow(0, 2, T - 3) + 3 * p.narrow(0, 1, T - 3) - p.narrow(0, 0, T - 3)).norm(2, -1).mean({1, 2});
  const auto J = d3.accessor<double, 1>();
  double sum[2] = {0, 0};
  int64_t count[2] = {0, 0};
  for (int64_t t = 3; t < T; ++t) {
    const bool spans = window_of(t - 3, first, later) != window_of(t, first, later);
    sum[spans ? 0 : 1] += J[t - 3];
    ++count[spans ? 0 : 1];
  }
  const double f3 = fps * fps * fps;
  return {count[0] > 0 ? f3 * sum[0] / static_cast<double>(count[0]) : 0.0, count[1] > 0 ? f3 * sum[1] / static_cast<double>(count[1]) : 0.0};
}

}  // namespace

nlohmann::json measure_seams(const at::Tensor& motion, int64_t window_frames, double fps, int64_t fixed_frames, int64_t first_window_frames) {
  constexpr int64_t kAfter = 3;  // frames after a seam reported on their own
  const int64_t T = motion.size(0);
  const int64_t first = first_window_frames > 0 ? first_window_frames : window_frames, later = window_frames - fixed_frames;
  if (T < 3 || window_frames < 1 || fixed_frames < 0 || fixed_frames >= window_frames || first_window_frames < 0) {
    return {{"boundary_mean_m", 0.0}, {"inside_mean_m", 0.0}, {"ratio", 0.0}, {"after_mean_m", 0.0}, {"after_ratio", 0.0}, {"boundaries", 0},
            {"jerk_seam_m_per_s3", 0.0}, {"jerk_inside_m_per_s3", 0.0}, {"jerk_ratio", 0.0}};
  }
  const at::Tensor p = motion::forward_kinematics(motion.to(at::kDouble)).positions;  // [T, P, 55, 3]
  const at::Tensor jump = (p.narrow(0, 2, T - 2) - 2 * p.narrow(0, 1, T - 2) + p.narrow(0, 0, T - 2)).norm(2, -1).mean({1, 2});  // [T-2], frame t = i + 2
  enum Kind { kInside, kSeam, kAfterSeam };
  std::vector<Kind> kind(static_cast<size_t>(T - 2), kInside);
  int64_t boundaries = 0;
  for (int64_t b = 2; b < T; ++b) {
    if (window_of(b, first, later) == window_of(b - 1, first, later)) continue;
    kind[static_cast<size_t>(b - 2)] = kSeam;
    ++boundaries;
    for (int64_t a = b + 1; a <= b + kAfter && a < T; ++a) {
      if (kind[static_cast<size_t>(a - 2)] == kInside) kind[static_cast<size_t>(a - 2)] = kAfterSeam;
    }
  }
  const auto J = jump.accessor<double, 1>();
  double sum[3] = {0, 0, 0};
  int64_t count[3] = {0, 0, 0};
  for (int64_t i = 0; i < T - 2; ++i) {
    sum[kind[static_cast<size_t>(i)]] += J[i];
    ++count[kind[static_cast<size_t>(i)]];
  }
  auto mean = [&](Kind k) { return count[k] > 0 ? sum[k] / static_cast<double>(count[k]) : 0.0; };
  const double inside = mean(kInside);
  auto ratio = [&](Kind k) { return inside > 0 ? mean(k) / inside : 0.0; };
  const auto [jerk_seam, jerk_inside] = seam_jerk(p, first, later, fps);
  return {{"boundary_mean_m", mean(kSeam)}, {"inside_mean_m", inside}, {"ratio", ratio(kSeam)},
          {"after_mean_m", mean(kAfterSeam)}, {"after_ratio", ratio(kAfterSeam)}, {"boundaries", boundaries},
          {"jerk_seam_m_per_s3", jerk_seam}, {"jerk_inside_m_per_s3", jerk_inside}, {"jerk_ratio", jerk_inside > 0 ? jerk_seam / jerk_inside : 0.0}};
}

AutoregressiveModel autoregressive_model(TrainedModel& model) {
  AutoregressiveModel m;
  m.denoiser = model.denoiser.get();
  m.baseline = model.baseline.get();
  TextEncoder* text = model.text.get();
  m.encode = [text](const std::string& prompt) { return text->encode({prompt}).pooled; };
  m.mean = model.mean;
  m.std = model.std;
  m.canonical_crops = model.canonical_crops;
  m.seam_given_frames = model.seam_given_frames;
  m.persons = model.persons;
  return m;
}

std::vector<PromptSegment> read_prompt_schedule(const nlohmann::json& j, const std::string& pointer) {
  if (!j.is_array() || j.empty()) config_error("a prompt schedule is a non-empty array of {\"text\", \"frames\"}", pointer);
  std::vector<PromptSegment> out;
  for (size_t i = 0; i < j.size(); ++i) {
    OptionReader r(j[i], pointer + "/" + std::to_string(i), "schedule");
    PromptSegment s;
    s.text = r.require<std::string>("text", "the prompt of this segment");
    s.frames = r.require<int64_t>("frames", "frames of this segment", Bounds::at_least(1));
    r.finish();
    if (s.text.empty()) r.fail("text", "the prompt is empty");
    out.push_back(s);
  }
  return out;
}

std::vector<DisturbanceEvent> read_disturbances(const nlohmann::json& j, const std::string& pointer) {
  if (j.is_null()) return {};
  if (!j.is_array()) config_error("disturbances are an array of {\"person\", \"frame\", \"dx\", \"dz\", \"yaw_deg\"}", pointer);
  std::vector<DisturbanceEvent> out;
  for (size_t i = 0; i < j.size(); ++i) {
    OptionReader r(j[i], pointer + "/" + std::to_string(i), "disturbance");
    DisturbanceEvent e;
    e.person = r.require<int64_t>("person", "index of the displaced person (0: P1)", Bounds::at_least(0));
    e.frame = r.require<int64_t>("frame", "applied before the first window starting at or after this frame", Bounds::at_least(0));
    e.dx = r.get<double>("dx", 0.0, "displacement along x (m)");
    e.dz = r.get<double>("dz", 0.0, "displacement along z (m)");
    e.yaw_deg = r.get<double>("yaw_deg", 0.0, "turn about the vertical axis (degrees)");
    r.finish();
    out.push_back(e);
  }
  return out;
}

}  // namespace interact2ar
