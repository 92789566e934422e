// The "train" job for a learned baseline (learned_baseline.h): the same data, crops,
// normalisation, frozen text encoder, optimiser settings, logging, curves, moving average,
// checkpoints and --resume as the diffusion training (train.cc), with the baseline's own losses
// over its stages in order (training.stages gives each its steps; one AdamW with a parameter group
// per stage, only the current stage's group stepping, the learning-rate schedule run once per
// stage).
//
// Outputs in the run folder: checkpoint.pt (the text encoder and the baseline's module under
// "baseline", read by load_trained_model), train_log.jsonl (every `log_every` steps: the stage,
// its loss terms, the total, the learning rate, the gradient norm) and loss_curve.png.
#include <torch/torch.h>

#include <fstream>
#include <optional>

#include "interact2ar/checkpoint.h"
#include "interact2ar/data/interx.h"
#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/files.h"
#include "interact2ar/learned_baseline.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/text/contrastive_pretraining.h"
#include "interact2ar/text_encoder.h"
#include "interact2ar/threads.h"
#include "interact2ar/training/diffusion_batch.h"
#include "interact2ar/training/distributed.h"
#include "interact2ar/training/interrupt_guard.h"
#include "interact2ar/training/loss_curves.h"
#include "interact2ar/training/moving_average.h"
#include "train_job.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

// Where each stage's steps lie in the run's step count.
struct StagePlan {
  std::vector<std::string> names;
  std::vector<int64_t> first, steps;  // first step (0-based) and length of each stage
  // The stage that step `step` (0-based) belongs to.
  size_t stage_of(int64_t step) const {
    size_t k = 0;
    while (k + 1 < names.size() && step >= first[k + 1]) ++k;
    return k;
  }
};

// What the frozen text encoder makes of one training description, computed once.
struct FrozenText {
  torch::Tensor pooled;  // [C]
  torch::Tensor tokens;  // [L, W], the real tokens only; undefined for a baseline on pooled vectors
};
using FrozenTexts = std::unordered_map<std::string, FrozenText>;

// One pass of the encoder over the descriptions (the chunks pooled_vectors_of encodes).
FrozenTexts frozen_texts_of(TextEncoder& encoder, const std::vector<data::MotionSequence>& train, bool with_tokens) {
  const std::vector<std::string> texts = descriptions_of(train);
  FrozenTexts out;
  text::encode_in_chunks(encoder, texts, [&](size_t first, const TextFeatures& f) {
    for (int64_t k = 0; k < f.pooled.size(0); ++k) {
      FrozenText& t = out[texts[first + static_cast<size_t>(k)]];
      t.pooled = f.pooled[k].to(torch::kFloat);
      if (with_tokens) t.tokens = f.tokens[k].narrow(0, 0, f.mask[k].sum().item<int64_t>()).to(torch::kFloat).clone();
    }
  });
  return out;
}

StagePlan plan_stages(const std::vector<std::string>& names, const std::map<std::string, int64_t>& given) {
  StagePlan plan;
  std::string expected;
  for (const auto& n : names) expected += (expected.empty() ? "" : ", ") + n;
  for (const auto& [name, steps] : given) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      throw ConfigError("the baseline has no stage \"" + name + "\" (its stages: " + expected + ")", "/training/stages/" + name);
    }
  }
  int64_t first = 0;
  for (const auto& name : names) {
    const auto it = given.find(name);
    if (it == given.end()) throw ConfigError("missing the steps of stage \"" + name + "\" (the baseline's stages: " + expected + ")", "/training/stages");
    plan.names.push_back(name);
    plan.first.push_back(first);
    plan.steps.push_back(it->second);
    first += it->second;
  }
  return plan;
}

class BaselineTrainJob : public Job {
 public:
  explicit BaselineTrainJob(TrainSpec spec) : spec_(std::move(spec)) {}

  nlohmann::json run(const RunContext& context) override {
    const TrainSettings& s = spec_.settings;
    ScopedTorchThreads job_threads(static_cast<int>(s.threads));
    if (context.group && context.group->world().size > 1) {
      throw ConfigError("a learned baseline trains in one process (its codebook and recurrent state are not summed over ranks); run it without launch",
                        "/model/baseline");
    }
    const text::ContrastivePretrainingOptions& pretraining = s.text_pretraining;
    const data::InterXDataset ds = data::load_interx(spec_.data);
    const auto& train = ds.splits.at("train").sequences;
    if (train.empty()) {
      DataError e("the train split has no sequences");
      e.set_file(spec_.data.root);
      throw e;
    }
    const Normalisation norm = training_normalisation(s, ds, train);
    torch::manual_seed(derive_seed(context.seed, "train/init"));
    std::unique_ptr<TextEncoder> text = context.registry->create_as<TextEncoder>(spec_.text_encoder, "/model/text_encoder");
    std::unique_ptr<LearnedBaseline> baseline = make_baseline(context);
    const int64_t persons = train.front().motion.size(1);
    baseline->attach(text.get(), norm.mean, norm.std, persons);
    if (!baseline->guided() && s.condition_dropout > 0) {
      throw ConfigError(baseline->config().value("type", std::string("this baseline")) +
                            " samples without classifier-free guidance, so its training keeps every text: set condition_dropout to 0",
                        "/training/condition_dropout");
    }
    const StagePlan plan = plan_stages(baseline->stages(), spec_.stage_steps);

    const fs::path checkpoint = context.output_dir / "checkpoint.pt", log_file = context.output_dir / "train_log.jsonl";
    nlohmann::json text_report = nlohmann::json::object();
    if (!context.resume) {
      std::ofstream(log_file, std::ios::trunc);
      text_report = pretrain_text(*text, train, pretraining, context, log_file);
    }
    std::vector<torch::Tensor> params = checkpoint_parameters(*text, baseline->module());
    training::MovingAverage ema(params, s.ema_decay);
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train/batches"));
    int64_t step = 0;
    torch::optim::AdamW optimizer = stage_optimizer(*baseline, plan);
    if (context.resume) {
      if (!fs::exists(checkpoint)) throw IoError("nothing to resume: no checkpoint", checkpoint.string());
      step = load_training_checkpoint(checkpoint, *text, baseline->module(), kBaselineKey, ema.averages(), optimizer, gen);
      trim_log_after_step(log_file, step);
      log_info("train: resuming ", context.name, " at step ", step, " (stage ", plan.names[plan.stage_of(step)], ")");
    }
    for (auto& p : text->module().parameters()) p.set_requires_grad(false);
    const FrozenTexts condition = frozen_texts_of(*text, train, baseline->token_dims() > 0);
    Loop loop{context, *text, *baseline, params, ema, gen, norm, plan, checkpoint, log_file, condition, persons};
    const LoopEnd end = train_loop(loop, train, step, optimizer);
    nlohmann::json result = {{"steps", end.step}, {"final_loss", end.last_total}, {"interrupted", end.interrupted}, {"checkpoint", checkpoint.string()},
                             {"threads", s.threads}, {"world_size", 1}, {"blas_kernels", blas_kernels()}, {"kernel_pins", kernel_pins()}};
    nlohmann::json stages = nlohmann::json::array();
    for (size_t k = 0; k < plan.names.size(); ++k) stages.push_back({{"stage", plan.names[k]}, {"steps", plan.steps[k]}});
    result["stages"] = stages;
    if (!text_report.empty()) result["text_pretraining"] = text_report;
    return result;
  }

 private:
  struct Loop {
    const RunContext& context;
    TextEncoder& text;
    LearnedBaseline& baseline;
    std::vector<torch::Tensor>& params;
    training::MovingAverage& ema;
    at::Generator& gen;
    const Normalisation& norm;
    const StagePlan& plan;
    fs::path checkpoint, log_file;
    const FrozenTexts& condition;
    int64_t persons;
  };
  struct LoopEnd {
    int64_t step = 0;
    double last_total = 0;
    bool interrupted = false;
  };

  std::unique_ptr<LearnedBaseline> make_baseline(const RunContext& context) const {
    std::unique_ptr<Baseline> made = context.registry->create_as<Baseline>(spec_.baseline, "/model/baseline");
    auto* learned = dynamic_cast<LearnedBaseline*>(made.get());
    if (learned == nullptr) {
      throw ConfigError(made->config().value("type", std::string("this baseline")) + " has nothing to train: list it as a \"baseline\" method of evaluate",
                        "/model/baseline");
    }
    made.release();
    return std::unique_ptr<LearnedBaseline>(learned);
  }

  // One parameter group per stage (the stages' parameters are disjoint): a group whose learning
  // rate is 0 does not move, so each stage trains its own parameters with moments of their own,
  // as a fresh AdamW per stage would, and one optimizer state is what a checkpoint holds.
  torch::optim::AdamW stage_optimizer(LearnedBaseline& baseline, const StagePlan& plan) const {
    const TrainSettings& s = spec_.settings;
    std::vector<torch::optim::OptimizerParamGroup> groups;
    for (size_t k = 0; k < plan.names.size(); ++k) groups.emplace_back(baseline.stage_parameters(k));
    return torch::optim::AdamW(groups, torch::optim::AdamWOptions(s.learning_rate).weight_decay(s.weight_decay));
  }

  // The learning rate of `step` within its stage: the schedule run over the stage's steps.
  double stage_learning_rate(const StagePlan& plan, size_t stage, int64_t step) const {
    TrainSettings per_stage = spec_.settings;
    per_stage.steps = plan.steps[stage];
    return per_stage.learning_rate_at(step - plan.first[stage]);
  }

  LoopEnd train_loop(Loop& loop, const std::vector<data::MotionSequence>& train, int64_t step, torch::optim::AdamW& optimizer) {
    const TrainSettings& s = spec_.settings;
    const RunContext& context = loop.context;
    const nlohmann::json config = read_json_file(context.output_dir / "config.resolved.json");
    training::LossCurves curves("total", {"lr", "grad_norm", "stage"});
    curves.read(loop.log_file, step);
    LineLog log(loop.log_file);
    const training::InterruptGuard interrupt;
    ProgressOptions po;
    po.unit = "step";
    ProgressBar bar("train " + context.name, s.steps, po);
    bar.advance(step);
    loop.text.module().eval();
    loop.baseline.module().train();
    // The diffusion batches' crops, texts and condition dropout (their noise goes unused).
    const diffusion::CosineSchedule schedule;
    const training::DiffusionBatchSampler sampler(train, training_batch_options(s), loop.norm.mean, loop.norm.std, schedule, nullptr);
    training::SequencePicker picker(static_cast<int64_t>(train.size()), s.batch_size, 0, context.seed, "train/epoch/");
    const std::string title = "training loss, " + context.name;
    LoopEnd end{step, 0, false};
    while (end.step < s.steps) {
      const size_t stage = loop.plan.stage_of(end.step);
      if (end.step == loop.plan.first[stage] && end.step > 0) log_info("train: stage ", loop.plan.names[stage], " from step ", end.step);
      const training::DiffusionBatch batch = sampler.draw(picker.pick(end.step, loop.gen), loop.gen);
      BaselineTrainingBatch b{batch.x0, batch.valid, conditions_of(loop, batch.texts), batch.keep_condition};
      optimizer.zero_grad();
      const BaselineLoss loss = loop.baseline.training_loss(stage, b, loop.gen);
      const auto total = loss.find("total");
      if (total == loss.end()) throw DataError(loop.baseline.config().value("type", std::string("the baseline")) + " returned no \"total\" loss");
      end.last_total = total->second.item<double>();
      throw_if_diverged(end.last_total, end.step + 1, loop.checkpoint);
      total->second.backward();
      std::vector<torch::optim::OptimizerParamGroup>& groups = optimizer.param_groups();
      const double grad_norm = s.grad_clip > 0 ? torch::nn::utils::clip_grad_norm_(groups[stage].params(), s.grad_clip) : 0.0;
      const double lr = stage_learning_rate(loop.plan, stage, end.step);
      for (size_t k = 0; k < groups.size(); ++k) static_cast<torch::optim::AdamWOptions&>(groups[k].options()).lr(k == stage ? lr : 0.0);
      optimizer.step();
      loop.ema.update();
      ++end.step;
      end.interrupted = interrupt.requested();
      bar.set_field("loss", end.last_total);
      bar.advance();
      const bool stage_ends = end.step == loop.plan.first[stage] + loop.plan.steps[stage];
      if (end.step % s.log_every == 0 || stage_ends) {
        nlohmann::json line = {{"step", end.step}, {"stage", loop.plan.names[stage]}, {"total", end.last_total}, {"lr", lr}, {"grad_norm", grad_norm}};
        for (const auto& [name, value] : loss)
          if (name != "total") line[name] = value.item<double>();
        log.write_line(line.dump());
        curves.add(line);
      }
      if (end.step % s.checkpoint_every == 0 || stage_ends || end.interrupted) {
        save(loop, optimizer, end.step, config);
        curves.plot(context.output_dir / "loss_curve.png", title);
      }
      if (end.interrupted) {
        log_warn("train: interrupted at step ", end.step, "; checkpoint saved, continue with --resume");
        break;
      }
    }
    bar.finish();
    curves.plot(context.output_dir / "loss_curve.png", title);
    return end;
  }

  // The batch's text conditions (the frozen encoder's, computed once): pooled [B, C], and where
  // the baseline takes them, tokens [B, L, W] zero-padded to the batch's longest with their mask.
  static BaselineCondition conditions_of(const Loop& loop, const std::vector<std::string>& texts) {
    std::vector<torch::Tensor> pooled, tokens;
    int64_t longest = 0;
    for (const auto& t : texts) {
      const FrozenText& f = loop.condition.at(t);
      pooled.push_back(f.pooled);
      if (f.tokens.defined()) {
        tokens.push_back(f.tokens);
        longest = std::max(longest, f.tokens.size(0));
      }
    }
    BaselineCondition c{torch::stack(pooled), torch::Tensor(), torch::Tensor()};
    if (tokens.empty()) return c;
    const int64_t B = static_cast<int64_t>(tokens.size());
    c.tokens = torch::zeros({B, longest, tokens.front().size(1)});
    c.mask = torch::zeros({B, longest}, torch::kBool);
    for (int64_t b = 0; b < B; ++b) {
      const int64_t L = tokens[static_cast<size_t>(b)].size(0);
      c.tokens[b].narrow(0, 0, L).copy_(tokens[static_cast<size_t>(b)]);
      c.mask[b].narrow(0, 0, L).fill_(true);
    }
    return c;
  }

  void save(Loop& loop, torch::optim::Optimizer& optimizer, int64_t step, const nlohmann::json& config) const {
    TrainingCheckpoint state;
    state.averages = &loop.ema.averages();
    state.optimizer = &optimizer;
    state.generator = &loop.gen;
    state.step = step;
    state.config = config;
    state.mean = loop.norm.mean;
    state.std = loop.norm.std;
    state.fps = static_cast<double>(spec_.data.target_fps);
    state.persons = loop.persons;
    save_training_checkpoint(loop.checkpoint, loop.text, loop.baseline.module(), kBaselineKey, state);
  }

  TrainSpec spec_;
};

}  // namespace

std::unique_ptr<Job> make_baseline_train_job(const TrainSpec& spec) { return std::make_unique<BaselineTrainJob>(spec); }

}  // namespace interact2ar
