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
// Outputs in the run folder: evaluator.pt (temporary file, then renamed: the evaluator's state,
// the optimizer, the step, the random-generator state, the crop length, the frame rate and the
// resolved configuration), train_log.jsonl, loss_curve.png, and in the summary the R-Precision
// (top 1 and 3, batches of 32) and MM Dist of the test split's ground truth: an evaluator that
// cannot tell the ground truth's texts apart measures nothing. `--resume` continues.
#include <torch/torch.h>

#include <atomic>
#include <csignal>
#include <fstream>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/evaluation/metrics.h"
#include "interact2ar/evaluator.h"
#include "interact2ar/files.h"
#include "interact2ar/job.h"
#include "interact2ar/logging.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/progress.h"
#include "interact2ar/seed.h"
#include "interact2ar/threads.h"
#include "train_job.h"

namespace interact2ar {

namespace fs = std::filesystem;

Evaluator::~Evaluator() = default;

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void on_evaluator_interrupt(int) { g_interrupted = true; }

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
  int64_t threads = 0;  // torch threads of the whole job (train_job.h: read_threads)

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

void save_evaluator(const fs::path& file, Evaluator& e, torch::optim::AdamW& optimizer, int64_t step, at::Generator& gen,
                    const nlohmann::json& config, double fps, int64_t frames) {
  torch::serialize::OutputArchive archive, net, opt;
  e.module().save(net);
  optimizer.save(opt);
  archive.write("evaluator", net);
  archive.write("optimizer", opt);
  archive.write("step", torch::tensor(step, torch::kLong));
  archive.write("generator", gen.get_state());
  archive.write("config", c10::IValue(config.dump()));
  archive.write("fps", torch::tensor(fps, torch::kDouble));
  archive.write("frames", torch::tensor(frames, torch::kLong));
  const fs::path tmp = file.string() + ".tmp." + std::to_string(::getpid());
  archive.save_to(tmp.string());
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError("cannot write evaluator checkpoint: " + ec.message(), file.string());
  }
}

class TrainEvaluatorJob : public Job {
 public:
  TrainEvaluatorJob(data::InterXOptions data, nlohmann::json evaluator, EvaluatorTraining s)
      : data_(std::move(data)), evaluator_(std::move(evaluator)), s_(s) {}

  nlohmann::json run(const RunContext& context) override {
    // On s_.threads, not the machine's count: the evaluator then depends on the seed alone.
    ScopedTorchThreads job_threads(static_cast<int>(s_.threads));
    data::InterXOptions data = data_;
    const data::InterXDataset ds = data::load_interx(data);
    const auto& train = ds.splits.at("train").sequences;
    if (train.size() < 2) {
      DataError e("the train split needs at least 2 sequences to train an evaluator");
      e.set_file(data.root);
      throw e;
    }
    torch::manual_seed(derive_seed(context.seed, "train_evaluator/init"));
    std::unique_ptr<Evaluator> ev = context.registry->create_as<Evaluator>(evaluator_, "/evaluator");
    std::vector<torch::Tensor> params = ev->module().parameters();
    torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(s_.learning_rate).weight_decay(s_.weight_decay));
    at::Generator gen = at::detail::createCPUGenerator(derive_seed(context.seed, "train_evaluator/batches"));
    const fs::path checkpoint = context.output_dir / "evaluator.pt", log_file = context.output_dir / "train_log.jsonl";
    const nlohmann::json config = read_json_file(context.output_dir / "config.resolved.json");
    const double fps = static_cast<double>(data.target_fps);
    int64_t step = 0;
    if (context.resume) {
      std::error_code ec;
      if (!fs::exists(checkpoint, ec)) throw IoError("--resume: no evaluator checkpoint in the run folder", checkpoint.string());
      try {
        torch::serialize::InputArchive archive, net, opt;
        archive.load_from(checkpoint.string());
        archive.read("evaluator", net);
        archive.read("optimizer", opt);
        ev->module().load(net);
        optimizer.load(opt);
        torch::Tensor t, state;
        archive.read("step", t);
        archive.read("generator", state);
        step = t.item<int64_t>();
        gen.set_state(state);
      } catch (const c10::Error& e) {
        throw IoError(std::string("cannot resume from the evaluator checkpoint: ") + e.what_without_backtrace(), checkpoint.string());
      }
      log_info("train_evaluator: resuming ", context.name, " at step ", step);
    } else {
      std::ofstream(log_file, std::ios::trunc);
      std::vector<const data::MotionSequence*> fit;
      for (size_t i = 0; i < train.size() && static_cast<int64_t>(fit.size()) < s_.normalisation_sequences; ++i) fit.push_back(&train[i]);
      const PaddedCrops fitted = padded_crops(fit, s_.crop_frames, nullptr);
      ev->fit_normalisation(fitted.motion, fitted.valid);
    }
    LossCurves curves("loss", {"batch_accuracy"});  // the accuracy is no loss: it rises
    curves.read(log_file, step);
    std::ofstream log(log_file, std::ios::app);
    g_interrupted = false;
    const auto previous = std::signal(SIGINT, on_evaluator_interrupt);
    ProgressOptions po;
    po.unit = "step";
    ProgressBar bar("train evaluator " + context.name, s_.steps, po);
    bar.advance(step);
    ev->module().train();
    double last = 0, last_accuracy = 0;
    bool interrupted = false;
    while (step < s_.steps) {
      const int64_t B = s_.batch_size;
      const torch::Tensor pick = torch::randint(0, static_cast<int64_t>(train.size()), {B}, gen, torch::kLong);
      std::vector<const data::MotionSequence*> seqs;
      std::vector<std::string> texts;
      torch::Tensor action = torch::zeros({B}, torch::kLong);
      for (int64_t b = 0; b < B; ++b) {
        const data::MotionSequence& seq = train[static_cast<size_t>(pick[b].item<int64_t>())];
        seqs.push_back(&seq);
        action[b] = data::parse_action(seq.id);
      }
      const PaddedCrops crops = padded_crops(seqs, s_.crop_frames, &gen);
      for (const auto* seq : seqs) {
        texts.push_back(seq->texts[static_cast<size_t>(torch::randint(0, static_cast<int64_t>(seq->texts.size()), {1}, gen, torch::kLong).item<int64_t>())]);
      }
      const torch::Tensor m = ev->embed_motion(crops.motion, crops.valid), t = ev->embed_text(texts);
      torch::Tensor logits = m.matmul(t.t()) / s_.temperature;  // [motion, text]
      if (s_.negatives == "other_actions") {
        const torch::Tensor same = action.unsqueeze(1) == action.unsqueeze(0);
        const torch::Tensor off_diagonal = torch::eye(B, torch::kBool).logical_not();
        logits = logits.masked_fill(same & off_diagonal, -1e4);
      }
      const torch::Tensor target = torch::arange(B, torch::kLong);
      const torch::Tensor loss = (torch::nn::functional::cross_entropy(logits, target) + torch::nn::functional::cross_entropy(logits.t(), target)) / 2;
      last = loss.item<double>();
      if (!std::isfinite(last)) {
        std::signal(SIGINT, previous);
        DataError e("evaluator training diverged at step " + std::to_string(step + 1) + "; the last good checkpoint is untouched (lower training.learning_rate)");
        e.set_file(checkpoint.string());
        throw e;
      }
      optimizer.zero_grad();
      loss.backward();
      torch::nn::utils::clip_grad_norm_(params, 1.0);
      optimizer.step();
      last_accuracy = (logits.argmax(1) == target).to(torch::kDouble).mean().item<double>();
      ++step;
      bar.set_field("loss", last);
      bar.advance();
      if (step % s_.log_every == 0 || step == s_.steps) {
        const nlohmann::json line = {{"step", step}, {"loss", last}, {"batch_accuracy", last_accuracy}};
        log << line.dump() << "\n";
        log.flush();
        curves.add(line);
      }
      interrupted = g_interrupted.load();
      if (step % s_.checkpoint_every == 0 || step == s_.steps || interrupted) {
        save_evaluator(checkpoint, *ev, optimizer, step, gen, config, fps, s_.crop_frames);
        curves.plot(context.output_dir / "loss_curve.png", "evaluator loss, " + context.name);
      }
      if (interrupted) {
        log_warn("train_evaluator: interrupted at step ", step, "; checkpoint saved, continue with --resume");
        break;
      }
    }
    bar.finish();
    // Once more at the end, so a run resumed after it finished redraws the curves too (in the
    // current style, from the whole log).
    curves.plot(context.output_dir / "loss_curve.png", "evaluator loss, " + context.name);
    std::signal(SIGINT, previous);
    nlohmann::json summary = {{"steps", step}, {"final_loss", last}, {"batch_accuracy", last_accuracy}, {"checkpoint", checkpoint.string()},
                              {"threads", s_.threads}, {"blas_kernels", blas_kernels()},
                              {"evaluator", ev->input_name()}};
    // The ground truth's R-Precision on the test split: what this evaluator can tell apart.
    const auto split = ds.splits.find("test");
    if (split != ds.splits.end() && static_cast<int64_t>(split->second.sequences.size()) >= 32) {
      torch::NoGradGuard no_grad;
      ev->module().eval();
      std::vector<const data::MotionSequence*> seqs;
      std::vector<std::string> texts;
      for (const auto& s : split->second.sequences) {
        seqs.push_back(&s);
        texts.push_back(s.texts.front());
      }
      const PaddedCrops crops = padded_crops(seqs, s_.crop_frames, nullptr);
      const torch::Tensor m = ev->embed_motion(crops.motion, crops.valid), t = ev->embed_text(texts);
      evaluation::MetricOptions mo;
      mo.seed = derive_seed(context.seed, "train_evaluator/test");
      const evaluation::DistributionMetrics metrics = evaluation::distribution_metrics({m}, {t}, torch::Tensor(), torch::Tensor(), mo);
      summary["test_r_precision_top1"] = metrics.r_precision[0].mean;
      summary["test_r_precision_top3"] = metrics.r_precision[2].mean;
      summary["test_mm_dist"] = metrics.mm_dist->mean;
      log_info("train_evaluator ", context.name, ": test ground truth R-Precision top-1 ", metrics.r_precision[0].mean, ", top-3 ",
               metrics.r_precision[2].mean);
    }
    return summary;
  }

 private:
  data::InterXOptions data_;
  nlohmann::json evaluator_;
  EvaluatorTraining s_;
};

}  // namespace

TrainedEvaluator load_trained_evaluator(const fs::path& file, const PluginRegistry& registry) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw IoError("evaluator checkpoint not found", file.string());
  TrainedEvaluator out;
  torch::serialize::InputArchive archive, net;
  c10::IValue config;
  try {
    archive.load_from(file.string());
    archive.read("config", config);
  } catch (const c10::Error& e) {
    throw IoError(std::string("not an evaluator checkpoint of interact2ar train-evaluator: ") + e.what_without_backtrace(), file.string());
  }
  out.config = nlohmann::json::parse(config.toStringRef(), nullptr, false);
  if (!out.config.is_object() || !out.config.contains("evaluator")) {
    throw IoError("not an evaluator checkpoint (its configuration has no \"evaluator\"; a model checkpoint?)", file.string());
  }
  out.evaluator = registry.create_as<Evaluator>(out.config.at("evaluator"), "/evaluator");
  try {
    archive.read("evaluator", net);
    out.evaluator->module().load(net);
    torch::Tensor step, fps, frames;
    archive.read("step", step);
    archive.read("fps", fps);
    archive.read("frames", frames);
    out.step = step.item<int64_t>();
    out.fps = fps.item<double>();
    out.frames = frames.item<int64_t>();
  } catch (const c10::Error& e) {
    throw IoError(std::string("evaluator checkpoint does not match its own configuration: ") + e.what_without_backtrace(), file.string());
  }
  out.evaluator->module().eval();
  return out;
}

JobSpec train_evaluator_job_spec() {
  JobSpec spec;
  spec.name = "train_evaluator";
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
