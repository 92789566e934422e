#include "interact2ar/autoregressive.h"

#include <ATen/ATen.h>
#include <c10/core/GradMode.h>

#include <chrono>

#include "interact2ar/checkpoint.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/options.h"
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

at::Tensor sample_autoregressive(const AutoregressiveModel& model, const MemoryStrategy& memory, std::vector<PromptSegment> schedule,
                                 std::vector<DisturbanceEvent> events, const AutoregressiveOptions& options,
                                 const AutoregressiveHooks& hooks) {
  check_schedule(schedule);
  if (options.window_frames < 1) config_error("window_frames must be >= 1", "/window_frames");
  if (model.denoiser == nullptr || !model.encode) throw std::invalid_argument("sample_autoregressive: no denoiser or text encoder");
  c10::NoGradGuard no_grad;
  const int64_t K = options.samples, P = model.persons, D = model.denoiser->features(), n = options.window_frames;
  const at::Tensor mean = model.mean.to(at::kFloat), std = model.std.to(at::kFloat);
  at::Generator gen = at::detail::createCPUGenerator(options.seed);
  at::manual_seed(options.seed);
  const diffusion::CosineSchedule diffusion_schedule;
  diffusion::DdimOptions ddim;
  ddim.steps = options.steps;
  ddim.guidance = options.guidance;

  at::Tensor output = at::zeros({K, 0, P, D});   // what is returned: frames stay where they were made
  at::Tensor history = at::zeros({K, 0, P, D});  // what memory sees: disturbances displace it
  std::vector<bool> applied;
  std::string cached_text;
  at::Tensor condition;
  for (int64_t k = 0, start = 0; start < total_frames(schedule); ++k, start += n) {
    const auto t0 = std::chrono::steady_clock::now();
    if (hooks.before_window) {
      hooks.before_window(k, start, schedule, events);
      check_schedule(schedule);
    }
    applied.resize(events.size(), false);
    for (size_t e = 0; e < events.size(); ++e) {
      if (applied[e] || events[e].frame > start) continue;
      if (events[e].person < 0 || events[e].person >= P) {
        config_error("disturbance person " + std::to_string(events[e].person) + " is not one of the " + std::to_string(P) + " people",
                     "/events/" + std::to_string(e) + "/person");
      }
      apply_disturbance(history, events[e]);
      applied[e] = true;
    }
    const int64_t total = total_frames(schedule);
    if (start >= total) break;  // a hook shortened the schedule
    const int64_t frames = std::min(n, total - start);
    const PromptSegment& segment = schedule[segment_at(schedule, start)];
    if (segment.text != cached_text || !condition.defined()) {
      condition = model.encode(segment.text).to(at::kFloat);  // [1, C]
      cached_text = segment.text;
    }

    const at::Tensor normalised = (history - mean) / std;
    const MemorySelection selected = memory.select(normalised, at::full({K}, start, at::kLong));
    const int64_t M = selected.frames.defined() ? selected.frames.size(1) : 0;
    const diffusion::Denoiser call = [&](const at::Tensor& x, const at::Tensor& t, const at::Tensor& keep) {
      DenoiserInput in;
      in.x_t = x;
      in.timesteps = t;
      in.condition = condition.expand({x.size(0), condition.size(1)});
      in.keep_condition = keep;
      if (M > 0) {
        const int64_t repeat = x.size(0) / K;  // 2 with guidance: conditional and unconditional halves
        in.memory = selected.frames.to(at::kFloat).repeat({repeat, 1, 1, 1});
        in.memory_offsets = selected.offsets.repeat({repeat, 1});
        in.memory_valid = selected.valid.repeat({repeat, 1});
      }
      return model.denoiser->forward(in).to(at::kFloat);
    };
    const at::Tensor window = diffusion::ddim_sample(diffusion_schedule, call, {K, frames, P, D}, ddim, gen) * std + mean;
    output = at::cat({output, window}, 1);
    history = at::cat({history, window}, 1);

    WindowRecord record;
    record.index = k;
    record.start = start;
    record.frames = frames;
    record.text = segment.text;
    record.memory_indices = memory.frame_indices(start);
    if (M > 0) {
      record.memory = selected.frames;
      record.memory_valid = selected.valid;
    }
    record.window = window;
    record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (hooks.on_window) hooks.on_window(record);
  }
  return output.contiguous();
}

AutoregressiveModel autoregressive_model(TrainedModel& model) {
  AutoregressiveModel m;
  m.denoiser = model.denoiser.get();
  TextEncoder* text = model.text.get();
  m.encode = [text](const std::string& prompt) { return text->encode({prompt}).pooled; };
  m.mean = model.mean;
  m.std = model.std;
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
