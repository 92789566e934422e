// Job "train": trains a text encoder and a denoiser (plugins) as a diffusion model on an
// Inter-X-layout dataset.
//
// The loop is made of the training pieces (training/*.h): a SequencePicker says which sequences a
// step trains on, a DiffusionBatchSampler draws their crops (or windows with memory), texts,
// diffusion steps and noise, diffusion_forward_backward() computes the loss on slices of the
// batch at once, AdamW steps with warm-up and the learning-rate schedule, a MovingAverage follows
// the weights (what generation uses), and save_training_checkpoint() writes checkpoint.pt
// atomically. An InterruptGuard turns Ctrl-C into a checkpoint and a clean stop. Under
// `interact2ar launch` each rank computes its rows of every batch and the ranks sum their
// gradients (training/data_parallel.h); rank 0 alone writes.
//
// Outputs in the run folder: checkpoint.pt, train_log.jsonl (every `log_every` steps: each loss
// term, the total, the learning rate, the gradient norm), loss_curve.png (refreshed at every
// checkpoint). `--resume` continues from checkpoint.pt where it stopped, bit for bit. A NaN or
// infinite loss stops training with an error and leaves the last good checkpoint untouched.
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <tuple>
#include <unordered_map>

#include "interact2ar/autocast.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/diffusion/prediction.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/threads.h"
#include "interact2ar/training/data_parallel.h"
#include "interact2ar/training/diffusion_batch.h"
#include "interact2ar/training/diffusion_step.h"
#include "interact2ar/training/distributed.h"
#include "interact2ar/training/interrupt_guard.h"
#include "interact2ar/training/loss_curves.h"
#include "interact2ar/training/moving_average.h"
#include "sections.h"
#include "train_job.h"

namespace interact2ar {

namespace fs = std::filesystem;

TrainSettings TrainSettings::read(OptionReader& r) {
  TrainSettings s;
  s.batch_size = r.get<int64_t>("batch_size", s.batch_size, "sequences per step", Bounds::at_least(1));
  s.epochs = r.get<int64_t>("epochs", s.epochs,
                            "length in passes over the training sequences, each a fresh shuffle without replacement (0: use steps)",
                            Bounds::at_least(0));
  if (s.epochs > 0 && r.has("steps")) r.fail("epochs", "give either steps or epochs, not both");
  // With epochs the number of steps depends on the dataset: it is computed when the data is
  // loaded (and logged), not recorded here.
  if (s.epochs == 0) s.steps = r.get<int64_t>("steps", s.steps, "optimizer steps in total", Bounds::at_least(1));
  s.learning_rate = r.get<double>("learning_rate", s.learning_rate, "AdamW learning rate after warm-up", Bounds::greater_than(0));
  s.weight_decay = r.get<double>("weight_decay", s.weight_decay, "AdamW weight decay", Bounds::at_least(0));
  s.warmup_steps = r.get<int64_t>("warmup_steps", s.warmup_steps, "steps of linear learning-rate warm-up", Bounds::at_least(0));
  s.lr_schedule = r.choice("lr_schedule", s.lr_schedule, {"constant", "cosine"},
                           "learning rate after warm-up: constant, or cosine decay to final_lr_fraction at the last step");
  s.final_lr_fraction = r.get<double>("final_lr_fraction", s.final_lr_fraction,
                                      "cosine schedule: the last step's learning rate as a fraction of learning_rate", Bounds::in_range(0, 1));
  s.precision = r.choice("precision", s.precision, {"fp32", "bf16"},
                         "arithmetic of the forward passes: fp32, or bf16 under CPU autocast (losses and weights stay fp32)");
  if (s.precision == "bf16") {
    if (const std::string why = bf16_unavailable_reason(); !why.empty()) r.fail("precision", why);
  }
  s.grad_clip = r.get<double>("grad_clip", s.grad_clip, "gradient norm clip (0: none)", Bounds::at_least(0));
  s.ema_decay = r.get<double>("ema_decay", s.ema_decay, "decay of the weights' moving average", Bounds::in_range(0, 1));
  s.crop_frames = r.get<int64_t>("crop_frames", s.crop_frames, "frames of each training crop (at the dataset rate)", Bounds::at_least(2));
  s.condition_dropout = r.get<double>("condition_dropout", s.condition_dropout, "probability of dropping the text (classifier-free guidance)", Bounds::in_range(0, 1));
  s.log_every = r.get<int64_t>("log_every", s.log_every, "steps between log lines", Bounds::at_least(1));
  s.checkpoint_every = r.get<int64_t>("checkpoint_every", s.checkpoint_every, "steps between checkpoints", Bounds::at_least(1));
  s.parallel_shards = r.get<int64_t>("parallel_shards", s.parallel_shards,
                                     "batch slices computed at once, one torch thread each (1: the whole batch on every thread)", Bounds::in_range(1, 64));
  s.threads = read_threads(r);
  s.normalise_rotations = r.get<bool>("normalise_rotations", s.normalise_rotations,
                                      "normalise the 6D rotation parts with the dataset's mean and std (false: only the translation)");
  s.canonical_crops = r.get<bool>("canonical_crops", s.canonical_crops,
                                  "express each crop in the ground frame of P1's first frame (a window: of P1's frame before it)");
  s.closest_approach_crops = r.get<double>("closest_approach_crops", s.closest_approach_crops,
                                         "probability that a crop holds the frame where the two people come closest (else uniform)",
                                         Bounds::in_range(0, 1));
  s.closest_approach_margin = r.get<int64_t>("closest_approach_margin", s.closest_approach_margin,
                                            "closest-approach crops: frames at least between that frame and either end of the crop",
                                            Bounds::at_least(0));
  if (s.closest_approach_margin > 0 && s.closest_approach_crops == 0) {
    r.fail("closest_approach_margin", "needs closest_approach_crops > 0 (it places the closest approach inside those crops)");
  }
  if (2 * s.closest_approach_margin >= s.crop_frames) {
    r.fail("closest_approach_margin", "must be less than half of crop_frames (" + std::to_string(s.crop_frames) + "), got " +
                                          std::to_string(s.closest_approach_margin));
  }
  s.window_frames = r.get<int64_t>("window_frames", s.window_frames,
                                   "autoregressive training: frames per window, with memory of the frames before it (0: off, whole crops)",
                                   Bounds::at_least(0));
  s.memory = r.raw("memory", "memory.mixed", "memory plugin of autoregressive training (used when window_frames > 0)");
  s.memory_dropout = r.get<double>("memory_dropout", s.memory_dropout,
                                   "probability of masking a sample's whole memory (the model also learns to start without one)",
                                   Bounds::in_range(0, 1));
  s.memory_noise = r.get<double>("memory_noise", s.memory_noise,
                                 "std of Gaussian noise (normalised units) on the history before each window, as memory and seam term see it: memory as imperfect as generated memory (0: none)",
                                 Bounds::at_least(0));
  s.seam_given_frames = r.get<int64_t>("seam_given_frames", s.seam_given_frames,
                                       "autoregressive training: a window with history starts with this many of its frames given clean (in the input and the loss), as seam inpainting hands them at sampling (0: off)",
                                       Bounds::at_least(0));
  s.seam_given_probability = r.get<double>("seam_given_probability", s.seam_given_probability,
                                           "probability that a window with history has its seam_given_frames given (else it is noised whole)",
                                           Bounds::in_range(0, 1));
  s.max_timestep = r.get<int64_t>("max_timestep", s.max_timestep,
                                  "diagnostic: draw diffusion steps below this only, e.g. 100 to see whether the denoiser can learn to "
                                  "reproduce a nearly clean input (0: all steps)",
                                  Bounds::in_range(0, diffusion::kTrainingSteps));
  if (s.seam_given_frames > 0 && s.seam_given_frames >= s.window_frames) {
    r.fail("seam_given_frames", "needs window_frames > 0 and must be below it (" + std::to_string(s.window_frames) + "), got " +
                                    std::to_string(s.seam_given_frames));
  }
  if (s.window_frames > 0 && s.closest_approach_crops > 0) {
    r.fail("closest_approach_crops", "applies to whole crops only (window_frames 0): windows start uniformly so memory sees every history");
  }
  OptionReader pretraining(r.raw("text_pretraining", nlohmann::json::object(),
                                  "contrastive pretraining of the text encoder before the diffusion training (steps 0: none)"),
                           r.pointer_of("text_pretraining"), "text_pretraining");
  s.text_pretraining = text::ContrastivePretrainingOptions::read(pretraining);
  pretraining.finish();
  r.set_resolved("text_pretraining", pretraining.resolved());
  if (s.window_frames == 1) r.fail("window_frames", "window_frames must be 0 (off) or >= 2 (the velocity terms need two frames)");
  return s;
}

double TrainSettings::learning_rate_at(int64_t step) const {
  const int64_t warmup = std::max<int64_t>(1, warmup_steps);
  if (step + 1 < warmup) return learning_rate * static_cast<double>(step + 1) / static_cast<double>(warmup);
  if (lr_schedule == "constant") return learning_rate;
  // Cosine from the first step after warm-up (fraction 0) to the last step (fraction 1).
  const int64_t decay_steps = steps - warmup;
  const double fraction = decay_steps <= 0 ? 1.0 : std::min(1.0, static_cast<double>(step + 1 - warmup) / static_cast<double>(decay_steps));
  const double cosine = 0.5 * (1.0 + std::cos(M_PI * fraction));
  return learning_rate * (final_lr_fraction + (1.0 - final_lr_fraction) * cosine);
}

namespace {

// Every description of the training sequences with its action: what the text pretraining trains
// on and its separation is measured on.
text::DescribedItems described_items(const std::vector<data::MotionSequence>& train) {
  text::DescribedItems items;
  for (const auto& seq : train) {
    items.descriptions.push_back(seq.texts);
    items.labels.push_back(seq.action);
  }
  return items;
}

nlohmann::json separation_json(const text::TextSeparation& s) {
  return {{"nearest_own_action_mean", s.nearest_own_mean}, {"mean_distance_between_action_means", s.mean_distance_between_means},
          {"mean_norm", s.mean_norm}, {"texts", s.texts}, {"actions", s.labels}};
}

}  // namespace

// The text pretraining stage: contrastive steps on the training descriptions, each logged to
// train_log.jsonl ({"text_step", "contrastive"}), and the separation of the actions' descriptions
// before and after ({"text_separation_before", "text_separation_after"}). Its own generator, so
// the diffusion batches are the same with or without it.
nlohmann::json pretrain_text(TextEncoder& encoder, const std::vector<data::MotionSequence>& train,
                             const text::ContrastivePretrainingOptions& options, const RunContext& context, const fs::path& log_file) {
  const text::DescribedItems items = described_items(train);
  const text::TextSeparation before = text::measure_separation(encoder, items);
  LineLog log(log_file);
  at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train/text_pretraining"));
  const double loss = text::pretrain_text_encoder(encoder, items, options, gen, [&](int64_t step, double value) {
    log.write_line(nlohmann::json{{"text_step", step}, {"contrastive", value}}.dump());
  });
  const text::TextSeparation after = text::measure_separation(encoder, items);
  log.write_line(nlohmann::json{{"text_separation_before", separation_json(before)}, {"text_separation_after", separation_json(after)}}.dump());
  log_info("train: text pretraining (", options.steps, " steps, positives \"", options.positives, "\"): descriptions nearest their own action's mean ",
           static_cast<int>(std::lround(100 * before.nearest_own_mean)), "% -> ", static_cast<int>(std::lround(100 * after.nearest_own_mean)), "%",
           options.freeze ? "; the encoder is frozen from here" : "");
  return {{"steps", options.steps}, {"final_loss", loss}, {"positives", options.positives}, {"frozen", options.freeze},
          {"separation_before", separation_json(before)}, {"separation_after", separation_json(after)}};
}

std::vector<std::string> descriptions_of(const std::vector<data::MotionSequence>& train) {
  std::vector<std::string> texts;
  for (const auto& seq : train)
    for (const auto& t : seq.texts) texts.push_back(t);
  std::sort(texts.begin(), texts.end());
  texts.erase(std::unique(texts.begin(), texts.end()), texts.end());
  return texts;
}

std::unordered_map<std::string, torch::Tensor> pooled_vectors_of(TextEncoder& encoder, const std::vector<data::MotionSequence>& train) {
  const std::vector<std::string> texts = descriptions_of(train);
  const torch::Tensor pooled = text::pooled_vectors(encoder, texts);
  std::unordered_map<std::string, torch::Tensor> out;
  for (size_t k = 0; k < texts.size(); ++k) out.emplace(texts[k], pooled[static_cast<int64_t>(k)]);
  return out;
}

Normalisation training_normalisation(const TrainSettings& s, const data::InterXDataset& ds, const std::vector<data::MotionSequence>& train) {
  torch::Tensor mean = ds.mean.to(torch::kFloat).clone(), std = ds.std.to(torch::kFloat);
  if (s.canonical_crops) {
    std::tie(mean, std) = training::ground_frame_statistics(train, s.window_frames > 0 ? s.window_frames : s.crop_frames, s.window_frames > 0);
  }
  std = std.clamp_min(1e-2);
  if (!s.normalise_rotations) {
    const int64_t rotations = motion::kFeatures - motion::kTranslationSize;
    mean.narrow(0, motion::kTranslationSize, rotations).zero_();
    std.narrow(0, motion::kTranslationSize, rotations).fill_(1.0f);
  }
  return {mean, std};
}

training::DiffusionBatchOptions training_batch_options(const TrainSettings& s) {
  training::DiffusionBatchOptions o;
  o.batch_size = s.batch_size;
  o.crop_frames = s.crop_frames;
  o.window_frames = s.window_frames;
  o.canonical_crops = s.canonical_crops;
  o.closest_approach_crops = s.closest_approach_crops;
  o.closest_approach_margin = s.closest_approach_margin;
  o.memory_dropout = s.memory_dropout;
  o.memory_noise = s.memory_noise;
  o.seam_given_frames = s.seam_given_frames;
  o.seam_given_probability = s.seam_given_probability;
  o.condition_dropout = s.condition_dropout;
  o.max_timestep = s.max_timestep;
  return o;
}

training::DiffusionBatchOptions train_batch_options(const nlohmann::json& training) {
  OptionReader r(training, "/training", "training");
  return training_batch_options(TrainSettings::read(r));
}

void throw_if_diverged(double total, int64_t step, const fs::path& checkpoint) {
  if (std::isfinite(total)) return;
  DataError e(std::string("training diverged: the loss is ") + (std::isnan(total) ? "NaN" : "infinite") + " at step " + std::to_string(step) +
              "; the last good checkpoint is untouched (lower training.learning_rate or raise warmup_steps)");
  e.set_file(checkpoint.string());
  throw e;
}

namespace {

// The trained modules, built through their plugins from the experiment's seed.
struct Modules {
  std::unique_ptr<TextEncoder> text;
  std::unique_ptr<Denoiser> denoiser;
};

class TrainJob : public Job {
 public:
  TrainJob(data::InterXOptions data, nlohmann::json text, nlohmann::json denoiser, diffusion::Prediction prediction, diffusion::LossOptions losses,
           TrainSettings s)
      : data_(std::move(data)), text_config_(std::move(text)), denoiser_config_(std::move(denoiser)), prediction_(prediction), losses_(losses), s_(s) {}

  nlohmann::json run(const RunContext& context) override {
    // The whole job on s_.threads (the shards on one each): not on the machine's count.
    ScopedTorchThreads job_threads(static_cast<int>(s_.threads));
    const std::string kernels = blas_kernels(), pins = kernel_pins();
    log_info("train: ", s_.threads, " torch thread(s), BLAS kernels: ", kernels.empty() ? "not OpenBLAS" : "OpenBLAS " + kernels,
             pins.empty() ? "" : ", " + pins);
    training::ProcessGroup* group = context.group;
    (void)training::rows_of_rank(group, s_.batch_size);  // a batch too small for the ranks fails before any work
    const data::InterXDataset ds = data::load_interx(data_);
    const auto& train = ds.splits.at("train").sequences;
    if (train.empty()) {
      DataError e("the train split has no sequences");
      e.set_file(data_.root);
      throw e;
    }
    const int64_t steps_per_epoch = resolve_epochs(static_cast<int64_t>(train.size()));
    const Normalisation norm = training_normalisation(s_, ds, train);
    losses_.fps = static_cast<double>(data_.target_fps);
    Modules m = build_modules(context);
    std::vector<torch::Tensor> params = checkpoint_parameters(*m.text, *m.denoiser);
    torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(s_.learning_rate).weight_decay(s_.weight_decay));
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train/batches"));

    const fs::path checkpoint = context.output_dir / "checkpoint.pt", log_file = context.output_dir / "train_log.jsonl";
    if (!context.resume && context.writes_outputs) std::ofstream(log_file, std::ios::trunc);
    const text::ContrastivePretrainingOptions& pretraining = s_.text_pretraining;
    const bool text_frozen = pretraining.steps > 0 && pretraining.freeze;
    nlohmann::json text_report = nlohmann::json::object();
    // Rank 0 pretrains; the others receive its weights with the rest below.
    if (pretraining.steps > 0 && !context.resume && context.writes_outputs) text_report = pretrain_text(*m.text, train, pretraining, context, log_file);
    training::start_from_rank0(group, params);
    // The averages start from the weights the diffusion training starts from (the pretrained
    // encoder's, when there is one); a resumed run reads them from the checkpoint.
    training::MovingAverage ema(params, s_.ema_decay);
    int64_t step = 0;
    if (context.resume) {
      const training::ResumeCheckpoint resume(group, checkpoint);
      step = load_training_checkpoint(resume.path(), *m.text, *m.denoiser, ema.averages(), optimizer, gen);
      if (context.writes_outputs) trim_log_after_step(log_file, step);  // lines a killed run logged after its last checkpoint
      log_info("train: resuming ", context.name, " at step ", step);
    }
    // A frozen encoder gets no gradients, so AdamW skips its weights (and their decay) and the
    // average keeps them; each training text's pooled vector is computed once.
    std::unordered_map<std::string, torch::Tensor> frozen_condition;
    if (text_frozen) {
      for (auto& p : m.text->module().parameters()) p.set_requires_grad(false);
      frozen_condition = pooled_vectors_of(*m.text, train);
    }
    Loop loop{context, m, params, optimizer, gen, ema, norm, steps_per_epoch, checkpoint, log_file, text_frozen ? &frozen_condition : nullptr,
              train.front().motion.size(1)};
    const LoopEnd end = train_loop(loop, train, step);
    nlohmann::json result = {{"steps", end.step}, {"final_loss", end.last_total}, {"interrupted", end.interrupted}, {"checkpoint", checkpoint.string()}};
    if (s_.epochs > 0) result["epochs"] = s_.epochs;
    // What the model depends on besides the configuration (threads.h).
    result["threads"] = s_.threads;
    result["world_size"] = group ? group->world().size : 1;
    result["blas_kernels"] = kernels;
    result["kernel_pins"] = pins;
    if (!text_report.empty()) result["text_pretraining"] = text_report;
    return result;
  }

 private:
  // Everything the loop works on, built by run().
  struct Loop {
    const RunContext& context;
    Modules& modules;
    std::vector<torch::Tensor>& params;
    torch::optim::AdamW& optimizer;
    at::Generator& gen;
    training::MovingAverage& ema;
    const Normalisation& norm;
    int64_t steps_per_epoch;
    fs::path checkpoint, log_file;
    const std::unordered_map<std::string, torch::Tensor>* frozen_condition;
    int64_t persons;  // people per training motion, recorded in the checkpoint
  };
  struct LoopEnd {
    int64_t step = 0;
    double last_total = 0;
    bool interrupted = false;
  };

  // With epochs the step count follows from the split's size; returns the steps per epoch (0
  // when the length is given in steps).
  int64_t resolve_epochs(int64_t sequences) {
    if (s_.epochs == 0) return 0;
    const int64_t steps_per_epoch = sequences / s_.batch_size;
    if (steps_per_epoch == 0) {
      throw ConfigError("an epoch needs at least batch_size (" + std::to_string(s_.batch_size) + ") training sequences; the train split of " +
                            data_.root + " has " + std::to_string(sequences),
                        "/training/epochs");
    }
    s_.steps = s_.epochs * steps_per_epoch;
    log_info("train: ", s_.epochs, " epochs of ", steps_per_epoch, " steps (", sequences, " training sequences, batch ", s_.batch_size, ", ",
             sequences % s_.batch_size, " left out of each shuffle) = ", s_.steps, " steps");
    return steps_per_epoch;
  }

  Modules build_modules(const RunContext& context) const {
    torch::manual_seed(derive_seed(context.seed, "train/init"));
    Modules m;
    m.text = context.registry->create_as<TextEncoder>(text_config_, "/model/text_encoder");
    m.denoiser = diffusion::as_x0_predictor(context.registry->create_as<Denoiser>(denoiser_config_, "/model/denoiser"), prediction_);
    if (m.text->pooled_dims() != m.denoiser->condition_dims()) {
      ConfigError e("the text encoder's pooled_dims (" + std::to_string(m.text->pooled_dims()) + ") must equal the denoiser's condition_dims (" +
                    std::to_string(m.denoiser->condition_dims()) + ")");
      e.set_pointer("/model/denoiser/condition_dims");
      throw e;
    }
    return m;
  }

  // Steps from `step` to s_.steps (or to an interrupt), logging, checkpointing and plotting.
  LoopEnd train_loop(Loop& loop, const std::vector<data::MotionSequence>& train, int64_t step) {
    const RunContext& context = loop.context;
    const nlohmann::json config = context.writes_outputs ? read_json_file(context.output_dir / "config.resolved.json") : nlohmann::json();
    // Every logged loss term gets a curve, the total first; a term with weight 0 is logged but
    // is not part of the total, so it is not drawn as if it were.
    std::set<std::string> not_curves = {"lr", "grad_norm", "epoch"};
    if (losses_.joint_affinity == 0) not_curves.insert("joint_affinity");
    training::LossCurves curves("total", not_curves);
    std::optional<LineLog> log;
    if (context.writes_outputs) {
      curves.read(loop.log_file, step);
      log.emplace(loop.log_file);
    }
    const training::InterruptGuard interrupt;
    ProgressOptions po;
    po.unit = "step";
    ProgressBar bar("train " + loop.context.name, s_.steps, po);
    bar.advance(step);
    if (loop.frozen_condition) loop.modules.text->module().eval();
    else loop.modules.text->module().train();
    loop.modules.denoiser->module().train();
    std::unique_ptr<MemoryStrategy> memory;
    if (s_.window_frames > 0) memory = loop.context.registry->create_as<MemoryStrategy>(s_.memory, "/training/memory");
    const diffusion::CosineSchedule schedule;
    const training::DiffusionBatchSampler sampler(train, training_batch_options(s_), loop.norm.mean, loop.norm.std, schedule, memory.get());
    training::SequencePicker picker(static_cast<int64_t>(train.size()), s_.batch_size, loop.steps_per_epoch, loop.context.seed, "train/epoch/");
    const training::DiffusionStepModel step_model{loop.modules.text.get(), loop.modules.denoiser.get(), loop.frozen_condition};
    const training::ShardRows rows = training::rows_of_rank(context.group, s_.batch_size);
    // A rank with one shard sums gradients during its backward pass (unless the environment says
    // not to); with several, after them.
    std::unique_ptr<training::OverlappedGradientSum> overlap;
    if (context.group && context.group->world().overlap_gradients && std::min(s_.parallel_shards, rows.count) == 1) overlap = std::make_unique<training::OverlappedGradientSum>(*context.group, loop.params);
    const training::DiffusionStepOptions step_options{s_.parallel_shards, s_.precision == "bf16", losses_, loop.norm.mean, loop.norm.std,
                                                      context.group, overlap.get()};
    const std::vector<torch::Tensor> unsummed = overlap ? std::vector<torch::Tensor>() : loop.params;
    const std::string title = "training loss, " + loop.context.name;
    LoopEnd end{step, 0, false};
    while (end.step < s_.steps) {
      // Every rank draws the whole batch (the generator stays in step on all) and computes its rows.
      const training::DiffusionBatch batch = sampler.draw(picker.pick(end.step, loop.gen), loop.gen);
      loop.optimizer.zero_grad();
      diffusion::LossTerms loss =
          training::diffusion_forward_backward(training::batch_rows(batch, rows.begin, rows.count), step_model, step_options);
      end.interrupted = sum_over_ranks(context.group, unsummed, loss, interrupt.requested());
      end.last_total = loss.total.item<double>();
      throw_if_diverged(end.last_total, end.step + 1, loop.checkpoint);
      const double grad_norm = s_.grad_clip > 0 ? torch::nn::utils::clip_grad_norm_(loop.params, s_.grad_clip) : 0.0;
      const double lr = s_.learning_rate_at(end.step);
      for (auto& group : loop.optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
      loop.optimizer.step();
      loop.ema.update();
      ++end.step;
      bar.set_field("loss", end.last_total);
      bar.advance();
      if (end.step % s_.log_every == 0 || end.step == s_.steps) {
        const nlohmann::json line = log_line(end.step, end.last_total, lr, grad_norm, loss, loop.steps_per_epoch);
        if (log) log->write_line(line.dump());
        curves.add(line);
      }
      if (end.step % s_.checkpoint_every == 0 || end.step == s_.steps || end.interrupted) {
        training::check_identical(context.group, loop.params, "parameters at step " + std::to_string(end.step));
        training::check_identical(context.group, loop.ema.averages(), "moving averages at step " + std::to_string(end.step));
        if (context.writes_outputs) {
          save(loop, end.step, config);
          curves.plot(context.output_dir / "loss_curve.png", title);
        }
      }
      if (end.interrupted) {
        log_warn("train: interrupted at step ", end.step, "; checkpoint saved, continue with --resume");
        break;
      }
    }
    bar.finish();
    // Once more at the end, so a run resumed after it finished redraws the curves too.
    if (context.writes_outputs) curves.plot(context.output_dir / "loss_curve.png", title);
    return end;
  }

  // With a group: the ranks' shares of the loss terms (and the gradients of `params`, those the
  // backward pass did not sum already) summed into the whole batch's, and whether any rank was
  // interrupted. Alone: `interrupted`.
  static bool sum_over_ranks(training::ProcessGroup* group, const std::vector<torch::Tensor>& params, diffusion::LossTerms& loss, bool interrupted) {
    if (!group) return interrupted;
    std::vector<double> values = {loss.total.item<double>()};
    for (const auto& [name, value] : loss.terms) values.push_back(value.item<double>());
    interrupted = training::sum_over_ranks(group, params, values, interrupted);
    loss.total = torch::tensor(values.front());
    size_t i = 1;
    for (auto& [name, value] : loss.terms) value = torch::tensor(values[i++]);
    return interrupted;
  }

  static nlohmann::json log_line(int64_t step, double total, double lr, double grad_norm, const diffusion::LossTerms& loss, int64_t steps_per_epoch) {
    nlohmann::json line = {{"step", step}, {"total", total}, {"lr", lr}, {"grad_norm", grad_norm}};
    if (steps_per_epoch > 0) line["epoch"] = (step - 1) / steps_per_epoch + 1;  // the epoch this step belongs to, from 1
    for (const auto& [name, value] : loss.terms) line[name] = value.item<double>();
    return line;
  }

  void save(Loop& loop, int64_t step, const nlohmann::json& config) const {
    TrainingCheckpoint state;
    state.averages = &loop.ema.averages();
    state.optimizer = &loop.optimizer;
    state.generator = &loop.gen;
    state.step = step;
    state.config = config;
    state.mean = loop.norm.mean;
    state.std = loop.norm.std;
    state.fps = losses_.fps;
    state.persons = loop.persons;
    save_training_checkpoint(loop.checkpoint, *loop.modules.text, *loop.modules.denoiser, state);
  }

  data::InterXOptions data_;
  nlohmann::json text_config_, denoiser_config_;
  diffusion::Prediction prediction_;
  diffusion::LossOptions losses_;
  TrainSettings s_;
};

}  // namespace

namespace {

// A learned baseline's training: no diffusion losses, its stages' steps from training.stages, and
// none of the settings that belong to diffusion windows, shards or bf16.
void read_baseline_training(OptionReader& experiment, OptionReader& t, TrainSpec& spec) {
  if (experiment.has("losses")) {
    throw ConfigError("a learned baseline trains with its own losses (its plugin options in model.baseline); remove \"losses\"", "/losses");
  }
  for (const char* key : {"steps", "epochs"}) {
    if (t.has(key)) t.fail(key, "a learned baseline's steps are given per stage in training.stages");
  }
  if (spec.settings.window_frames > 0) t.fail("window_frames", "a learned baseline trains on whole crops (window_frames 0)");
  if (spec.settings.parallel_shards > 1) t.fail("parallel_shards", "a learned baseline trains its batch in one piece (parallel_shards 1)");
  if (spec.settings.precision != "fp32") t.fail("precision", "a learned baseline trains in fp32");
  if (spec.settings.text_pretraining.steps == 0 || !spec.settings.text_pretraining.freeze) {
    t.fail("text_pretraining", "a learned baseline conditions on a pretrained, frozen text encoder (the recipe of the diffusion rows): set steps > 0 and freeze true");
  }
  const nlohmann::json stages = t.raw("stages", nullptr, "a learned baseline: optimiser steps of each of its training stages, in its order");
  if (!stages.is_object() || stages.empty()) t.fail("stages", "give the steps of each stage of the baseline, e.g. {\"vqvae\": 1000, \"transformer\": 2000}");
  int64_t total = 0;
  for (const auto& [name, steps] : stages.items()) {
    if (!steps.is_number_integer() || steps.get<int64_t>() < 1) {
      throw ConfigError("the steps of stage \"" + name + "\" must be a whole number >= 1, got " + steps.dump(), t.pointer_of("stages") + "/" + name);
    }
    spec.stage_steps[name] = steps.get<int64_t>();
    total += steps.get<int64_t>();
  }
  spec.settings.steps = total;
  t.set_resolved("steps", total);
}

}  // namespace

TrainSpec read_train_spec(OptionReader& experiment, const PluginRegistry& registry, const std::string& default_data_root) {
  TrainSpec spec;
  spec.data = read_data_section(experiment, "the dataset (data/interx.h options)", default_data_root);
  OptionReader model(experiment.raw("model", nlohmann::json::object(), "text encoder and denoiser (or learned baseline) plugins"), "/model", "model");
  spec.text_encoder = model.raw("text_encoder", {{"type", "text_encoder.glove_transformer"}}, "text encoder plugin and its options");
  model.set_resolved("text_encoder", registry.resolve(spec.text_encoder, "/model/text_encoder", PluginKind::kTextEncoder));
  const bool learned_baseline = model.has("baseline");
  if (learned_baseline) {
    if (model.has("denoiser")) model.fail("denoiser", "give a denoiser (a diffusion model) or a baseline, not both");
    if (model.has("prediction")) model.fail("prediction", "is a diffusion denoiser's option; a learned baseline has none");
    spec.baseline = model.raw("baseline", nullptr, "learned baseline plugin and its options (learned_baseline.h)");
    model.set_resolved("baseline", registry.resolve(spec.baseline, "/model/baseline", PluginKind::kBaseline));
  } else {
    spec.denoiser = model.raw("denoiser", {{"type", "denoiser.multihead"}}, "denoiser plugin and its options");
    model.set_resolved("denoiser", registry.resolve(spec.denoiser, "/model/denoiser", PluginKind::kDenoiser));
    spec.prediction = diffusion::parse_prediction(
        model.choice("prediction", diffusion::to_string(spec.prediction), diffusion::prediction_names(),
                     "what the denoiser's output stands for: x0 itself, or the velocity v, from which x0 = sqrt(ab) x_t - sqrt(1 - ab) v (diffusion/prediction.h)"),
        model.pointer_of("prediction"));
  }
  model.finish();
  experiment.set_resolved("model", model.resolved());
  if (!learned_baseline) {
    OptionReader l(experiment.raw("losses", nlohmann::json::object(), "loss weights and thresholds"), "/losses", "losses");
    spec.losses = diffusion::LossOptions::read(l);
    l.finish();
    experiment.set_resolved("losses", l.resolved());
  }
  OptionReader t(experiment.raw("training", nlohmann::json::object(), "optimisation settings"), "/training", "training");
  spec.settings = TrainSettings::read(t);
  if (learned_baseline) {
    read_baseline_training(experiment, t, spec);
  } else {
    spec.settings.memory = registry.resolve(spec.settings.memory, "/training/memory", PluginKind::kMemory);
    t.set_resolved("memory", spec.settings.memory);
  }
  t.finish();
  experiment.set_resolved("training", t.resolved());
  return spec;
}

std::unique_ptr<Job> make_train_job(const TrainSpec& spec) {
  if (!spec.baseline.is_null()) return make_baseline_train_job(spec);
  return std::make_unique<TrainJob>(spec.data, spec.text_encoder, spec.denoiser, spec.prediction, spec.losses, spec.settings);
}

JobSpec train_job_spec() {
  JobSpec spec;
  spec.name = "train";
  spec.distributed = true;
  spec.description = "train a text encoder and a denoiser as a diffusion model (or a learned baseline) on an Inter-X-layout dataset";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    return make_train_job(read_train_spec(experiment, registry));
  };
  return spec;
}

}  // namespace interact2ar
