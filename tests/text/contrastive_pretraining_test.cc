// text/contrastive_pretraining.h: the supervised contrastive loss against a direct evaluation of
// its formula, the separation measure on vectors laid out by hand, and the pretraining loop on a
// lookup-table encoder (one learned vector per text), so the test needs no word vectors.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <cmath>
#include <map>

#include "interact2ar/errors.h"
#include "interact2ar/options.h"
#include "interact2ar/text/contrastive_pretraining.h"

namespace interact2ar::text {
namespace {

// A text encoder whose pooled vector of a text is one row of a table, learned or fixed.
class LookupEncoder : public TextEncoder {
 public:
  LookupEncoder(const std::vector<std::string>& texts, torch::Tensor table) : net_(std::make_shared<torch::nn::Module>()) {
    for (size_t i = 0; i < texts.size(); ++i) index_[texts[i]] = static_cast<int64_t>(i);
    table_ = net_->register_parameter("table", std::move(table));
  }
  TextFeatures encode(const std::vector<std::string>& texts) override {
    std::vector<int64_t> ids;
    for (const auto& t : texts) ids.push_back(index_.at(t));
    TextFeatures f;
    f.pooled = table_.index_select(0, torch::tensor(ids, torch::kLong));
    f.tokens = f.pooled.unsqueeze(1);
    f.mask = torch::ones({static_cast<int64_t>(texts.size()), 1}, torch::kBool);
    return f;
  }
  torch::nn::Module& module() override { return *net_; }
  int64_t token_dims() const override { return table_.size(1); }
  int64_t pooled_dims() const override { return table_.size(1); }
  const torch::Tensor& table() const { return table_; }

 private:
  std::shared_ptr<torch::nn::Module> net_;
  std::map<std::string, int64_t> index_;
  torch::Tensor table_;
};

TEST(SupervisedContrastiveLoss, MatchesItsFormula) {
  torch::manual_seed(3);
  const torch::Tensor e = torch::randn({6, 4});
  const std::vector<int64_t> g = {0, 0, 1, 1, 1, 2};  // the last text has no positive
  const double T = 0.5;
  const torch::Tensor z = e / e.norm(2, 1, true);
  double total = 0;
  int anchors = 0;
  for (int i = 0; i < 6; ++i) {
    double denominator = 0;
    for (int a = 0; a < 6; ++a)
      if (a != i) denominator += std::exp(z[i].dot(z[a]).item<double>() / T);
    double sum = 0;
    int positives = 0;
    for (int p = 0; p < 6; ++p) {
      if (p == i || g[static_cast<size_t>(p)] != g[static_cast<size_t>(i)]) continue;
      sum += std::log(std::exp(z[i].dot(z[p]).item<double>() / T) / denominator);
      ++positives;
    }
    if (positives == 0) continue;
    total += -sum / positives;
    ++anchors;
  }
  const double loss = supervised_contrastive_loss(e, torch::tensor(g, torch::kLong), T).item<double>();
  EXPECT_NEAR(loss, total / anchors, 1e-5);
  // Scaling an embedding changes nothing (cosine similarities).
  const torch::Tensor scaled = e * torch::tensor({1.0, 3.0, 0.2, 1.0, 7.0, 1.0}).unsqueeze(1).to(torch::kFloat);
  EXPECT_NEAR(supervised_contrastive_loss(scaled, torch::tensor(g, torch::kLong), T).item<double>(), loss, 1e-5);
  // Clustered embeddings score lower than the same vectors with their groups shuffled.
  const torch::Tensor clustered = torch::tensor({{1.0, 0.0}, {1.0, 0.1}, {0.0, 1.0}, {0.1, 1.0}});
  const double good = supervised_contrastive_loss(clustered, torch::tensor({0, 0, 1, 1}), 0.1).item<double>();
  const double bad = supervised_contrastive_loss(clustered, torch::tensor({0, 1, 0, 1}), 0.1).item<double>();
  EXPECT_LT(good, bad);
  EXPECT_THROW(supervised_contrastive_loss(clustered, torch::tensor({0, 1, 2, 3}), 0.1), DataError);
}

TEST(TextSeparation, CountsTextsNearestTheirOwnMean) {
  // Action 0 around (0, 0), action 1 around (4, 0); the third text of action 0 sits at (3, 0),
  // nearer action 1's mean (4.5, 0) than its own (1, 0).
  const std::vector<std::string> texts = {"a", "b", "c", "d", "e"};
  LookupEncoder encoder(texts, torch::tensor({{0.0f, 0.0f}, {0.0f, 0.0f}, {3.0f, 0.0f}, {4.0f, 0.0f}, {5.0f, 0.0f}}));
  encoder.module().train();
  const TextSeparation s = measure_separation(encoder, texts, {7, 7, 7, 2, 2});
  EXPECT_EQ(s.texts, 5);
  EXPECT_EQ(s.labels, 2);
  EXPECT_EQ(s.label_ids, (std::vector<int64_t>{2, 7}));
  EXPECT_NEAR(s.nearest_own_mean, 0.8, 1e-9);
  EXPECT_NEAR(s.mean_distance_between_means, 3.5, 1e-6);
  EXPECT_NEAR(s.mean_norm, (0 + 0 + 3 + 4 + 5) / 5.0, 1e-6);
  EXPECT_NEAR(s.means[0][0].item<double>(), 4.5, 1e-6);  // label 2 first: sorted
  EXPECT_TRUE(encoder.module().is_training());            // its mode is restored
  EXPECT_THROW(measure_separation(encoder, texts, {1, 2}), DataError);
}

// Items of three actions, two descriptions each, with random starting vectors.
struct Toy {
  DescribedItems items;
  std::vector<std::string> texts;
  std::vector<int64_t> labels;
};
Toy toy(int per_action) {
  Toy t;
  for (int a = 0; a < 3; ++a) {
    for (int k = 0; k < per_action; ++k) {
      const std::string id = std::to_string(a) + "/" + std::to_string(k);
      t.items.descriptions.push_back({id + " first", id + " second"});
      t.items.labels.push_back(a);
      for (const auto& d : t.items.descriptions.back()) {
        t.texts.push_back(d);
        t.labels.push_back(a);
      }
    }
  }
  return t;
}

TEST(ContrastivePretraining, ActionPositivesSeparateTheActions) {
  const Toy t = toy(8);
  torch::manual_seed(0);
  LookupEncoder encoder(t.texts, torch::randn({static_cast<int64_t>(t.texts.size()), 8}));
  const double before = measure_separation(encoder, t.texts, t.labels).nearest_own_mean;
  ContrastivePretrainingOptions o;
  o.positives = "action";
  o.steps = 150;
  o.batch_size = 16;
  o.learning_rate = 0.05;
  at::Generator gen = at::detail::createCPUGenerator(1);
  std::vector<std::pair<int64_t, double>> logged;
  o.log_every = 50;
  pretrain_text_encoder(encoder, t.items, o, gen, [&](int64_t step, double loss) { logged.emplace_back(step, loss); });
  ASSERT_EQ(logged.size(), 3u);
  EXPECT_EQ(logged.back().first, 150);
  EXPECT_LT(logged.back().second, logged.front().second);
  const double after = measure_separation(encoder, t.texts, t.labels).nearest_own_mean;
  EXPECT_LT(before, 0.9);
  EXPECT_EQ(after, 1.0);
}

TEST(ContrastivePretraining, SequencePositivesPairEachItemsDescriptions) {
  const Toy t = toy(4);
  torch::manual_seed(0);
  LookupEncoder encoder(t.texts, torch::randn({static_cast<int64_t>(t.texts.size()), 16}));
  ContrastivePretrainingOptions o;
  o.steps = 200;
  o.batch_size = 12;
  o.learning_rate = 0.05;
  o.positives = "sequence";
  at::Generator gen = at::detail::createCPUGenerator(2);
  pretrain_text_encoder(encoder, t.items, o, gen);
  // Each text's most similar other text is its item's other description (texts 2i and 2i+1).
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::nn::functional::normalize(encoder.table(), torch::nn::functional::NormalizeFuncOptions().dim(1));
  const torch::Tensor s = z.matmul(z.t()).fill_diagonal_(-2);
  const torch::Tensor nearest = s.argmax(1);
  for (int64_t i = 0; i < nearest.size(0); ++i) EXPECT_EQ(nearest[i].item<int64_t>(), i ^ 1) << "text " << i;
}

TEST(ContrastivePretraining, OptionsAreStrict) {
  {
    OptionReader r(nlohmann::json{{"positives", "label"}}, "/training/text_pretraining");
    try {
      ContrastivePretrainingOptions::read(r);
      FAIL() << "expected a ConfigError";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("/training/text_pretraining/positives"), std::string::npos) << e.what();
    }
  }
  OptionReader odd(nlohmann::json{{"batch_size", 9}}, "/training/text_pretraining");
  EXPECT_THROW(ContrastivePretrainingOptions::read(odd), ConfigError);
  OptionReader defaults(nlohmann::json::object(), "/training/text_pretraining");
  const ContrastivePretrainingOptions o = ContrastivePretrainingOptions::read(defaults);
  EXPECT_EQ(o.steps, 0);
  EXPECT_TRUE(o.freeze);
  EXPECT_EQ(o.positives, "sequence");
}

}  // namespace
}  // namespace interact2ar::text
