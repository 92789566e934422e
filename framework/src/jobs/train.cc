// Job "train": trains a text encoder and a denoiser (plugins) as a diffusion model on an
// Inter-X-layout dataset.
//
// Each step draws a batch of training sequences, a random crop of `crop_frames` frames of each
// (shorter ones padded and masked), one of its descriptions, a diffusion step t uniformly, and
// drops the condition with probability `condition_dropout` (classifier-free guidance); the
// denoiser predicts x0 from the noised crop and diffusion/losses.h scores it. AdamW with linear
// warm-up, gradient clipping by norm, and an exponential moving average of the weights (EMA,
// what generation uses).
//
// Outputs in the run folder: checkpoint.pt (written to a temporary file, then renamed: model,
// EMA, optimizer, step, random-generator states and the resolved configuration), train_log.jsonl
// (every `log_every` steps: each loss term, the total, the learning rate, the gradient norm),
// loss_curve.png (refreshed at every checkpoint). `--resume` continues from checkpoint.pt where
// it stopped, bit for bit. A NaN or infinite loss stops training with an error and leaves the
// last good checkpoint untouched; Ctrl-C saves a checkpoint and stops.
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <thread>
#include <tuple>
#include <unordered_map>

#include "interact2ar/autocast.h"
#include "interact2ar/checkpoint.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/diffusion/losses.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "train_job.h"
#include "interact2ar/logging.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/motion/ground_frame.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/threads.h"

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

int64_t read_threads(OptionReader& r) {
  int64_t threads = r.get<int64_t>("threads", 0,
                                   "torch threads of the training outside the shards (0: --threads, all cores by default); the model depends on it",
                                   Bounds::in_range(0, 1024));
  if (threads == 0) threads = configured_threads();
  r.set_resolved("threads", threads);
  return threads;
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

// `people` [L, P, 315] in the ground frame of its frame `reference` (motion/ground_frame.h).
torch::Tensor in_ground_frame_of(const torch::Tensor& people, int64_t reference) {
  return motion::to_ground_frame(people.unsqueeze(0), motion::ground_frame_of(people.narrow(0, reference, 1))).squeeze(0);
}

// The first two people of a sequence, in the ground frame a window starting at `start` is trained
// in (P1's frame before the window; the window's own first frame when it starts the sequence),
// or as stored when `canonical` is off. [L, 2, 315].
torch::Tensor window_world(const data::MotionSequence& seq, int64_t start, bool canonical) {
  const torch::Tensor people = seq.motion.narrow(1, 0, 2);
  if (!canonical) return people;
  return in_ground_frame_of(people, std::max<int64_t>(start - 1, 0));
}

// Mean and std [315] of the representation as training sees it with canonical crops: crops of
// `frames` frames (windows, when `windows`) every `frames / 4` frames of every sequence, each in
// its ground frame. The dataset's own statistics are over the stored frame, where positions and
// headings spread over the whole room.
std::pair<torch::Tensor, torch::Tensor> ground_frame_statistics(const std::vector<data::MotionSequence>& train, int64_t frames,
                                                                bool windows) {
  torch::NoGradGuard no_grad;
  torch::Tensor sum = torch::zeros({motion::kFeatures}, torch::kDouble), sum_sq = sum.clone();
  int64_t count = 0;
  const int64_t stride = std::max<int64_t>(1, frames / 4);
  for (const auto& seq : train) {
    const int64_t L = seq.motion.size(0);
    for (int64_t start = 0; start == 0 || start + frames <= L; start += stride) {
      const int64_t n = std::min(frames, L - start);
      const torch::Tensor crop = windows ? window_world(seq, start, true).narrow(0, start, n)
                                         : in_ground_frame_of(seq.motion.narrow(1, 0, 2).narrow(0, start, n), 0);
      const torch::Tensor rows = crop.reshape({-1, motion::kFeatures}).to(torch::kDouble);
      sum += rows.sum(0);
      sum_sq += rows.square().sum(0);
      count += rows.size(0);
    }
  }
  const torch::Tensor mean = sum / static_cast<double>(count);
  const torch::Tensor var = (sum_sq / static_cast<double>(count) - mean.square()).clamp_min(0) *
                            (static_cast<double>(count) / std::max<double>(1.0, static_cast<double>(count - 1)));
  return {mean.to(torch::kFloat), var.sqrt().clamp_min(1e-4).to(torch::kFloat)};
}

// Per sequence, the frame where its first two people come closest: the smallest distance between
// any joint of one and any joint of the other.
std::vector<int64_t> closest_approach_frames(const std::vector<data::MotionSequence>& sequences) {
  torch::NoGradGuard no_grad;
  std::vector<int64_t> out;
  out.reserve(sequences.size());
  for (const auto& seq : sequences) {
    const torch::Tensor p = motion::forward_kinematics(seq.motion.narrow(1, 0, 2)).positions;  // [T, 2, 55, 3]
    const torch::Tensor d = torch::cdist(p.select(1, 0), p.select(1, 1));                      // [T, 55, 55]
    out.push_back(d.flatten(1).amin(1).argmin().item<int64_t>());
  }
  return out;
}

std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted = true; }

// The two trained modules; parameters() lists the text encoder's first, then the denoiser's (the
// order of the EMA copies in a checkpoint).
struct Model {
  std::unique_ptr<TextEncoder> text;
  std::unique_ptr<Denoiser> denoiser;
  std::vector<torch::Tensor> parameters() {
    std::vector<torch::Tensor> p = text->module().parameters();
    const auto d = denoiser->module().parameters();
    p.insert(p.end(), d.begin(), d.end());
    return p;
  }
};

struct Normalisation {
  torch::Tensor mean, std;
  double fps;
};

void save_checkpoint(const fs::path& file, Model& m, const std::vector<torch::Tensor>& ema, torch::optim::AdamW& optimizer,
                     int64_t step, at::Generator& generator, const nlohmann::json& config, const Normalisation& norm) {
  torch::serialize::OutputArchive archive, text, denoiser, opt, averages;
  m.text->module().save(text);
  m.denoiser->module().save(denoiser);
  optimizer.save(opt);
  for (size_t i = 0; i < ema.size(); ++i) averages.write(std::to_string(i), ema[i]);
  archive.write("text_encoder", text);
  archive.write("denoiser", denoiser);
  archive.write("optimizer", opt);
  archive.write("ema", averages);
  archive.write("step", torch::tensor(step, torch::kLong));
  archive.write("generator", generator.get_state());
  archive.write("default_generator", at::detail::getDefaultCPUGenerator().get_state());
  archive.write("config", c10::IValue(config.dump()));
  archive.write("mean", norm.mean);
  archive.write("std", norm.std);
  archive.write("fps", torch::tensor(norm.fps, torch::kDouble));
  const fs::path tmp = file.string() + ".tmp." + std::to_string(::getpid());
  archive.save_to(tmp.string());
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError("cannot write checkpoint: " + ec.message(), file.string());
  }
}

int64_t load_checkpoint(const fs::path& file, Model& m, std::vector<torch::Tensor>& ema, torch::optim::AdamW& optimizer,
                        at::Generator& generator) {
  torch::serialize::InputArchive archive, text, denoiser, opt, averages;
  try {
    archive.load_from(file.string());
    archive.read("text_encoder", text);
    archive.read("denoiser", denoiser);
    archive.read("optimizer", opt);
    archive.read("ema", averages);
    m.text->module().load(text);
    m.denoiser->module().load(denoiser);
    optimizer.load(opt);
    for (size_t i = 0; i < ema.size(); ++i) averages.read(std::to_string(i), ema[i]);
    torch::Tensor step, state, default_state;
    archive.read("step", step);
    archive.read("generator", state);
    archive.read("default_generator", default_state);
    generator.set_state(state);
    at::Generator global = at::detail::getDefaultCPUGenerator();  // a handle: shares the global state
    global.set_state(default_state);
    return step.item<int64_t>();
  } catch (const c10::Error& e) {
    throw IoError(std::string("cannot resume from checkpoint (does it belong to this experiment?): ") + e.what_without_backtrace(),
                  file.string());
  }
}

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

// The text pretraining stage: contrastive steps on the training descriptions, each logged to
// train_log.jsonl ({"text_step", "contrastive"}), and the separation of the actions' descriptions
// before and after ({"text_separation_before", "text_separation_after"}). Its own generator, so
// the diffusion batches are the same with or without it.
nlohmann::json pretrain_text(TextEncoder& encoder, const std::vector<data::MotionSequence>& train,
                             const text::ContrastivePretrainingOptions& options, const RunContext& context, const fs::path& log_file) {
  const text::DescribedItems items = described_items(train);
  const text::TextSeparation before = text::measure_separation(encoder, items);
  std::ofstream log(log_file, std::ios::app);
  at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train/text_pretraining"));
  const double loss = text::pretrain_text_encoder(encoder, items, options, gen, [&](int64_t step, double value) {
    log << nlohmann::json{{"text_step", step}, {"contrastive", value}}.dump() << "\n";
    log.flush();
  });
  const text::TextSeparation after = text::measure_separation(encoder, items);
  log << nlohmann::json{{"text_separation_before", separation_json(before)}, {"text_separation_after", separation_json(after)}}.dump() << "\n";
  log_info("train: text pretraining (", options.steps, " steps, positives \"", options.positives, "\"): descriptions nearest their own action's mean ",
           static_cast<int>(std::lround(100 * before.nearest_own_mean)), "% -> ", static_cast<int>(std::lround(100 * after.nearest_own_mean)), "%",
           options.freeze ? "; the encoder is frozen from here" : "");
  return {{"steps", options.steps}, {"final_loss", loss}, {"positives", options.positives}, {"frozen", options.freeze},
          {"separation_before", separation_json(before)}, {"separation_after", separation_json(after)}};
}

// The pooled vector of every description of `train` (eval mode, no gradients): the condition of a
// frozen encoder, computed once.
std::unordered_map<std::string, torch::Tensor> pooled_vectors_of(TextEncoder& encoder, const std::vector<data::MotionSequence>& train) {
  std::vector<std::string> texts;
  for (const auto& seq : train)
    for (const auto& t : seq.texts) texts.push_back(t);
  std::sort(texts.begin(), texts.end());
  texts.erase(std::unique(texts.begin(), texts.end()), texts.end());
  const torch::Tensor pooled = text::pooled_vectors(encoder, texts);
  std::unordered_map<std::string, torch::Tensor> out;
  for (size_t k = 0; k < texts.size(); ++k) out.emplace(texts[k], pooled[static_cast<int64_t>(k)]);
  return out;
}

class TrainJob : public Job {
 public:
  TrainJob(data::InterXOptions data, nlohmann::json text, nlohmann::json denoiser, diffusion::LossOptions losses, TrainSettings s)
      : data_(std::move(data)), text_config_(std::move(text)), denoiser_config_(std::move(denoiser)), losses_(losses), s_(s) {}

  nlohmann::json run(const RunContext& context) override {
    // The whole job on s_.threads (the shards on one each, below): not on the machine's count.
    ScopedTorchThreads job_threads(static_cast<int>(s_.threads));
    const std::string kernels = blas_kernels();
    log_info("train: ", s_.threads, " torch thread(s), BLAS kernels: ", kernels.empty() ? "not OpenBLAS" : "OpenBLAS " + kernels);
    const data::InterXDataset ds = data::load_interx(data_);
    const auto& train = ds.splits.at("train").sequences;
    if (train.empty()) {
      DataError e("the train split has no sequences");
      e.set_file(data_.root);
      throw e;
    }
    // Epochs: the step count follows from the split's size.
    const int64_t steps_per_epoch = s_.epochs > 0 ? static_cast<int64_t>(train.size()) / s_.batch_size : 0;
    if (s_.epochs > 0) {
      if (steps_per_epoch == 0) {
        throw ConfigError("an epoch needs at least batch_size (" + std::to_string(s_.batch_size) + ") training sequences; the train split of " +
                              data_.root + " has " + std::to_string(train.size()),
                          "/training/epochs");
      }
      s_.steps = s_.epochs * steps_per_epoch;
      log_info("train: ", s_.epochs, " epochs of ", steps_per_epoch, " steps (", train.size(), " training sequences, batch ", s_.batch_size, ", ",
               static_cast<int64_t>(train.size()) % s_.batch_size, " left out of each shuffle) = ", s_.steps, " steps");
    }
    torch::Tensor mean = ds.mean.to(torch::kFloat).clone(), std = ds.std.to(torch::kFloat);
    if (s_.canonical_crops) std::tie(mean, std) = ground_frame_statistics(train, s_.window_frames > 0 ? s_.window_frames : s_.crop_frames,
                                                                           s_.window_frames > 0);
    std = std.clamp_min(1e-2);
    if (!s_.normalise_rotations) {
      const int64_t rotations = motion::kFeatures - motion::kTranslationSize;
      mean.narrow(0, motion::kTranslationSize, rotations).zero_();
      std.narrow(0, motion::kTranslationSize, rotations).fill_(1.0f);
    }
    losses_.fps = static_cast<double>(data_.target_fps);

    torch::manual_seed(derive_seed(context.seed, "train/init"));
    Model m;
    m.text = context.registry->create_as<TextEncoder>(text_config_, "/model/text_encoder");
    m.denoiser = context.registry->create_as<Denoiser>(denoiser_config_, "/model/denoiser");
    if (m.text->pooled_dims() != m.denoiser->condition_dims()) {
      ConfigError e("the text encoder's pooled_dims (" + std::to_string(m.text->pooled_dims()) + ") must equal the denoiser's condition_dims (" +
                    std::to_string(m.denoiser->condition_dims()) + ")");
      e.set_pointer("/model/denoiser/condition_dims");
      throw e;
    }
    std::vector<torch::Tensor> params = m.parameters();
    torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(s_.learning_rate).weight_decay(s_.weight_decay));
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train/batches"));
    const diffusion::CosineSchedule schedule;

    const fs::path checkpoint = context.output_dir / "checkpoint.pt", log_file = context.output_dir / "train_log.jsonl";
    if (!context.resume) std::ofstream(log_file, std::ios::trunc);
    const text::ContrastivePretrainingOptions& pretraining = s_.text_pretraining;
    const bool text_frozen = pretraining.steps > 0 && pretraining.freeze;
    nlohmann::json text_report = nlohmann::json::object();
    if (pretraining.steps > 0 && !context.resume) text_report = pretrain_text(*m.text, train, pretraining, context, log_file);
    // The averages start from the weights the diffusion training starts from (the pretrained
    // encoder's, when there is one); a resumed run reads them from the checkpoint.
    std::vector<torch::Tensor> ema;
    for (const auto& p : params) ema.push_back(p.detach().clone());
    int64_t step = 0;
    if (context.resume) {
      std::error_code ec;
      if (!fs::exists(checkpoint, ec)) throw IoError("--resume: no checkpoint in the run folder", checkpoint.string());
      step = load_checkpoint(checkpoint, m, ema, optimizer, gen);
      log_info("train: resuming ", context.name, " at step ", step);
    }
    // A frozen encoder gets no gradients, so AdamW skips its weights (and their decay) and the
    // EMA keeps them; each training text's pooled vector is computed once.
    std::unordered_map<std::string, torch::Tensor> frozen_condition;
    if (text_frozen) {
      for (auto& p : m.text->module().parameters()) p.set_requires_grad(false);
      frozen_condition = pooled_vectors_of(*m.text, train);
    }
    const nlohmann::json config = read_json_file(context.output_dir / "config.resolved.json");
    // Every logged loss term gets a curve, the total first; a term with weight 0 is logged but
    // is not part of the total, so it is not drawn as if it were.
    std::set<std::string> not_curves = {"lr", "grad_norm", "epoch"};
    if (losses_.joint_affinity == 0) not_curves.insert("joint_affinity");
    LossCurves curves("total", not_curves);
    curves.read(log_file, step);
    std::ofstream log(log_file, std::ios::app);
    g_interrupted = false;
    const auto previous = std::signal(SIGINT, on_interrupt);
    ProgressOptions po;
    po.unit = "step";
    ProgressBar bar("train " + context.name, s_.steps, po);
    bar.advance(step);
    if (text_frozen) m.text->module().eval();
    else m.text->module().train();
    m.denoiser->module().train();
    double last_total = 0;
    bool interrupted = false;
    const bool autoregressive = s_.window_frames > 0;
    std::unique_ptr<MemoryStrategy> memory;
    if (autoregressive) memory = context.registry->create_as<MemoryStrategy>(s_.memory, "/training/memory");
    const int64_t M = autoregressive ? memory->size() : 0;
    const std::vector<int64_t> closest = s_.closest_approach_crops > 0 ? closest_approach_frames(train) : std::vector<int64_t>();
    torch::Tensor order;  // epochs: this epoch's shuffle of the training sequences
    int64_t order_epoch = -1;
    while (step < s_.steps) {
      const auto B = s_.batch_size, T = autoregressive ? s_.window_frames : s_.crop_frames;
      // Batch: sequences, crops (or windows and their memory) and texts, all from the job's own
      // generator.
      torch::Tensor pick;
      if (steps_per_epoch > 0) {
        const int64_t epoch = step / steps_per_epoch;
        if (epoch != order_epoch) {
          at::Generator shuffle = at::detail::createCPUGenerator(derive_seed(context.seed, "train/epoch/" + std::to_string(epoch)));
          order = torch::randperm(static_cast<int64_t>(train.size()), shuffle, torch::kLong);
          order_epoch = epoch;
        }
        pick = order.narrow(0, (step % steps_per_epoch) * B, B);
      } else {
        pick = torch::randint(0, static_cast<int64_t>(train.size()), {B}, gen, torch::kLong);
      }
      torch::Tensor x0 = torch::zeros({B, T, 2, 315}), valid = torch::zeros({B, T}, torch::kBool);
      torch::Tensor memory_frames, memory_offsets, memory_valid, seam_frame, seam_valid;
      if (M > 0) {
        memory_frames = torch::zeros({B, M, 2, 315});
        memory_offsets = torch::zeros({B, M}, torch::kLong);
        memory_valid = torch::zeros({B, M}, torch::kBool);
      }
      if (autoregressive) {
        seam_frame = torch::zeros({B, 2, 315});  // the ground-truth frame before each window
        seam_valid = torch::zeros({B}, torch::kBool);
      }
      std::vector<std::string> texts;
      for (int64_t b = 0; b < B; ++b) {
        const data::MotionSequence& seq = train[static_cast<size_t>(pick[b].item<int64_t>())];
        if (!autoregressive) {
          int64_t start = 0;
          torch::Tensor crop;
          if (s_.closest_approach_crops > 0 && torch::rand({1}, gen).item<double>() < s_.closest_approach_crops) {
            const int64_t L = seq.motion.size(0);
            start = data::crop_start_holding(closest[static_cast<size_t>(pick[b].item<int64_t>())], L, T, s_.closest_approach_margin, gen);
            crop = seq.motion.narrow(0, start, std::min(T, L));
          } else {
            crop = data::random_crop(seq, T, gen, &start);
          }
          if (s_.canonical_crops) crop = in_ground_frame_of(crop, 0);
          const int64_t n = crop.size(0);
          x0[b].narrow(0, 0, n).copy_((crop.narrow(1, 0, 2) - mean) / std);
          valid[b].narrow(0, 0, n).fill_(true);
        } else {
          // A window at a uniformly random start (0 included: the first window has no memory).
          const int64_t L = seq.motion.size(0);
          const int64_t start = torch::randint(0, std::max<int64_t>(1, L - T + 1), {1}, gen, torch::kLong).item<int64_t>();
          const torch::Tensor full = (window_world(seq, start, s_.canonical_crops) - mean) / std;  // [L, 2, D]
          const int64_t n = std::min(T, L - start);
          x0[b].narrow(0, 0, n).copy_(full.narrow(0, start, n));
          valid[b].narrow(0, 0, n).fill_(true);
          const bool dropped = torch::rand({1}, gen).item<double>() < s_.memory_dropout;
          if (M > 0 && !dropped) {
            const MemorySelection sel = memory->select(full.narrow(0, 0, start).unsqueeze(0), torch::full({1}, start, torch::kLong));
            memory_frames[b].copy_(sel.frames[0]);
            memory_offsets[b].copy_(sel.offsets[0]);
            memory_valid[b].copy_(sel.valid[0]);
          } else if (M > 0) {
            memory_offsets[b].copy_(torch::tensor(memory->offsets(), torch::kLong));  // all invalid: no memory
          }
          if (start >= 1 && M > 0 && !dropped) {
            seam_frame[b].copy_(full[start - 1]);
            seam_valid[b] = true;
          }
        }
        texts.push_back(seq.texts[static_cast<size_t>(torch::randint(0, static_cast<int64_t>(seq.texts.size()), {1}, gen, torch::kLong).item<int64_t>())]);
      }
      const torch::Tensor t = torch::randint(0, schedule.steps(), {B}, gen, torch::kLong);
      const torch::Tensor noise = torch::randn({B, T, 2, 315}, gen);
      const torch::Tensor x_t = schedule.add_noise(x0, t, noise);
      const torch::Tensor keep = torch::rand({B}, gen) >= s_.condition_dropout;
      // Forward and backward, on `shards` slices of the batch at once (each on one torch
      // thread; gradients accumulate into the shared parameters). Each slice's loss is weighted
      // by its share of the batch, so the gradient is that of the batch mean.
      optimizer.zero_grad();
      const int64_t shards = std::min<int64_t>(s_.parallel_shards, B);
      std::vector<diffusion::LossTerms> shard_loss(static_cast<size_t>(shards));
      std::vector<std::exception_ptr> shard_error(static_cast<size_t>(shards));
      auto run_shard = [&](int64_t k) {
        const int64_t b0 = k * B / shards, n = (k + 1) * B / shards - b0;
        DenoiserInput in;
        in.x_t = x_t.narrow(0, b0, n);
        in.timesteps = t.narrow(0, b0, n);
        in.keep_condition = keep.narrow(0, b0, n);
        in.frame_valid = valid.narrow(0, b0, n);
        if (M > 0) {
          in.memory = memory_frames.narrow(0, b0, n);
          in.memory_offsets = memory_offsets.narrow(0, b0, n);
          in.memory_valid = memory_valid.narrow(0, b0, n);
        }
        if (text_frozen) {
          std::vector<torch::Tensor> rows;
          for (int64_t i = b0; i < b0 + n; ++i) rows.push_back(frozen_condition.at(texts[static_cast<size_t>(i)]));
          in.condition = torch::stack(rows);
        } else {
          in.condition = m.text->encode(std::vector<std::string>(texts.begin() + b0, texts.begin() + b0 + n)).pooled;
        }
        torch::Tensor predicted;
        {
          // Per thread, like the shard itself: each worker opens its own autocast scope. The text
          // encoder stays in fp32 (libtorch 1.13's transformer masks padding with a masked_fill
          // that has no bf16 kernel; it is a small part of the step).
          ScopedBf16Autocast bf16(s_.precision == "bf16");
          predicted = m.denoiser->forward(in).to(torch::kFloat);
        }
        diffusion::LossTerms l = diffusion::diffusion_losses(predicted, x0.narrow(0, b0, n), mean, std, in.frame_valid, losses_, in.timesteps);
        if (autoregressive) {
          diffusion::add_seam_velocity_loss(l, predicted, x0.narrow(0, b0, n), seam_frame.narrow(0, b0, n), seam_valid.narrow(0, b0, n),
                                            in.frame_valid.select(1, 0), mean, std, losses_, in.timesteps);
        }
        const double share = static_cast<double>(n) / static_cast<double>(B);
        (l.total * share).backward();
        l.total = l.total.detach() * share;
        for (auto& [name, value] : l.terms) value = value.detach() * share;
        shard_loss[static_cast<size_t>(k)] = std::move(l);
      };
      if (shards == 1) {
        run_shard(0);
      } else {
        std::vector<std::thread> workers;
        for (int64_t k = 0; k < shards; ++k) {
          workers.emplace_back([&, k] {
            try {
              ScopedTorchThreads one(1);
              run_shard(k);
            } catch (...) {
              shard_error[static_cast<size_t>(k)] = std::current_exception();
            }
          });
        }
        for (auto& w : workers) w.join();
        for (const auto& e : shard_error)
          if (e) std::rethrow_exception(e);
      }
      diffusion::LossTerms loss = shard_loss.front();
      for (size_t k = 1; k < shard_loss.size(); ++k) {
        loss.total = loss.total + shard_loss[k].total;
        for (auto& [name, value] : loss.terms) value = value + shard_loss[k].terms.at(name);
      }
      last_total = loss.total.item<double>();
      if (!std::isfinite(last_total)) {
        std::signal(SIGINT, previous);
        DataError e(std::string("training diverged: the loss is ") + (std::isnan(last_total) ? "NaN" : "infinite") + " at step " + std::to_string(step + 1) +
                    "; the last good checkpoint is untouched (lower training.learning_rate or raise warmup_steps)");
        e.set_file(checkpoint.string());
        throw e;
      }
      const double grad_norm = s_.grad_clip > 0 ? torch::nn::utils::clip_grad_norm_(params, s_.grad_clip) : 0.0;
      const double lr = s_.learning_rate_at(step);
      for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
      optimizer.step();
      {
        torch::NoGradGuard no_grad;
        // Frozen weights are skipped: averaging a constant would still move it by rounding.
        for (size_t i = 0; i < params.size(); ++i)
          if (params[i].requires_grad()) ema[i].mul_(s_.ema_decay).add_(params[i].detach(), 1 - s_.ema_decay);
      }
      ++step;
      bar.set_field("loss", last_total);
      bar.advance();
      if (step % s_.log_every == 0 || step == s_.steps) {
        nlohmann::json line = {{"step", step}, {"total", last_total}, {"lr", lr}, {"grad_norm", grad_norm}};
        if (steps_per_epoch > 0) line["epoch"] = (step - 1) / steps_per_epoch + 1;  // the epoch this step belongs to, from 1
        for (const auto& [name, value] : loss.terms) line[name] = value.item<double>();
        log << line.dump() << "\n";
        log.flush();
        curves.add(line);
      }
      interrupted = g_interrupted.load();
      if (step % s_.checkpoint_every == 0 || step == s_.steps || interrupted) {
        save_checkpoint(checkpoint, m, ema, optimizer, step, gen, config, {mean, std, losses_.fps});
        curves.plot(context.output_dir / "loss_curve.png", "training loss, " + context.name);
      }
      if (interrupted) {
        log_warn("train: interrupted at step ", step, "; checkpoint saved, continue with --resume");
        break;
      }
    }
    bar.finish();
    // Once more at the end, so a run resumed after it finished redraws the curves too (in the
    // current style, from the whole log).
    curves.plot(context.output_dir / "loss_curve.png", "training loss, " + context.name);
    std::signal(SIGINT, previous);
    nlohmann::json result = {{"steps", step}, {"final_loss", last_total}, {"interrupted", interrupted}, {"checkpoint", checkpoint.string()}};
    if (s_.epochs > 0) result["epochs"] = s_.epochs;
    // What the model depends on besides the configuration (threads.h).
    result["threads"] = s_.threads;
    result["blas_kernels"] = kernels;
    if (!text_report.empty()) result["text_pretraining"] = text_report;
    return result;
  }

 private:
  data::InterXOptions data_;
  nlohmann::json text_config_, denoiser_config_;
  diffusion::LossOptions losses_;
  TrainSettings s_;
};

}  // namespace

LossCurves::LossCurves(std::string headline, std::set<std::string> excluded) : excluded_(std::move(excluded)) {
  series_.push_back({std::move(headline), {}});
}

void LossCurves::add(const nlohmann::json& line) {
  if (!line.is_object() || !line.contains("step") || !line["step"].is_number()) return;
  const double step = line["step"].get<double>();
  for (const auto& [key, value] : line.items()) {
    if (key == "step" || excluded_.count(key) > 0 || !value.is_number()) continue;
    auto it = std::find_if(series_.begin(), series_.end(), [&](const render::PlotSeries& s) { return s.name == key; });
    if (it == series_.end()) it = series_.insert(series_.end(), render::PlotSeries{key, {}});
    it->points.emplace_back(step, value.get<double>());
  }
}

void LossCurves::read(const fs::path& log_file, int64_t last_step) {
  std::ifstream in(log_file);
  std::string text;
  while (std::getline(in, text)) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_object() && j.contains("step") && j["step"].is_number() && j["step"].get<int64_t>() <= last_step) add(j);
  }
}

void LossCurves::plot(const fs::path& png, const std::string& title) const {
  render::LinePlotOptions o;
  o.title = title;
  render::write_log_line_plot(series_, o, png);
}

TrainedModel load_trained_model(const fs::path& file, const PluginRegistry& registry, bool ema) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw IoError("checkpoint not found", file.string());
  TrainedModel out;
  torch::serialize::InputArchive archive, text, denoiser, averages;
  c10::IValue config;
  try {
    archive.load_from(file.string());
    archive.read("config", config);
  } catch (const c10::Error& e) {
    throw IoError(std::string("not a checkpoint of interact2ar train: ") + e.what_without_backtrace(), file.string());
  }
  out.config = nlohmann::json::parse(config.toStringRef(), nullptr, false);
  if (!out.config.is_object() || !out.config.contains("model")) throw IoError("checkpoint has no model configuration", file.string());
  const nlohmann::json& model = out.config.at("model");
  // Trained before canonical crops existed (no key): in the stored frame.
  const nlohmann::json training = out.config.value("training", nlohmann::json::object());
  out.canonical_crops = training.is_object() && training.value("canonical_crops", false);
  out.text = registry.create_as<TextEncoder>(model.at("text_encoder"), "/model/text_encoder");
  out.denoiser = registry.create_as<Denoiser>(model.at("denoiser"), "/model/denoiser");
  try {
    archive.read("text_encoder", text);
    archive.read("denoiser", denoiser);
    out.text->module().load(text);
    out.denoiser->module().load(denoiser);
    torch::Tensor step, fps;
    archive.read("step", step);
    archive.read("mean", out.mean);
    archive.read("std", out.std);
    archive.read("fps", fps);
    out.step = step.item<int64_t>();
    out.fps = fps.item<double>();
    if (ema) {
      archive.read("ema", averages);
      std::vector<torch::Tensor> params = out.text->module().parameters();
      const auto d = out.denoiser->module().parameters();
      params.insert(params.end(), d.begin(), d.end());
      torch::NoGradGuard no_grad;
      for (size_t i = 0; i < params.size(); ++i) {
        torch::Tensor average;
        averages.read(std::to_string(i), average);
        params[i].copy_(average);
      }
    }
  } catch (const c10::Error& e) {
    throw IoError(std::string("checkpoint does not match its own configuration: ") + e.what_without_backtrace(), file.string());
  }
  out.text->module().eval();
  out.denoiser->module().eval();
  return out;
}

data::InterXOptions read_data_section(OptionReader& experiment, const std::string& doc, const std::string& default_root) {
  nlohmann::json data_json = experiment.raw("data", nlohmann::json::object(), doc);
  if (!default_root.empty() && data_json.is_object() && !data_json.contains("root")) data_json["root"] = default_root;
  OptionReader d(data_json, "/data", "data");
  data::InterXOptions data = data::InterXOptions::read(d);
  d.finish();
  experiment.set_resolved("data", d.resolved());
  return data;
}

PaddedCrops padded_crops(const std::vector<const data::MotionSequence*>& sequences, int64_t frames, at::Generator* generator) {
  const auto N = static_cast<int64_t>(sequences.size());
  PaddedCrops out{torch::zeros({N, frames, 2, motion::kFeatures}), torch::zeros({N, frames}, torch::kBool)};
  for (int64_t i = 0; i < N; ++i) {
    const data::MotionSequence& s = *sequences[static_cast<size_t>(i)];
    const torch::Tensor crop = generator ? data::random_crop(s, frames, *generator) : s.motion.narrow(0, 0, std::min(frames, s.motion.size(0)));
    out.motion[i].narrow(0, 0, crop.size(0)).copy_(crop.narrow(1, 0, 2));
    out.valid[i].narrow(0, 0, crop.size(0)).fill_(true);
  }
  return out;
}

TrainSpec read_train_spec(OptionReader& experiment, const PluginRegistry& registry, const std::string& default_data_root) {
  TrainSpec spec;
  spec.data = read_data_section(experiment, "the dataset (data/interx.h options)", default_data_root);
  OptionReader model(experiment.raw("model", nlohmann::json::object(), "text encoder and denoiser plugins"), "/model", "model");
  spec.text_encoder = model.raw("text_encoder", {{"type", "text_encoder.glove_transformer"}}, "text encoder plugin and its options");
  spec.denoiser = model.raw("denoiser", {{"type", "denoiser.multihead"}}, "denoiser plugin and its options");
  model.set_resolved("text_encoder", registry.resolve(spec.text_encoder, "/model/text_encoder", PluginKind::kTextEncoder));
  model.set_resolved("denoiser", registry.resolve(spec.denoiser, "/model/denoiser", PluginKind::kDenoiser));
  model.finish();
  experiment.set_resolved("model", model.resolved());
  OptionReader l(experiment.raw("losses", nlohmann::json::object(), "loss weights and thresholds"), "/losses", "losses");
  spec.losses = diffusion::LossOptions::read(l);
  l.finish();
  experiment.set_resolved("losses", l.resolved());
  OptionReader t(experiment.raw("training", nlohmann::json::object(), "optimisation settings"), "/training", "training");
  spec.settings = TrainSettings::read(t);
  spec.settings.memory = registry.resolve(spec.settings.memory, "/training/memory", PluginKind::kMemory);
  t.set_resolved("memory", spec.settings.memory);
  t.finish();
  experiment.set_resolved("training", t.resolved());
  return spec;
}

std::unique_ptr<Job> make_train_job(const TrainSpec& spec) {
  return std::make_unique<TrainJob>(spec.data, spec.text_encoder, spec.denoiser, spec.losses, spec.settings);
}

JobSpec train_job_spec() {
  JobSpec spec;
  spec.name = "train";
  spec.description = "train a text encoder and a denoiser as a diffusion model on an Inter-X-layout dataset";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    return make_train_job(read_train_spec(experiment, registry));
  };
  return spec;
}

}  // namespace interact2ar
