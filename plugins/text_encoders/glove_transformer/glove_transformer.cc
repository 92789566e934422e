#include "glove_transformer.h"

#include <torch/torch.h>

#include "../../denoisers/cooperative/cooperative.h"
#include "interact2ar/errors.h"
#include "interact2ar/text/glove.h"
#include "interact2ar/text/tokenizer.h"

namespace interact2ar::plugins {

GloveTransformerEncoder::Options GloveTransformerEncoder::Options::read(OptionReader& r) {
  Options o;
  o.cache = r.get<std::string>("cache", o.cache, "GloVe cache file (\"\": ~/.cache/interact2ar/glove/glove-100d.bin or $INTERACT2AR_GLOVE_CACHE)");
  o.width = r.get<int64_t>("width", o.width, "token feature width (a multiple of heads)", Bounds::in_range(8, 4096));
  o.layers = r.get<int64_t>("layers", o.layers, "transformer layers", Bounds::in_range(0, 24));
  o.heads = r.get<int64_t>("heads", o.heads, "attention heads", Bounds::in_range(1, 64));
  o.ff = r.get<int64_t>("ff", o.ff, "feed-forward width", Bounds::in_range(8, 16384));
  o.dropout = r.get<double>("dropout", o.dropout, "dropout", Bounds::in_range(0.0, 0.9));
  o.max_tokens = r.get<int64_t>("max_tokens", o.max_tokens, "tokens kept per text (the rest is cut)", Bounds::in_range(1, 512));
  o.pooled_dims = r.get<int64_t>("pooled_dims", o.pooled_dims, "width of the pooled sentence vector (the denoiser's condition_dims)", Bounds::in_range(1, 8192));
  o.pooling = r.get<std::string>("pooling", o.pooling, "how the pooled vector weighs the tokens: \"mean\" or \"attention\" (learned scores)");
  if (o.pooling != "mean" && o.pooling != "attention") r.fail("pooling", "pooling \"" + o.pooling + "\" is not \"mean\" or \"attention\"");
  o.lexical_skip = r.get<bool>("lexical_skip", o.lexical_skip, "add a linear map of the mean GloVe vector to the pooled vector");
  if (o.width % o.heads != 0) r.fail("width", "width " + std::to_string(o.width) + " is not a multiple of heads " + std::to_string(o.heads));
  return o;
}

struct GloveTransformerEncoder::Network : torch::nn::Module {
  explicit Network(const Options& o) : glove(text::load_glove(o.cache.empty() ? text::default_glove_cache() : std::filesystem::path(o.cache))) {
    // The word vectors are frozen and not part of the state: checkpoints stay small and the
    // vectors come from the cache. Unknown words share one learned vector.
    vectors = glove.vectors();
    unknown = register_parameter("unknown", torch::zeros({glove.dims()}));
    project = register_module("project", torch::nn::Linear(glove.dims(), o.width));
    if (o.layers > 0) {
      transformer = register_module("transformer", torch::nn::TransformerEncoder(
          torch::nn::TransformerEncoderOptions(torch::nn::TransformerEncoderLayerOptions(o.width, o.heads).dim_feedforward(o.ff).dropout(o.dropout), o.layers)));
    }
    pool = register_module("pool", torch::nn::Linear(o.width, o.pooled_dims));
    if (o.pooling == "attention") {
      // Zero scores: the first step pools with the plain mean; the scores are learned from there.
      score = register_module("score", torch::nn::Linear(o.width, 1));
      torch::nn::init::zeros_(score->weight);
      torch::nn::init::zeros_(score->bias);
    }
    if (o.lexical_skip) lexical = register_module("lexical", torch::nn::Linear(glove.dims(), o.pooled_dims));
  }
  text::GloveVectors glove;
  torch::Tensor vectors;
  torch::Tensor unknown;
  torch::nn::Linear project{nullptr}, pool{nullptr}, score{nullptr}, lexical{nullptr};
  torch::nn::TransformerEncoder transformer{nullptr};
};

GloveTransformerEncoder::GloveTransformerEncoder(const Options& o) : options_(o), network_(std::make_unique<Network>(o)) {}
GloveTransformerEncoder::~GloveTransformerEncoder() = default;

TextFeatures GloveTransformerEncoder::encode(const std::vector<std::string>& texts) {
  if (texts.empty()) throw DataError("text encoder: no texts");
  Network& n = *network_;
  // An empty text still has one (unknown) token so that every row attends to something.
  const text::TokenBatch tokens = text::encode_batch(texts, n.glove, options_.max_tokens);
  const int64_t L = tokens.ids.size(1);
  const torch::Tensor mask = torch::arange(L, torch::kLong).unsqueeze(0) < tokens.lengths.unsqueeze(1);
  const torch::Tensor emb = text::lookup_word_vectors(n.vectors, n.unknown, tokens.ids, text::unknown_id(n.glove));
  torch::Tensor h = n.project(emb) + cooperative::sinusoid(torch::arange(L, torch::kFloat), options_.width);
  if (n.transformer) {
    // torch's encoder takes [L, B, width] and a padding mask that is true where to ignore.
    h = n.transformer->forward(h.transpose(0, 1), {}, mask.logical_not()).transpose(0, 1);
  }
  const torch::Tensor m = mask.unsqueeze(-1).to(h.scalar_type());
  TextFeatures f;
  f.tokens = h * m;
  f.mask = mask;
  const torch::Tensor lengths = m.sum(1);  // [B, 1]
  if (n.score) {
    const torch::Tensor weights = torch::softmax(n.score(h).masked_fill(m == 0, -1e9), 1);  // [B, L, 1]
    f.pooled = n.pool((f.tokens * weights).sum(1));  // padding rows of f.tokens are zero
  } else {
    // The masked mean, summed then divided, so that earlier runs stay bit-for-bit reproducible.
    f.pooled = n.pool(f.tokens.sum(1) / lengths);
  }
  if (n.lexical) f.pooled = f.pooled + n.lexical((emb * m).sum(1) / lengths);
  return f;
}

torch::nn::Module& GloveTransformerEncoder::module() { return *network_; }

}  // namespace interact2ar::plugins
