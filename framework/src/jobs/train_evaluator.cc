// Job "train_evaluator": trains an evaluator plugin (evaluator.h) contrastively on the train split
// of an Inter-X-layout dataset, so that a motion and its own description embed close together.
//
// Each step draws a batch of training sequences, a random crop of `crop_frames` of each
// (shorter ones padded and masked) and one of its descriptions; the loss is the symmetric
// InfoNCE of the motion-text cosine similarities over `temperature`. Pairs of the same action
// class are not counted as negatives (`negatives`: "other_actions", the default): the synthetic
// descriptions of one action say nearly the same thing, and pushing them apart would teach the
// evaluator noise. Before the first step the evaluator fits its input normalisation on crops of
// up to `normalisation_sequences` training sequences.
//
// It is made of the same training parts as the train job (training/*.h: the interrupt guard, the
// loss curves) and writes evaluator.pt through evaluation/evaluator_checkpoint.h.
//
// Outputs in the run folder: evaluator.pt (written atomically), train_log.jsonl, loss_curve.png,
// and in the summary the R-Precision
// (top 1 and 3, batches of 32) and MM Dist of the test split's ground truth: an evaluator that
// cannot tell the ground truth's texts apart measures nothing. `--resume` continues. Under
// `interact2ar launch` each rank embeds its rows of every batch, the ranks exchange the
// embeddings for the whole batch's loss and sum their gradients (training/data_parallel.h);
// rank 0 alone writes.
#include <torch/torch.h>

#include <fstream>
#include <optional>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/evaluation/evaluator_checkpoint.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluator.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/threads.h"
#include "interact2ar/training/data_parallel.h"
#include "interact2ar/training/distributed.h"
#include "interact2ar/training/interrupt_guard.h"
#include "interact2ar/training/loss_curves.h"
#include "sections.h"

namespace interact2ar {

namespace fs = std::filesystem;

namespace {

// Random R-Precision batchings averaged for the test split's ground-truth figures in the summary.
constexpr int kTestBatchings = 20;

struct EvaluatorTraining {
  int64_t steps = 1000;
  int64_t batch_size = 32;
  int64_t crop_frames = 120;
  double learning_rate = 3e-4;
  double weight_decay = 0.0;
  double temperature = 0.1;
  std::string negatives = "other_actions";
  int64_t normalisation_sequences = 256;
  int64_t log_every = 10;
  int64_t checkpoint_every = 250;
  int64_t threads = 0;  // torch threads of the whole job (sections.h: read_threads)

  static EvaluatorTraining read(OptionReader& r) {
    EvaluatorTraining s;
    s.steps = r.get<int64_t>("steps", s.steps, "optimizer steps", Bounds::at_least(1));
    s.batch_size = r.get<int64_t>("batch_size", s.batch_size, "sequences per step (each other's negatives)", Bounds::at_least(2));
    s.crop_frames = r.get<int64_t>("crop_frames", s.crop_frames, "frames of each crop; evaluate motions of this length", Bounds::at_least(8));
    s.learning_rate = r.get<double>("learning_rate", s.learning_rate, "Adam learning rate", Bounds::greater_than(0));
    s.weight_decay = r.get<double>("weight_decay", s.weight_decay, "AdamW weight decay", Bounds::at_least(0));
    s.temperature = r.get<double>("temperature", s.temperature, "InfoNCE temperature of the cosine similarities", Bounds::greater_than(0));
    s.negatives = r.choice("negatives", s.negatives, {"other_actions", "all"},
                           "which other pairs of a batch are negatives: those of other action classes, or all");
    s.normalisation_sequences = r.get<int64_t>("normalisation_sequences", s.normalisation_sequences,
                                               "training sequences the input normalisation is fitted on", Bounds::at_least(1));
    s.log_every = r.get<int64_t>("log_every", s.log_every, "steps between log lines", Bounds::at_least(1));
    s.checkpoint_every = r.get<int64_t>("checkpoint_every", s.checkpoint_every, "steps between checkpoints", Bounds::at_least(1));
    s.threads = read_threads(r);
    return s;
  }
};

// One contrastive batch: crops of B training sequences, a description each, their actions.
struct ContrastiveBatch {
  data::PaddedCrops crops;
  std::vector<std::string> texts;
  torch::Tensor action;  // [B] int64
};

ContrastiveBatch draw_batch(const std::vector<data::MotionSequence>& train, int64_t batch_size, int64_t frames, at::Generator& gen) {
  const torch::Tensor pick = torch::randint(0, static_cast<int64_t>(train.size()), {batch_size}, gen, torch::kLong);
  std::vector<const data::MotionSequence*> seqs;
  ContrastiveBatch batch;
  batch.action = torch::zeros({batch_size}, torch::kLong);
  for (int64_t b = 0; b < batch_size; ++b) {
    const data::MotionSequence& seq = train[static_cast<size_t>(pick[b].item<int64_t>())];
    seqs.push_back(&seq);
    batch.action[b] = data::parse_action(seq.id);
  }
  batch.crops = data::in_first_ground_frame(data::padded_crops(seqs, frames, &gen));
  for (const auto* seq : seqs) {
    batch.texts.push_back(seq->texts[static_cast<size_t>(torch::randint(0, static_cast<int64_t>(seq->texts.size()), {1}, gen, torch::kLong).item<int64_t>())]);
  }
  return batch;
}

class TrainEvaluatorJob : public Job {
 public:
  TrainEvaluatorJob(data::InterXOptions data, nlohmann::json evaluator, EvaluatorTraining s)
      : data_(std::move(data)), evaluator_(std::move(evaluator)), s_(s) {}

  nlohmann::json run(const RunContext& context) override {
    // On s_.threads, not the machine's count: the evaluator then depends on the seed alone.
    ScopedTorchThreads job_threads(static_cast<int>(s_.threads));
    (void)training::rows_of_rank(context.group, s_.batch_size);  // a batch too small for the ranks fails before any work
    const data::InterXDataset ds = data::load_interx(data_);
    const auto& train = ds.splits.at("train").sequences;
    if (train.size() < 2) {
      DataError e("the train split needs at least 2 sequences to train an evaluator");
      e.set_file(data_.root);
      throw e;
    }
    torch::manual_seed(derive_seed(context.seed, "train_evaluator/init"));
    std::unique_ptr<Evaluator> ev = context.registry->create_as<Evaluator>(evaluator_, "/evaluator");
    std::vector<torch::Tensor> params = ev->module().parameters();
    training::start_from_rank0(context.group, params);
    torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(s_.learning_rate).weight_decay(s_.weight_decay));
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train_evaluator/batches"));
    const fs::path checkpoint = context.output_dir / "evaluator.pt", log_file = context.output_dir / "train_log.jsonl";
    int64_t step = 0;
    if (context.resume) {
      const training::ResumeCheckpoint resume(context.group, checkpoint);
      step = load_evaluator_training_state(resume.path(), *ev, optimizer, gen);
      if (context.writes_outputs) trim_log_after_step(log_file, step);  // lines a killed run logged after its last checkpoint
      log_info("train_evaluator: resuming ", context.name, " at step ", step);
    } else {
      if (context.writes_outputs) std::ofstream(log_file, std::ios::trunc);
      std::vector<const data::MotionSequence*> fit;
      for (size_t i = 0; i < train.size() && static_cast<int64_t>(fit.size()) < s_.normalisation_sequences; ++i) fit.push_back(&train[i]);
      const data::PaddedCrops fitted = data::in_first_ground_frame(data::padded_crops(fit, s_.crop_frames, nullptr));
      ev->fit_normalisation(fitted.motion, fitted.valid);
    }
    EvaluatorTrainingState state;
    state.optimizer = &optimizer;
    state.generator = &gen;
    if (context.writes_outputs) state.config = read_json_file(context.output_dir / "config.resolved.json");
    state.fps = static_cast<double>(data_.target_fps);
    state.frames = s_.crop_frames;
    const LoopEnd end = train_loop(context, train, *ev, params, state, step, checkpoint, log_file);
    nlohmann::json summary = {{"steps", end.step}, {"final_loss", end.loss}, {"batch_accuracy", end.accuracy}, {"checkpoint", checkpoint.string()},
                              {"threads", s_.threads}, {"blas_kernels", blas_kernels()}, {"kernel_pins", kernel_pins()}, {"evaluator", ev->input_name()},
                              {"world_size", context.group ? context.group->world().size : 1}};
    if (context.writes_outputs) add_test_ground_truth(summary, ds, *ev, context.seed, context.name);
    return summary;
  }

 private:
  struct LoopEnd {
    int64_t step = 0;
    double loss = 0, accuracy = 0;
  };

  LoopEnd train_loop(const RunContext& context, const std::vector<data::MotionSequence>& train, Evaluator& ev, std::vector<torch::Tensor>& params,
                     EvaluatorTrainingState& state, int64_t step, const fs::path& checkpoint, const fs::path& log_file) {
    training::LossCurves curves("loss", {"batch_accuracy"});  // the accuracy is no loss: it rises
    std::optional<LineLog> log;
    if (context.writes_outputs) {
      curves.read(log_file, step);
      log.emplace(log_file);
    }
    const training::ShardRows rows = training::rows_of_rank(context.group, s_.batch_size);
    const training::InterruptGuard interrupt;
    ProgressOptions po;
    po.unit = "step";
    ProgressBar bar("train evaluator " + context.name, s_.steps, po);
    bar.advance(step);
    ev.module().train();
    const std::string title = "evaluator loss, " + context.name;
    LoopEnd end{step, 0, 0};
    while (end.step < s_.steps) {
      const ContrastiveBatch batch = draw_batch(train, s_.batch_size, s_.crop_frames, *state.generator);
      const torch::Tensor logits = contrastive_logits(ev, batch, context.group, rows);
      const torch::Tensor target = torch::arange(s_.batch_size, torch::kLong);
      const torch::Tensor loss = (torch::nn::functional::cross_entropy(logits, target) + torch::nn::functional::cross_entropy(logits.t(), target)) / 2;
      end.loss = loss.item<double>();
      if (!std::isfinite(end.loss)) {
        DataError e("evaluator training diverged at step " + std::to_string(end.step + 1) + "; the last good checkpoint is untouched (lower training.learning_rate)");
        e.set_file(checkpoint.string());
        throw e;
      }
      state.optimizer->zero_grad();
      loss.backward();
      std::vector<double> no_values;
      const bool interrupted = training::sum_over_ranks(context.group, params, no_values, interrupt.requested());
      torch::nn::utils::clip_grad_norm_(params, 1.0);
      state.optimizer->step();
      end.accuracy = (logits.argmax(1) == target).to(torch::kDouble).mean().item<double>();
      ++end.step;
      bar.set_field("loss", end.loss);
      bar.advance();
      if (end.step % s_.log_every == 0 || end.step == s_.steps) {
        const nlohmann::json line = {{"step", end.step}, {"loss", end.loss}, {"batch_accuracy", end.accuracy}};
        if (log) log->write_line(line.dump());
        curves.add(line);
      }
      if (end.step % s_.checkpoint_every == 0 || end.step == s_.steps || interrupted) {
        training::check_identical(context.group, params, "evaluator parameters at step " + std::to_string(end.step));
        state.step = end.step;
        if (context.writes_outputs) {
          save_evaluator_checkpoint(checkpoint, ev, state);
          curves.plot(context.output_dir / "loss_curve.png", title);
        }
      }
      if (interrupted) {
        log_warn("train_evaluator: interrupted at step ", end.step, "; checkpoint saved, continue with --resume");
        break;
      }
    }
    bar.finish();
    // Once more at the end, so a run resumed after it finished redraws the curves too.
    if (context.writes_outputs) curves.plot(context.output_dir / "loss_curve.png", title);
    return end;
  }

  // [motion, text] cosine similarities over the temperature; with "other_actions", pairs of the
  // same action (other than a motion's own text) are no negatives. With a group this rank embeds
  // its `rows` and the other ranks' embeddings come from them.
  torch::Tensor contrastive_logits(Evaluator& ev, const ContrastiveBatch& batch, training::ProcessGroup* group, training::ShardRows rows) const {
    const int64_t B = batch.action.size(0);
    const std::vector<std::string> own_texts(batch.texts.begin() + rows.begin, batch.texts.begin() + rows.begin + rows.count);
    const torch::Tensor own_m = ev.embed_motion(batch.crops.motion.narrow(0, rows.begin, rows.count), batch.crops.valid.narrow(0, rows.begin, rows.count));
    const torch::Tensor m = training::all_rows(group, own_m, rows, B), t = training::all_rows(group, ev.embed_text(own_texts), rows, B);
    torch::Tensor logits = m.matmul(t.t()) / s_.temperature;
    if (s_.negatives == "other_actions") {
      const torch::Tensor same = batch.action.unsqueeze(1) == batch.action.unsqueeze(0);
      const torch::Tensor off_diagonal = torch::eye(batch.action.size(0), torch::kBool).logical_not();
      logits = logits.masked_fill(same & off_diagonal, -1e4);
    }
    return logits;
  }

  // The ground truth's R-Precision on the test split: what this evaluator can tell apart.
  void add_test_ground_truth(nlohmann::json& summary, const data::InterXDataset& ds, Evaluator& ev, uint64_t seed, const std::string& name) const {
    const auto split = ds.splits.find("test");
    if (split == ds.splits.end() || static_cast<int64_t>(split->second.sequences.size()) < 32) return;
    torch::NoGradGuard no_grad;
    ev.module().eval();
    std::vector<const data::MotionSequence*> seqs;
    std::vector<std::string> texts;
    for (const auto& s : split->second.sequences) {
      seqs.push_back(&s);
      texts.push_back(s.texts.front());
    }
    const data::PaddedCrops crops = data::in_first_ground_frame(data::padded_crops(seqs, s_.crop_frames, nullptr));
    evaluation::ReplicationFeatures f;
    f.generated = ev.embed_motion(crops.motion, crops.valid);
    f.texts = ev.embed_text(texts);
    f.captions = evaluation::caption_ids(texts);
    // The batching's draws are the only randomness here: their mean over a few draws.
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(seed, "train_evaluator/test"));
    evaluation::Replications draws;
    for (int r = 0; r < kTestBatchings; ++r) draws.add(evaluation::replication_metrics(f, evaluation::MetricOptions{}, gen));
    const std::map<std::string, evaluation::Interval> metrics = draws.intervals();
    summary["test_r_precision_top1"] = metrics.at("r_precision_top1").mean;
    summary["test_r_precision_top3"] = metrics.at("r_precision_top3").mean;
    summary["test_mm_dist"] = metrics.at("mm_dist").mean;
    log_info("train_evaluator ", name, ": test ground truth R-Precision top-1 ", metrics.at("r_precision_top1").mean, ", top-3 ",
             metrics.at("r_precision_top3").mean);
  }

  data::InterXOptions data_;
  nlohmann::json evaluator_;
  EvaluatorTraining s_;
};

}  // namespace

JobSpec train_evaluator_job_spec() {
  JobSpec spec;
  spec.name = "train_evaluator";
  spec.distributed = true;
  spec.description = "train an evaluator plugin contrastively (text vs motion) on an Inter-X-layout dataset";
  spec.create = [](OptionReader& experiment, const PluginRegistry& registry) -> std::unique_ptr<Job> {
    const data::InterXOptions data = read_data_section(experiment, "the dataset (data/interx.h options)");
    nlohmann::json evaluator = experiment.raw("evaluator", {{"type", "evaluator.positions_full"}}, "evaluator plugin and its options");
    evaluator = registry.resolve(evaluator, "/evaluator", PluginKind::kEvaluator);
    experiment.set_resolved("evaluator", evaluator);
    OptionReader t(experiment.raw("training", nlohmann::json::object(), "optimisation settings"), "/training", "training");
    const EvaluatorTraining s = EvaluatorTraining::read(t);
    t.finish();
    experiment.set_resolved("training", t.resolved());
    return std::make_unique<TrainEvaluatorJob>(data, evaluator, s);
  };
  return spec;
}

}  // namespace interact2ar
