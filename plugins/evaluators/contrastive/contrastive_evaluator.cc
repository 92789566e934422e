#include "contrastive_evaluator.h"

#include <torch/torch.h>

#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/text/glove.h"
#include "interact2ar/text/tokenizer.h"

namespace interact2ar::plugins {

namespace {

int64_t joints_of(EvaluatorInput input) {
  switch (input) {
    case EvaluatorInput::kPositionsFull: return 55;
    case EvaluatorInput::kPositionsBody: return 22;
    case EvaluatorInput::kPositionsHands: return 30;
    case EvaluatorInput::kRotations: return 0;
  }
  return 0;
}

int64_t features_per_person(EvaluatorInput input) {
  return input == EvaluatorInput::kRotations ? motion::kFeatures : 3 * joints_of(input);
}

// The valid lengths [B] of a prefix mask (all T when undefined); DataError for a mask that is
// not a prefix or a row without frames.
torch::Tensor prefix_lengths(const torch::Tensor& valid, int64_t B, int64_t T) {
  if (!valid.defined()) return torch::full({B}, T, torch::kLong);
  if (valid.dim() != 2 || valid.size(0) != B || valid.size(1) != T || valid.scalar_type() != torch::kBool) {
    throw DataError("evaluator: frame_valid must be [B, T] bool matching the motion");
  }
  const torch::Tensor lengths = valid.sum(1).to(torch::kLong);
  const torch::Tensor prefix = torch::arange(T, torch::kLong).unsqueeze(0) < lengths.unsqueeze(1);
  if (!prefix.equal(valid)) throw DataError("evaluator: frame_valid must mark a prefix of each row (padding at the end)");
  if (lengths.min().item<int64_t>() < 1) throw DataError("evaluator: a motion has no valid frames");
  return lengths;
}

}  // namespace

ContrastiveEvaluator::Options ContrastiveEvaluator::Options::read(OptionReader& r, EvaluatorInput input) {
  Options o;
  o.input = input;
  o.cache = r.get<std::string>("cache", o.cache, "GloVe cache file (\"\": ~/.cache/interact2ar/glove/glove-100d.bin or $INTERACT2AR_GLOVE_CACHE)");
  o.people = r.get<int64_t>("people", o.people, "people per motion (their features are concatenated)", Bounds::in_range(1, 16));
  o.movement_channels = r.get<int64_t>("movement_channels", o.movement_channels, "channels of the convolutional movement encoder", Bounds::in_range(4, 4096));
  o.motion_hidden = r.get<int64_t>("motion_hidden", o.motion_hidden, "motion GRU width per direction", Bounds::in_range(4, 4096));
  o.text_hidden = r.get<int64_t>("text_hidden", o.text_hidden, "text GRU width per direction", Bounds::in_range(4, 4096));
  o.embedding = r.get<int64_t>("embedding", o.embedding, "width of the shared embedding space", Bounds::in_range(2, 8192));
  o.dropout = r.get<double>("dropout", o.dropout, "dropout in the movement encoder", Bounds::in_range(0.0, 0.9));
  o.max_tokens = r.get<int64_t>("max_tokens", o.max_tokens, "tokens kept per text", Bounds::in_range(1, 512));
  o.velocities = r.get<bool>("velocities", o.velocities, "also feed the frame-to-frame differences of the features (makes jitter visible)");
  return o;
}

struct ContrastiveEvaluator::Network : torch::nn::Module {
  Network(const Options& o, int64_t F)
      : glove(text::load_glove(o.cache.empty() ? text::default_glove_cache() : std::filesystem::path(o.cache))) {
    // Normalisation buffers: saved with the module, fitted once before training.
    mean = register_buffer("feature_mean", torch::zeros({F}));
    std = register_buffer("feature_std", torch::ones({F}));
    conv1 = register_module("conv1", torch::nn::Conv1d(torch::nn::Conv1dOptions(F, o.movement_channels, 4).stride(2).padding(1)));
    conv2 = register_module("conv2", torch::nn::Conv1d(torch::nn::Conv1dOptions(o.movement_channels, o.movement_channels, 4).stride(2).padding(1)));
    drop = register_module("dropout", torch::nn::Dropout(o.dropout));
    motion_gru = register_module("motion_gru", torch::nn::GRU(torch::nn::GRUOptions(o.movement_channels, o.motion_hidden).batch_first(true).bidirectional(true)));
    motion_out = register_module("motion_out", torch::nn::Linear(2 * o.motion_hidden, o.embedding));
    // Word vectors are frozen and not part of the state (they come from the cache).
    vectors = glove.vectors();
    unknown = register_parameter("unknown_word", torch::zeros({glove.dims()}));
    word_in = register_module("word_in", torch::nn::Linear(glove.dims(), o.text_hidden));
    text_gru = register_module("text_gru", torch::nn::GRU(torch::nn::GRUOptions(o.text_hidden, o.text_hidden).batch_first(true).bidirectional(true)));
    text_out = register_module("text_out", torch::nn::Linear(2 * o.text_hidden, o.embedding));
  }
  text::GloveVectors glove;
  torch::Tensor mean, std, vectors, unknown;
  torch::nn::Conv1d conv1{nullptr}, conv2{nullptr};
  torch::nn::Dropout drop{nullptr};
  torch::nn::GRU motion_gru{nullptr}, text_gru{nullptr};
  torch::nn::Linear motion_out{nullptr}, word_in{nullptr}, text_out{nullptr};

  // Both directions' final states of a GRU over the first `lengths` steps of x [B, L, C].
  static torch::Tensor final_states(torch::nn::GRU& gru, const torch::Tensor& x, const torch::Tensor& lengths) {
    const auto packed = torch::nn::utils::rnn::pack_padded_sequence(x, lengths, /*batch_first=*/true, /*enforce_sorted=*/false);
    const torch::Tensor h = std::get<1>(gru->forward_with_packed_input(packed));  // [2, B, H]
    return torch::cat({h[0], h[1]}, -1);
  }
};

ContrastiveEvaluator::ContrastiveEvaluator(const Options& o)
    : options_(o), network_(std::make_unique<Network>(o, o.people * features_per_person(o.input) * (o.velocities ? 2 : 1))) {}
ContrastiveEvaluator::~ContrastiveEvaluator() = default;

torch::nn::Module& ContrastiveEvaluator::module() { return *network_; }

std::string ContrastiveEvaluator::input_name() const {
  switch (options_.input) {
    case EvaluatorInput::kPositionsFull: return "positions_full";
    case EvaluatorInput::kPositionsBody: return "positions_body";
    case EvaluatorInput::kPositionsHands: return "positions_hands";
    case EvaluatorInput::kRotations: return "rotations";
  }
  return "";
}

at::Tensor ContrastiveEvaluator::input_features(const at::Tensor& motion) const {
  if (!motion.defined() || motion.dim() != 4 || motion.size(2) != options_.people || motion.size(3) != motion::kFeatures) {
    throw DataError("evaluator " + input_name() + ": expected motions [B, T, " + std::to_string(options_.people) + ", 315]");
  }
  const int64_t B = motion.size(0), T = motion.size(1);
  const torch::Tensor x = motion.to(torch::kFloat);
  torch::Tensor f;
  if (options_.input == EvaluatorInput::kRotations) {
    f = x.reshape({B, T, -1});
  } else {
    const torch::Tensor p = motion::forward_kinematics(x).positions;  // [B, T, P, 55, 3]
    const int64_t first = options_.input == EvaluatorInput::kPositionsHands ? 25 : 0;
    f = p.narrow(3, first, joints_of(options_.input)).reshape({B, T, -1});
  }
  if (!options_.velocities) return f;
  torch::Tensor d = torch::zeros_like(f);
  if (T > 1) d.narrow(1, 1, T - 1).copy_(f.narrow(1, 1, T - 1) - f.narrow(1, 0, T - 1));
  return torch::cat({f, d}, -1);
}

void ContrastiveEvaluator::fit_normalisation(const at::Tensor& motion, const at::Tensor& frame_valid) {
  torch::NoGradGuard no_grad;
  const torch::Tensor f = input_features(motion);  // [B, T, F]
  const torch::Tensor lengths = prefix_lengths(frame_valid, f.size(0), f.size(1));
  const torch::Tensor keep = (torch::arange(f.size(1), torch::kLong).unsqueeze(0) < lengths.unsqueeze(1)).flatten();
  const torch::Tensor rows = f.reshape({-1, f.size(2)}).index({keep}).to(torch::kDouble);
  if (rows.size(0) < 2) throw DataError("evaluator: fitting the normalisation needs at least 2 valid frames");
  network_->mean.copy_(rows.mean(0));
  network_->std.copy_(rows.std(0).clamp_min(1e-3));  // constant channels (e.g. a floor height) are not blown up
}

at::Tensor ContrastiveEvaluator::embed_motion(const at::Tensor& motion, const at::Tensor& frame_valid) {
  Network& n = *network_;
  const torch::Tensor f = (input_features(motion) - n.mean) / n.std;  // [B, T, F]
  const int64_t B = f.size(0), T = f.size(1);
  if (T < 4) throw DataError("evaluator " + input_name() + ": motions need at least 4 frames, got " + std::to_string(T));
  const torch::Tensor lengths = prefix_lengths(frame_valid, B, T);
  // Padding frames, and the first convolution's outputs past the valid ones, are zeroed: then a
  // padded motion embeds exactly like the same motion cut to its valid frames (lengths that are
  // multiples of 4), whatever the padding holds.
  auto prefix_mask = [](const torch::Tensor& len, int64_t L, torch::ScalarType type) {
    return (torch::arange(L, torch::kLong).unsqueeze(0) < len.unsqueeze(1)).unsqueeze(1).to(type);  // [B, 1, L]
  };
  torch::Tensor h = f.transpose(1, 2) * prefix_mask(lengths, T, f.scalar_type());  // [B, F, T]
  h = n.drop(torch::leaky_relu(n.conv1(h), 0.2));
  h = h * prefix_mask(torch::div(lengths + 1, 2, "floor"), h.size(2), h.scalar_type());  // integer halves ("/" would divide exactly)
  h = n.drop(torch::leaky_relu(n.conv2(h), 0.2)).transpose(1, 2);  // [B, T/4, C]
  const torch::Tensor down = torch::div(lengths + 3, 4, "floor").clamp(1, h.size(1));
  const torch::Tensor e = n.motion_out(Network::final_states(n.motion_gru, h, down));
  return torch::nn::functional::normalize(e, torch::nn::functional::NormalizeFuncOptions().dim(1));
}

at::Tensor ContrastiveEvaluator::embed_text(const std::vector<std::string>& texts) {
  if (texts.empty()) throw DataError("evaluator: no texts");
  Network& n = *network_;
  const text::TokenBatch tokens = text::encode_batch(texts, n.glove, options_.max_tokens);
  const torch::Tensor emb = text::lookup_word_vectors(n.vectors, n.unknown, tokens.ids, text::unknown_id(n.glove));
  const torch::Tensor e = n.text_out(Network::final_states(n.text_gru, n.word_in(emb), tokens.lengths));
  return torch::nn::functional::normalize(e, torch::nn::functional::NormalizeFuncOptions().dim(1));
}

PluginSpec contrastive_evaluator_spec(std::string id, EvaluatorInput input, std::string description) {
  PluginSpec spec;
  spec.id = std::move(id);
  spec.kind = PluginKind::kEvaluator;
  spec.description = std::move(description);
  spec.read_options = [input](OptionReader& reader) { (void)ContrastiveEvaluator::Options::read(reader, input); };
  spec.create = [input](OptionReader& reader) -> std::unique_ptr<Component> {
    const ContrastiveEvaluator::Options options = ContrastiveEvaluator::Options::read(reader, input);
    reader.finish();
    return std::make_unique<ContrastiveEvaluator>(options);
  };
  return spec;
}

}  // namespace interact2ar::plugins
