// `interact2ar stream`: autoregressive generation that another program drives in real time.
//
//   stream --checkpoint C --prompt "..." [--frames N] [--window n] [--memory M] [--steps D]
//          [--guidance G] [--eta E] [--seed S] [--emit joints|motion|none] [--precision fp32|bf16]
//          [--out-dir DIR]
//
// Generates window by window (autoregressive.h) and, as each window is ready, writes one JSON
// line to stdout: {"window", "start", "frames", "text", "seconds" (its compute time), "fps",
// "real_time_factor" (the window's duration at fps over its compute time: above 1, it was made
// faster than it plays), "lead_s" (how far the stream is ahead of a player that started at the
// first window: negative, the player would have stalled), and the window's frames: "joints" [n][P][55][3] global positions (metres) or "motion" [n][P][315]}.
// With --out-dir each window also goes to DIR/window-<k>.npz (a toolkit motion file) and the
// whole motion to DIR/motion.npz at the end, with DIR/stream.json (the last line, the windows
// and their prompts) and DIR/viewer.html (render/viewer.h); --postprocess P refines that whole
// motion (the windows themselves go out raw, as soon as they are ready) and its report goes
// into the last line. Log lines go to stderr, so stdout stays JSON lines.
//
// Between windows, stdin is read without waiting: each line is a JSON command that takes effect
// from the next window on:
//   {"prompt": "two people hug"}                          switch the text
//   {"disturbance": {"person": 1, "dx": 0.5, "dz": 0, "yaw_deg": 0}}   displace a person now
//   {"frames": 300}                                       change the total length (>= what exists)
//   {"stop": true}                                        end after the window that is ready
// A bad line is reported on stderr ({"error": ...} also on stdout) and ignored; the stream goes on.
// A line over 1 MiB is dropped the same way, and lengths stop at 216,000 frames (stream_io.h).
// A closed stdin is fine: the stream runs to --frames. A client that stops reading stdout for
// --stdout-timeout seconds (default 60), or closes it, ends the stream with an error; the
// window files already written stay. The last line is {"done": true, ...} with
// the latency summary, the time to the first window, the overall real-time factor and the
// smallest lead (whether the stream kept up with real time).
#include <unistd.h>

#include <ATen/ATen.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "autoregressive_args.h"
#include "cli_util.h"
#include "interact2ar/autocast.h"
#include "interact2ar/autoregressive.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/logging.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/motion_file.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/postprocess.h"
#include "interact2ar/sampling.h"
#include "sampling_args.h"
#include "stream_io.h"
#include "view_panels.h"

namespace interact2ar::cli {

namespace fs = std::filesystem;

namespace {

// What main.cc left in the environment for libgomp (OMP_WAIT_POLICY), for the summary line.
std::string omp_wait_policy() {
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  return policy ? policy : "libgomp's default";
}

// The stdout line of one window (and its window-<k>.npz under `out_dir` when given).
nlohmann::json window_line(const WindowRecord& r, double fps, double lead_seconds, const std::string& emit_kind, const std::string& out_dir) {
  const at::Tensor window_motion = r.window[0].to(at::kFloat).contiguous();  // [n, P, D]
  nlohmann::json line = {{"window", r.index}, {"start", r.start}, {"frames", r.frames}, {"text", r.text}, {"seconds", r.seconds}, {"fps", fps},
                         {"real_time_factor", r.seconds > 0 ? static_cast<double>(r.frames) / fps / r.seconds : 0.0}, {"lead_s", lead_seconds}};
  if (emit_kind != "none") {
    const at::Tensor data = emit_kind == "joints" ? motion::forward_kinematics(window_motion.to(at::kDouble)).positions.to(at::kFloat).contiguous()
                                                  : window_motion;
    const std::vector<float> flat(data.data_ptr<float>(), data.data_ptr<float>() + data.numel());
    line[emit_kind] = nlohmann::json(flat);
    line["shape"] = data.sizes().vec();
  }
  if (!out_dir.empty()) {
    motion::MotionClip clip;
    clip.motion = window_motion;
    clip.fps = fps;
    clip.texts = {r.text};
    clip.world_offset = at::zeros({3});
    const fs::path file = fs::path(out_dir) / ("window-" + std::to_string(r.index) + ".npz");
    motion::write_motion(file, clip);
    line["file"] = file.string();
  }
  return line;
}

}  // namespace

// motion.npz of the whole stream (refined by `chain` when it has steps); returns the chain's report.
nlohmann::json write_final_motion(const at::Tensor& motion, double fps, const std::string& prompt, const std::string& out_dir,
                                  const PostprocessChain& chain) {
  motion::MotionClip clip;
  clip.motion = motion.to(at::kFloat).contiguous();
  clip.fps = fps;
  clip.texts = {prompt};
  clip.world_offset = at::zeros({3});
  nlohmann::json report;
  if (!chain.empty()) {
    PostprocessResult refined = chain.apply(clip.motion, clip.fps);
    clip.motion = refined.motion;
    report = refined.report;
  }
  motion::write_motion(fs::path(out_dir) / "motion.npz", clip);
  return report;
}

int stream_command(const GlobalOptions& global, const Args& args) {
  std::string checkpoint, prompt, memory_arg, emit_kind = "joints", out_dir, postprocess, precision = "fp32";
  int64_t frames = 300, seed = 0;
  double stdout_timeout = 60;
  SamplerSettings sampling;
  po::options_description options("stream options");
  options.add_options()
      ("checkpoint", po::value<std::string>(&checkpoint)->required(), "checkpoint.pt written by interact2ar train")
      ("prompt", po::value<std::string>(&prompt)->required(), "the first prompt (stdin {\"prompt\": ...} switches it)")
      ("frames", po::value<int64_t>(&frames)->default_value(frames), "total length unless stdin changes it")
      ("seed", po::value<int64_t>(&seed)->default_value(seed), "random seed")
      ("stdout-timeout", po::value<double>(&stdout_timeout)->default_value(stdout_timeout), "seconds the reader of stdout may fall behind before the stream stops")
      ("emit", po::value<std::string>(&emit_kind)->default_value(emit_kind), "what each stdout line carries: joints, motion or none")
      ("precision", po::value<std::string>(&precision)->default_value(precision), "the denoiser's arithmetic: fp32, or bf16 (CPU autocast, as train's precision)")
      ("out-dir", po::value<std::string>(&out_dir), "also write window-<k>.npz per window and motion.npz at the end")
      ("postprocess", po::value<std::string>(&postprocess), "postprocess steps for the final motion.npz (needs --out-dir): a JSON file or inline JSON array");
  add_sampler_options(options, sampling, memory_arg);
  po::variables_map vm;
  if (!parse_command("stream", "stream --checkpoint C --prompt \"...\" [--frames N --window n --memory M --steps D --guidance G --eta E --seed S --seam-blend B --seam-anchor --seam-inpaint K --emit joints|motion|none --out-dir DIR]",
                     args, options, {}, vm)) {
    return 0;
  }
  if (frames < 1 || frames > kMaxStreamFrames) {
    throw UsageError("stream: --frames must be 1.." + std::to_string(kMaxStreamFrames) + ", got " + std::to_string(frames));
  }
  if (!(stdout_timeout > 0)) throw UsageError("stream: --stdout-timeout must be > 0 seconds");
  check_sampler_options("stream", vm, sampling);
  if (emit_kind != "joints" && emit_kind != "motion" && emit_kind != "none") {
    throw UsageError("stream: --emit must be joints, motion or none, got " + emit_kind);
  }
  if (prompt.empty()) throw UsageError("stream: --prompt is empty");
  if (precision != "fp32" && precision != "bf16") throw UsageError("stream: --precision must be fp32 or bf16, got " + precision);
  if (precision == "bf16") {
    if (const std::string why = bf16_unavailable_reason(); !why.empty()) throw UsageError("stream: --precision bf16: " + why);
  }

  if (!postprocess.empty() && out_dir.empty()) throw UsageError("stream: --postprocess refines the final motion.npz: give --out-dir");
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  const PostprocessChain chain =
      PostprocessChain::build(registry, postprocess.empty() ? nlohmann::json() : read_postprocess_argument(postprocess), "--postprocess");
  TrainedModel model = load_trained_model(checkpoint, registry);
  refuse_ddim_options_for_baseline("stream", checkpoint, model.baseline != nullptr, ddim_options_given(vm));
  if (model.baseline && precision == "bf16") throw UsageError("stream: " + checkpoint + " is a learned baseline, which samples in fp32: leave out --precision bf16");
  const TrainedWindows trained = trained_windows(model);
  if (!memory_arg.empty()) sampling.memory = memory_argument(memory_arg);
  const auto memory = registry.create_as<MemoryStrategy>(sampling.resolved_memory(trained), "--memory");
  if (!out_dir.empty()) fs::create_directories(out_dir);
  AutoregressiveOptions o = sampling.window_options(trained, 1, static_cast<uint64_t>(seed));
  o.bf16 = precision == "bf16";
  CommandLines input(STDIN_FILENO);
  LineWriter out(STDOUT_FILENO, stdout_timeout);
  // A rejected line is echoed back in part: its bytes (maybe not UTF-8, maybe cut inside a
  // character) must not make the reply invalid JSON or throw.
  const auto emit = [&out](const nlohmann::json& line) {
    out.write_line(line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  };
  bool stop = false;
  std::vector<double> latencies;
  AutoregressiveHooks hooks;
  hooks.before_window = [&](int64_t, int64_t start, std::vector<PromptSegment>& schedule, std::vector<DisturbanceEvent>& events) {
    for (const CommandLines::Line& line : input.poll_lines()) {
      if (line.dropped_bytes > 0) {
        const std::string what = "a command line of " + std::to_string(line.dropped_bytes) + " bytes (over " + std::to_string(kMaxCommandBytes) + ")";
        log_warn("stream: ignored ", what);
        emit({{"error", "ignored " + what}});
        continue;
      }
      if (line.text.find_first_not_of(" \t\r") == std::string::npos) continue;
      try {
        apply_stream_command(line.text, start, model.persons, schedule, events, stop);
      } catch (const Error& e) {
        log_warn("stream: ignored stdin line: ", e.what());
        emit({{"error", e.what()}, {"line", line.text.substr(0, 200)}});
      }
    }
    if (stop) truncate_schedule(schedule, start);
  };
  nlohmann::json windows = nlohmann::json::array();
  const auto start = std::chrono::steady_clock::now();
  // Real time: a player starts when the first window is ready and plays at the model's rate.
  RealTimeClock clock(model.fps);
  hooks.on_window = [&](const WindowRecord& r) {
    latencies.push_back(r.seconds);
    const double lead = clock.window_ready(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), r.start + r.frames);
    windows.push_back({{"window", r.index}, {"start", r.start}, {"frames", r.frames}, {"text", r.text}, {"seconds", r.seconds}, {"lead_s", lead}});
    emit(window_line(r, model.fps, lead, emit_kind, out_dir));
  };
  const at::Tensor x = sample_autoregressive(autoregressive_model(model), *memory, {{prompt, frames}}, {}, o, hooks);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double mean = 0, worst = 0;
  for (double l : latencies) {
    mean += l / static_cast<double>(latencies.size());
    worst = std::max(worst, l);
  }
  const nlohmann::json postprocess_report = out_dir.empty() || x.size(1) == 0 ? nlohmann::json() : write_final_motion(x[0], model.fps, prompt, out_dir, chain);
  const double frames_per_second = seconds > 0 ? static_cast<double>(x.size(1)) / seconds : 0.0;
  log_info("stream: ", latencies.size(), " windows, ", x.size(1), " frames in ", seconds, " s; latency per window mean ", mean, " s, max ",
           worst, " s (", frames_per_second, " frames/s; real time is ", model.fps, "); first window after ", clock.first_window_seconds(),
           " s, ", clock.kept_up() ? "kept up with real time" : "fell behind real time by " + std::to_string(-clock.smallest_lead()) + " s");
  const nlohmann::json done = {{"done", true}, {"windows", latencies.size()}, {"frames", x.size(1)}, {"seconds", seconds}, {"latency_mean_s", mean},
        {"first_window_s", clock.first_window_seconds()}, {"real_time_factor", frames_per_second / model.fps}, {"smallest_lead_s", clock.smallest_lead()},
        {"kept_up", clock.kept_up()}, {"omp_wait_policy", omp_wait_policy()},
        {"latency_max_s", worst}, {"frames_per_second", frames_per_second}, {"memory", memory->config()}, {"window_frames", o.window_frames}, {"seam_blend_frames", o.seam_blend_frames}, {"seam_anchor", o.seam_anchor}, {"seam_inpaint_frames", o.seam_inpaint_frames},
        {"postprocess", chain.config()}, {"postprocess_report", postprocess_report}};
  if (!out_dir.empty() && x.size(1) > 0) {
    nlohmann::json summary = done;
    summary["windows"] = windows;
    summary["prompt"] = prompt;
    summary["checkpoint"] = fs::absolute(checkpoint).string();
    summary["seed"] = seed;
    write_json_atomic(fs::path(out_dir) / "stream.json", summary);
    render::write_viewer_if_available(fs::path(out_dir) / "viewer.html", viewer_panels_of(out_dir), prompt);
  }
  emit(done);
  return 0;
}

}  // namespace interact2ar::cli
