// text_encoder.glove_transformer from its plugin library, on a tiny GloVe cache the test writes.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "framework/test_util.h"
#include "interact2ar/errors.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/text/glove.h"
#include "interact2ar/text_encoder.h"

namespace interact2ar {
namespace {

using testing::TempDir;

PluginRegistry& registry() {
  static PluginRegistry* r = [] {
    auto* reg = new PluginRegistry;
    reg->load_library(TEXT_GLOVE_TRANSFORMER_PLUGIN);
    return reg;
  }();
  return *r;
}

std::string tiny_cache(const TempDir& dir) {
  const std::vector<std::string> words = {"two", "people", "shake", "hands", "hug", "an", "the", "."};
  std::string j = R"({"dimensions":3,"words":[)";
  for (size_t i = 0; i < words.size(); ++i) j += (i ? ",\"" : "\"") + words[i] + "\"";
  j += R"(],"vectors":{)";
  for (size_t i = 0; i < words.size(); ++i) {
    j += (i ? ",\"" : "\"") + words[i] + "\":[" + std::to_string(0.1 * i) + "," + std::to_string(1.0 - 0.1 * i) + ",0.5,1," + std::to_string(i) + "]";
  }
  j += "}}";
  const auto json = dir.write("wink.json", j);
  const std::string cache = (dir.path() / "glove.bin").string();
  text::convert_wink_embeddings(json, cache);
  return cache;
}

std::unique_ptr<TextEncoder> make(const std::string& cache, int64_t layers = 1, const nlohmann::json& extra = nlohmann::json::object()) {
  nlohmann::json config = {{"type", "text_encoder.glove_transformer"}, {"cache", cache}, {"width", 16}, {"heads", 2}, {"ff", 32}, {"layers", layers}, {"pooled_dims", 8}};
  config.update(extra);
  auto e = registry().create_as<TextEncoder>(config, "/model/text");
  e->module().eval();
  return e;
}

TEST(GloveTransformer, TokensMaskAndPooledVector) {
  TempDir dir;
  auto e = make(tiny_cache(dir));
  const TextFeatures f = e->encode({"Two people shake hands.", "hug"});
  EXPECT_EQ(f.tokens.sizes(), at::IntArrayRef({2, 5, 16}));
  EXPECT_EQ(f.pooled.sizes(), at::IntArrayRef({2, 8}));
  EXPECT_EQ(f.mask.sum(1)[0].item<int64_t>(), 5);
  EXPECT_EQ(f.mask.sum(1)[1].item<int64_t>(), 1);
  EXPECT_EQ(f.tokens[1].narrow(0, 1, 4).abs().sum().item<float>(), 0.0f);  // padding is zero
  EXPECT_EQ(e->token_dims(), 16);
  EXPECT_EQ(e->pooled_dims(), 8);
}

TEST(GloveTransformer, PaddingInABatchDoesNotChangeAText) {
  TempDir dir;
  auto e = make(tiny_cache(dir), 2);
  torch::NoGradGuard no_grad;
  const at::Tensor alone = e->encode({"two people hug"}).pooled;
  const at::Tensor batched = e->encode({"two people hug", "the two people shake hands . the people hug ."}).pooled;
  EXPECT_TRUE(torch::allclose(alone[0], batched[0], 1e-5, 1e-6));
  EXPECT_FALSE(torch::allclose(batched[0], batched[1], 1e-3, 1e-3));
}

TEST(GloveTransformer, UnknownWordsShareOneLearnedVectorAndGradientsFlow) {
  TempDir dir;
  auto e = make(tiny_cache(dir), 0);  // no transformer layers: tokens are projected vectors + positions
  torch::NoGradGuard no_grad;
  const TextFeatures a = e->encode({"zebra"}), b = e->encode({"giraffe"});
  EXPECT_TRUE(torch::allclose(a.tokens, b.tokens));
  EXPECT_FALSE(torch::allclose(e->encode({"hug"}).tokens, a.tokens));
  {
    torch::AutoGradMode enable(true);
    e->module().train();
    e->encode({"two zebras hug"}).pooled.square().sum().backward();
    for (const auto& p : e->module().named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << p.key();
    }
  }
}

torch::Tensor parameter(TextEncoder& e, const std::string& name) {
  for (const auto& p : e.module().named_parameters()) {
    if (p.key() == name) return p.value();
  }
  ADD_FAILURE() << "no parameter " << name;
  return {};
}

TEST(GloveTransformer, AttentionPoolingWeighsTokensBySoftmaxOfTheirScores) {
  TempDir dir;
  auto e = make(tiny_cache(dir), 1, {{"pooling", "attention"}});
  torch::NoGradGuard no_grad;
  const torch::Tensor W = parameter(*e, "pool.weight"), b = parameter(*e, "pool.bias");
  const std::vector<std::string> texts = {"two people shake hands .", "hug"};
  // Zero-initialised scores: the masked mean.
  TextFeatures f = e->encode(texts);
  const torch::Tensor mean = f.tokens.sum(1) / f.mask.sum(1, true).to(torch::kFloat);
  EXPECT_TRUE(torch::allclose(f.pooled, torch::addmm(b, mean, W.t()), 1e-5, 1e-6));
  // Learned scores: softmax over the real tokens only; padding gets no weight.
  parameter(*e, "score.weight").copy_(torch::linspace(-1.0, 1.0, 16).unsqueeze(0));
  parameter(*e, "score.bias").fill_(0.3);
  f = e->encode(texts);
  const torch::Tensor scores = torch::matmul(f.tokens, torch::linspace(-1.0, 1.0, 16)) + 0.3;  // [B, L]
  const torch::Tensor w = torch::softmax(scores.masked_fill(f.mask.logical_not(), -1e9), 1);
  const torch::Tensor weighted = (f.tokens * w.unsqueeze(-1)).sum(1);
  EXPECT_TRUE(torch::allclose(f.pooled, torch::addmm(b, weighted, W.t()), 1e-5, 1e-6));
  EXPECT_FALSE(torch::allclose(weighted[0], mean[0], 1e-3, 1e-3));
  EXPECT_TRUE(torch::allclose(weighted[1], mean[1], 1e-5, 1e-6));  // one real token: its own features
  EXPECT_TRUE(torch::allclose(e->encode({"hug"}).pooled[0], f.pooled[1], 1e-5, 1e-6));
}

TEST(GloveTransformer, TheLexicalSkipAddsABagOfWordsVector) {
  TempDir dir;
  auto e = make(tiny_cache(dir), 2, {{"lexical_skip", true}, {"pooling", "attention"}});
  torch::NoGradGuard no_grad;
  // Without the transformer's path, the pooled vector is a function of the words, not their order.
  parameter(*e, "pool.weight").zero_();
  parameter(*e, "pool.bias").zero_();
  const at::Tensor p = e->encode({"two people hug", "hug two people", "two people shake hands"}).pooled;
  EXPECT_TRUE(torch::allclose(p[0], p[1], 1e-5, 1e-6));
  EXPECT_FALSE(torch::allclose(p[0], p[2], 1e-3, 1e-3));
  const text::GloveVectors glove = text::load_glove(tiny_cache(dir));
  const torch::Tensor words = torch::stack({glove.vectors()[glove.find("two")], glove.vectors()[glove.find("people")], glove.vectors()[glove.find("hug")]}).mean(0);
  EXPECT_TRUE(torch::allclose(p[0], torch::addmv(parameter(*e, "lexical.bias"), parameter(*e, "lexical.weight"), words), 1e-5, 1e-6));
  {
    torch::AutoGradMode enable(true);
    e->module().train();
    e->encode({"two zebras hug"}).pooled.square().sum().backward();
    EXPECT_GT(parameter(*e, "lexical.weight").grad().abs().sum().item<float>(), 0.0f);
  }
}

TEST(GloveTransformer, AMissingCacheIsAClearError) {
  TempDir dir;
  try {
    make((dir.path() / "none.bin").string());
    ADD_FAILURE();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("scripts/setup.sh"), std::string::npos) << e.what();
  }
  EXPECT_THROW(registry().create_as<TextEncoder>({{"type", "text_encoder.glove_transformer"}, {"width", 30}, {"heads", 4}}, ""), ConfigError);
  try {
    make(tiny_cache(dir), 1, {{"pooling", "max"}});
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/model/text/pooling"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace interact2ar
