// `interact2ar probe`: how much of its noisy input a trained denoiser uses.
//
//   probe --checkpoint C [--split val] [--windows 64] [--given K] [--seed S] [--weights ema|raw] [--data DIR] [--out FILE.json]
//
// Windows (or crops) of a split of the checkpoint's own data, drawn as its training drew them
// (training/diffusion_batch.h: ground frame, memory from the truth before each window, every
// window with history given its first K frames when K > 0), noised to fixed diffusion steps t;
// per t, the mean joint error (cm) of the denoiser's x0 prediction against the truth at the
// first frame not given, the middle and the last frame, beside that of the noisy input read as x0
// (what a denoiser that copied its input would score); the mean split into the root's error (in
// the JSON also per axis) and the pose's about the root; and the predicted root's speed against
// the truth's. At t = 0
// the input is the truth to a few millimetres: a prediction far from it there does not read its
// input, and sampling, whose last steps are near t = 0, cannot add back what it discards.
#include <ATen/ATen.h>
#include <torch/torch.h>

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <vector>

#include "cli_util.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/data_reference.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/suggest.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/training/diffusion_batch.h"

namespace interact2ar::cli {

namespace {

constexpr int64_t kProbeSteps[] = {0, 100, 300, 500, 700, 900, 999};

struct ProbeArgs {
  std::string checkpoint, split = "val", out, weights, data;
  int64_t windows = 64, given = -1, seed = 0;
};

// The batch options the checkpoint was trained with (its resolved "training"), with every random
// dropout off and, with `given` > 0, the given frames in every window that has history.
training::DiffusionBatchOptions probe_batch_options(const TrainedModel& model, int64_t windows, int64_t given) {
  training::DiffusionBatchOptions o = train_batch_options(model.config.value("training", nlohmann::json::object()));
  o.batch_size = windows;
  o.canonical_crops = model.canonical_crops;
  o.memory_dropout = 0;
  o.memory_noise = 0;
  o.condition_dropout = 0;
  o.seam_given_frames = given;
  o.seam_given_probability = 1.0;
  o.max_timestep = 0;  // the batch's own timesteps are unused: probe noises at kProbeSteps
  return o;
}

// Mean over valid rows and frames of the per-frame joint distance [B, T] (metres), at `frame`
// (-1: over all frames; a [B] tensor: each row's own frame), in centimetres.
double mean_cm(const at::Tensor& distance, const at::Tensor& valid, int64_t frame) {
  const at::Tensor d = frame < 0 ? distance : distance.select(1, frame);
  const at::Tensor v = (frame < 0 ? valid : valid.select(1, frame)).to(at::kFloat);
  return 100.0 * (d * v).sum().item<double>() / std::max(1.0, v.sum().item<double>());
}
double mean_cm(const at::Tensor& distance, const at::Tensor& valid, const at::Tensor& frames) {
  const at::Tensor index = frames.view({-1, 1});
  return mean_cm(distance.gather(1, index), valid.gather(1, index), 0);
}

// Mean root speed (cm per frame) over valid frame pairs of normalised motion x [B, T, P, D].
double root_speed(const at::Tensor& x, const at::Tensor& mean, const at::Tensor& std, const at::Tensor& valid) {
  const at::Tensor root = (x * std + mean).narrow(-1, motion::kTranslationOffset, motion::kTranslationSize);
  const int64_t T = root.size(1);
  const at::Tensor step = (root.narrow(1, 1, T - 1) - root.narrow(1, 0, T - 1)).norm(2, -1).mean(-1);  // [B, T-1]
  const at::Tensor both = (valid.narrow(1, 1, T - 1) & valid.narrow(1, 0, T - 1)).to(at::kFloat);
  return 100.0 * (step * both).sum().item<double>() / std::max(1.0, both.sum().item<double>());
}

// The root's mean absolute error (cm) along each axis of the ground frame (x, y up, z: person 1's
// facing at the window's start) over valid frames and people; root_difference [B, T, P, 3].
std::vector<double> root_error_by_axis(const at::Tensor& root_difference, const at::Tensor& valid) {
  const at::Tensor d = root_difference.abs().mean(2);  // [B, T, 3]
  const at::Tensor v = valid.to(at::kFloat).unsqueeze(-1);
  const at::Tensor m = 100.0 * (d * v).sum(at::IntArrayRef{0, 1}) / std::max(1.0, valid.sum().item<double>());
  return {m[0].item<double>(), m[1].item<double>(), m[2].item<double>()};
}

}  // namespace

int probe_command(const GlobalOptions& global, const Args& args) {
  ProbeArgs a;
  po::options_description options("probe options");
  options.add_options()
      ("checkpoint", po::value<std::string>(&a.checkpoint)->required(), "checkpoint.pt of a diffusion model")
      ("split", po::value<std::string>(&a.split)->default_value(a.split), "which split of the checkpoint's data: train, val or test")
      ("windows", po::value<int64_t>(&a.windows)->default_value(a.windows), "windows (or crops) drawn")
      ("given", po::value<int64_t>(&a.given)->default_value(a.given), "leading frames given clean in windows with history (-1: the checkpoint's seam_given_frames)")
      ("seed", po::value<int64_t>(&a.seed)->default_value(a.seed), "seed of the draw and the noise")
      ("out", po::value<std::string>(&a.out), "also write the table as JSON here")
      ("data", po::value<std::string>(&a.data), "the dataset folder (default: the checkpoint's data.root)");
  add_weights_option(options, a.weights);
  po::variables_map vm;
  if (!parse_command("probe", "probe --checkpoint C [--split val --windows 64 --given K --seed S --weights ema|raw --data DIR --out FILE.json]", args, options, {}, vm)) return 0;
  if (a.split != "train" && a.split != "val" && a.split != "test") {
    throw UsageError("probe: --split must be train, val or test, got '" + a.split + "'" + did_you_mean(a.split, {"train", "val", "test"}));
  }
  if (a.windows < 1 || a.windows > 4096) throw UsageError("probe: --windows must be 1..4096, got " + std::to_string(a.windows));
  if (a.seed < 0) throw UsageError("probe: --seed must be >= 0");
  const bool moving_averages = moving_average_weights("probe", a.weights);
  PluginRegistry registry;
  load_plugins(registry, global.plugin_dirs);
  TrainedModel model = load_trained_model(a.checkpoint, registry, moving_averages);
  if (!model.denoiser) throw UsageError("probe: " + a.checkpoint + " is a learned baseline; probe reads diffusion denoisers");
  const int64_t given = a.given >= 0 ? a.given : model.seam_given_frames;
  const training::DiffusionBatchOptions o = probe_batch_options(model, a.windows, given);
  if (given > 0 && o.window_frames == 0) throw UsageError("probe: --given needs a checkpoint trained in windows");
  if (!a.data.empty()) model.config["data"]["root"] = a.data;
  const std::string data_root = model.config["data"].value("root", std::string());
  if (!std::filesystem::is_directory(data_root)) {
    throw DataError("probe: the checkpoint's data folder \"" + data_root + "\" is not here" + (a.data.empty() ? " (--data DIR names another)" : ""));
  }
  const std::optional<data::DatasetSplit> split = dataset_split_of(model.config, a.split);
  if (!split || split->sequences.empty()) {
    throw DataError("probe: the " + a.split + " split of the checkpoint's data (" + data_root + ") is not here or empty");
  }
  std::unique_ptr<MemoryStrategy> memory;
  if (o.window_frames > 0) memory = registry.create_as<MemoryStrategy>(model.config["training"]["memory"], "/training/memory");
  c10::NoGradGuard no_grad;
  const diffusion::CosineSchedule schedule;
  const training::DiffusionBatchSampler sampler(split->sequences, o, model.mean, model.std, schedule, memory.get());
  at::Generator gen = at::detail::createCPUGenerator(static_cast<uint64_t>(a.seed));
  const auto pick = at::randint(0, static_cast<int64_t>(split->sequences.size()), {a.windows}, gen, at::kLong);
  const training::DiffusionBatch batch = sampler.draw(pick, gen);
  const at::Tensor condition = model.text->encode(batch.texts).pooled.to(at::kFloat);
  const auto joints = [&](const at::Tensor& x) { return motion::forward_kinematics(x * model.std + model.mean).positions; };  // [B, T, P, J, 3]
  const auto error = [](const at::Tensor& p, const at::Tensor& q) { return (p - q).norm(2, -1).mean({2, 3}); };  // [B, T]
  // Where the joints' error comes from: the root's translation (joint 0), or the pose about it.
  const auto root_difference = [](const at::Tensor& p, const at::Tensor& q) { return p.select(3, 0) - q.select(3, 0); };  // [B, T, P, 3]
  const auto pose_error = [&](const at::Tensor& p, const at::Tensor& q) {
    return error(p - p.narrow(3, 0, 1), q - q.narrow(3, 0, 1));
  };
  const at::Tensor truth = joints(batch.x0);
  const int64_t T = batch.x0.size(1), B = batch.x0.size(0);
  const double truth_speed = root_speed(batch.x0, model.mean, model.std, batch.valid);
  // Each row's first frame that is not given: where a prediction begins to count.
  const at::Tensor first_new = batch.given.defined() ? batch.given.sum(1).to(at::kLong) : at::zeros({B}, at::kLong);

  std::cout << "probe " << a.checkpoint << ": " << B << (o.window_frames > 0 ? " windows" : " crops") << " of " << T << " frames from the "
            << a.split << " split" << (given > 0 ? ", " + std::to_string(given) + " leading frames given" : "") << "; joint error in cm\n"
            << "     t   input   x0 first new   x0 middle   x0 last   x0 mean   x0 root   x0 pose   root speed / truth's\n";
  nlohmann::json rows = nlohmann::json::array();
  for (const int64_t t : kProbeSteps) {
    const at::Tensor steps = at::full({B}, t, at::kLong);
    const at::Tensor x_t = training::noised_input(batch, schedule, steps);
    DenoiserInput in;
    in.x_t = x_t;
    in.timesteps = steps;
    in.condition = condition;
    in.keep_condition = at::ones({B}, at::kBool);
    in.frame_valid = batch.valid;
    in.memory = batch.memory;
    in.memory_offsets = batch.memory_offsets;
    in.memory_valid = batch.memory_valid;
    const at::Tensor predicted = model.denoiser->forward(in).to(at::kFloat);
    const at::Tensor predicted_joints = joints(predicted);
    const at::Tensor e = error(predicted_joints, truth), e_in = error(joints(x_t), truth);
    const at::Tensor root = root_difference(predicted_joints, truth);
    const nlohmann::json row = {{"t", t},
                                {"input_cm", mean_cm(e_in, batch.valid, -1)},
                                {"x0_first_new_cm", mean_cm(e, batch.valid, first_new)},
                                {"x0_middle_cm", mean_cm(e, batch.valid, T / 2)},
                                {"x0_last_cm", mean_cm(e, batch.valid, T - 1)},
                                {"x0_mean_cm", mean_cm(e, batch.valid, -1)},
                                {"x0_root_cm", mean_cm(root.norm(2, -1).mean(2), batch.valid, -1)},
                                {"x0_pose_cm", mean_cm(pose_error(predicted_joints, truth), batch.valid, -1)},
                                {"x0_root_cm_by_axis", root_error_by_axis(root, batch.valid)},
                                {"root_speed_ratio", truth_speed > 0 ? root_speed(predicted, model.mean, model.std, batch.valid) / truth_speed : 0.0}};
    rows.push_back(row);
    std::cout << std::fixed << std::setprecision(1) << std::setw(6) << t << std::setw(8) << row["input_cm"].get<double>() << std::setw(15)
              << row["x0_first_new_cm"].get<double>() << std::setw(12) << row["x0_middle_cm"].get<double>() << std::setw(10)
              << row["x0_last_cm"].get<double>() << std::setw(10) << row["x0_mean_cm"].get<double>() << std::setw(10)
              << row["x0_root_cm"].get<double>() << std::setw(10) << row["x0_pose_cm"].get<double>() << std::setprecision(2) << std::setw(14)
              << row["root_speed_ratio"].get<double>() << "\n";
  }
  if (!a.out.empty()) {
    write_json_atomic(a.out, {{"checkpoint", a.checkpoint}, {"weights", a.weights}, {"step", model.step}, {"split", a.split}, {"windows", B}, {"frames", T},
                              {"given_frames", given}, {"seed", a.seed}, {"truth_root_speed_cm_per_frame", truth_speed}, {"rows", rows}});
  }
  return 0;
}

}  // namespace interact2ar::cli
