// denoiser.intergen and denoiser.multihead, loaded from their real plugin libraries: shapes,
// zero-initialised output, what each output may depend on (padding, invalid memory, a dropped
// condition: nothing; other people and valid memory: yes), weight sharing across people, any
// number of people, option checking.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "interact2ar/denoiser.h"
#include "interact2ar/errors.h"
#include "interact2ar/plugin_registry.h"

namespace interact2ar {
namespace {

PluginRegistry& registry() {
  // Libraries stay loaded for the whole process: objects made by a plugin must not outlive it.
  static PluginRegistry* r = [] {
    auto* reg = new PluginRegistry;
    reg->load_library(DENOISER_INTERGEN_PLUGIN);
    reg->load_library(DENOISER_MULTIHEAD_PLUGIN);
    return reg;
  }();
  return *r;
}

std::unique_ptr<Denoiser> make(const nlohmann::json& config) {
  auto d = registry().create_as<Denoiser>(config, "/model/denoiser");
  d->module().eval();  // no dropout: outputs are functions of the inputs
  return d;
}

// Small sizes; random output layers so that outputs are not identically zero.
std::unique_ptr<Denoiser> make_live(const std::string& type, const std::string& memory_conditioning = "per_step", bool input_skip = false) {
  nlohmann::json c = {{"type", type}, {"condition_dims", 8}, {"memory_conditioning", memory_conditioning}, {"input_skip", input_skip}};
  if (type == "denoiser.intergen") {
    c.update({{"blocks", 2}, {"heads", 2}, {"latent", 16}, {"ff", 32}});
  } else {
    c.update({{"encoder_latent", 16}, {"encoder_heads", 2}, {"encoder_ff", 32}, {"trajectory_latent", 8}, {"trajectory_heads", 2},
              {"trajectory_ff", 16}, {"body_latent", 16}, {"body_heads", 2}, {"body_ff", 16}, {"hands_latent", 16}, {"hands_heads", 2},
              {"hands_ff", 16}});
  }
  auto d = make(c);
  torch::manual_seed(3);
  torch::NoGradGuard no_grad;
  for (auto& p : d->module().named_parameters()) {
    const std::string& k = p.key();
    if (k.find("proj") != std::string::npos || k.find("modulation") != std::string::npos || k.find("memory_embedding") != std::string::npos) {
      p.value().normal_(0, 0.2);
    }
  }
  return d;
}

DenoiserInput input(int64_t B, int64_t T, int64_t P, uint64_t seed = 1) {
  torch::manual_seed(seed);
  DenoiserInput in;
  in.x_t = torch::randn({B, T, P, 315});
  in.timesteps = torch::randint(0, 1000, {B}, torch::kLong);
  in.condition = torch::randn({B, 8});
  return in;
}

const char* kTypes[] = {"denoiser.intergen", "denoiser.multihead"};
const char* kMemoryConditionings[] = {"per_step", "step_free"};

// Two samples of 10 frames (the last 3 padding), 4 memory frames (the first invalid), the second
// sample's condition dropped.
DenoiserInput input_with_memory() {
  DenoiserInput in = input(2, 10, 2);
  in.frame_valid = torch::ones({2, 10}, torch::kBool);
  in.frame_valid.narrow(1, 7, 3).fill_(false);
  in.memory = torch::randn({2, 4, 2, 315});
  in.memory_offsets = torch::tensor({-8, -6, -4, -2}, torch::kLong).repeat({2, 1});
  in.memory_valid = torch::tensor({false, true, true, true}).repeat({2, 1});
  in.keep_condition = torch::tensor({true, false});
  return in;
}

TEST(Denoisers, OutputShapeAndZeroInitialisedOutput) {
  for (const char* type : kTypes) {
    auto d = make({{"type", type}, {"condition_dims", 8}});
    const at::Tensor y = d->forward(input(3, 12, 2));
    EXPECT_EQ(y.sizes(), at::IntArrayRef({3, 12, 2, 315})) << type;
    EXPECT_EQ(y.abs().max().item<float>(), 0.0f) << type << ": a new denoiser predicts zeros (the mean)";
    EXPECT_EQ(d->features(), 315);
    EXPECT_EQ(d->condition_dims(), 8);
  }
}

TEST(Denoisers, PeopleShareWeightsAndSeeEachOther) {
  for (const char* type : kTypes) {
    auto d = make_live(type);
    torch::NoGradGuard no_grad;
    DenoiserInput in = input(2, 10, 3);
    const at::Tensor y = d->forward(in);
    EXPECT_GT(y.abs().max().item<float>(), 0.0f);
    // Swapping people swaps their outputs: one set of weights for every stream.
    DenoiserInput swapped = in;
    swapped.x_t = in.x_t.index_select(2, torch::tensor({2, 0, 1}));
    EXPECT_TRUE(torch::allclose(d->forward(swapped), y.index_select(2, torch::tensor({2, 0, 1})), 1e-4, 1e-5)) << type;
    // Person 0's output depends on person 2 (cross-attention reaches every other person).
    DenoiserInput other = in;
    other.x_t = in.x_t.clone();
    other.x_t.select(2, 2).add_(1.0);
    EXPECT_GT((d->forward(other).select(2, 0) - y.select(2, 0)).abs().max().item<float>(), 1e-4) << type;
  }
}

TEST(Denoisers, PaddingInvalidMemoryAndDroppedConditionsHaveNoInfluence) {
  for (const char* type : kTypes) {
    for (const char* conditioning : kMemoryConditionings) {
      SCOPED_TRACE(std::string(type) + ", memory " + conditioning);
      auto d = make_live(type, conditioning);
      torch::NoGradGuard no_grad;
      const DenoiserInput in = input_with_memory();
      const at::Tensor y = d->forward(in);

      DenoiserInput changed = in;
      changed.x_t = in.x_t.clone();
      changed.x_t.narrow(1, 7, 3).normal_();        // padding frames
      changed.memory = in.memory.clone();
      changed.memory.select(1, 0).normal_();        // an invalid memory frame
      changed.condition = in.condition.clone();
      changed.condition[1].normal_();               // a dropped condition
      const at::Tensor y2 = d->forward(changed);
      EXPECT_TRUE(torch::allclose(y.narrow(1, 0, 7), y2.narrow(1, 0, 7), 1e-4, 1e-5));

      DenoiserInput remembered = in;
      remembered.memory = in.memory.clone();
      remembered.memory.select(1, 3).add_(1.0);     // a valid memory frame matters
      EXPECT_GT((d->forward(remembered) - y).narrow(1, 0, 7).abs().max().item<float>(), 1e-4);
      DenoiserInput conditioned = in;
      conditioned.condition = in.condition.clone();
      conditioned.condition[0].add_(1.0);           // a kept condition matters
      EXPECT_GT((d->forward(conditioned)[0] - y[0]).abs().max().item<float>(), 1e-4);
    }
  }
}

// Step-free memory: what cache_memory() makes from the memory alone, at another step, condition
// and window, gives every forward() on that memory the uncached output; so memory tokens depend
// on neither step, text nor window. A cache is refused for another or a changed memory.
TEST(Denoisers, StepFreeMemoryIsCachedOncePerWindow) {
  for (const char* type : kTypes) {
    SCOPED_TRACE(type);
    auto d = make_live(type, "step_free");
    torch::NoGradGuard no_grad;
    DenoiserInput in = input_with_memory();
    const at::Tensor uncached = d->forward(in);
    DenoiserInput elsewhere = in;
    elsewhere.x_t = torch::randn_like(in.x_t);
    elsewhere.timesteps = torch::tensor({999, 0}, torch::kLong);
    elsewhere.condition = torch::randn_like(in.condition);
    elsewhere.keep_condition = torch::tensor({false, true});
    in.memory_cache = d->cache_memory(elsewhere);
    ASSERT_NE(in.memory_cache, nullptr);
    EXPECT_TRUE(torch::allclose(d->forward(in), uncached, 1e-5, 1e-6));
    // Another step's output differs (the window still sees the step): the cache does not freeze it.
    DenoiserInput later = in;
    later.timesteps = torch::tensor({500, 500}, torch::kLong);
    EXPECT_GT((d->forward(later) - uncached).abs().max().item<float>(), 1e-4);

    DenoiserInput other = in;
    other.memory = in.memory.clone();  // equal values, another tensor
    EXPECT_THROW(d->forward(other), DataError);
    in.memory.add_(0.5);  // changed in place since the cache was made
    try {
      d->forward(in);
      ADD_FAILURE() << "a cache of a changed memory was used";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("memory_cache was made from other memory tensors"), std::string::npos) << e.what();
    }
    DenoiserInput no_memory = input(2, 10, 2);
    EXPECT_EQ(d->cache_memory(no_memory), nullptr);
  }
  // Per-step memory changes with the step: nothing to cache.
  for (const char* type : kTypes) EXPECT_EQ(make_live(type)->cache_memory(input_with_memory()), nullptr) << type;
}

TEST(Denoisers, StepFreeMemoryDiffersFromPerStep) {
  // The same weights read both ways (per-step has no memory embedding; it is zero here, so only
  // the attention pattern and the memory's norms differ): the outputs are not the same network's.
  for (const char* type : kTypes) {
    auto per_step = make_live(type), step_free = make_live(type, "step_free");
    torch::NoGradGuard no_grad;
    auto target = step_free->module().named_parameters();
    for (const auto& p : per_step->module().named_parameters()) target[p.key()].copy_(p.value());
    target["tokenizer.memory_embedding"].zero_();
    const DenoiserInput in = input_with_memory();
    EXPECT_GT((per_step->forward(in) - step_free->forward(in)).abs().max().item<float>(), 1e-4) << type;
    DenoiserInput without = input(2, 10, 2);
    EXPECT_TRUE(torch::allclose(per_step->forward(without), step_free->forward(without), 1e-5, 1e-6)) << type << ": no memory, one network";
  }
}

TEST(Denoisers, GradientsReachEveryParameterGroup) {
  for (const char* type : kTypes) {
    for (const char* conditioning : kMemoryConditionings) {
    SCOPED_TRACE(std::string(type) + ", memory " + conditioning);
    auto d = make_live(type, conditioning, /*input_skip=*/true);
    d->module().train();
    DenoiserInput in = input(2, 6, 2);
    in.keep_condition = torch::tensor({true, false});
    in.memory = torch::randn({2, 3, 2, 315});
    in.memory_offsets = torch::tensor({-3, -2, -1}, torch::kLong).repeat({2, 1});
    in.memory_valid = torch::ones({2, 3}, torch::kBool);
    d->forward(in).square().mean().backward();
    int64_t with_grad = 0, total = 0;
    for (const auto& p : d->module().parameters()) {
      ++total;
      if (p.grad().defined() && p.grad().abs().sum().item<float>() > 0) ++with_grad;
    }
    EXPECT_EQ(with_grad, total);
    }
  }
}

// The input skip adds each head's own slice of x_t: with every projection zero and the skip's
// gain 1 (bias 1 / its scale, found from a first forward), the denoiser returns its input, every
// part in its place. Without the option the layout has no skip at all (older checkpoints load).
TEST(Denoisers, InputSkipCopiesEachPartOfTheInputInPlace) {
  for (const char* type : kTypes) {
    SCOPED_TRACE(type);
    auto plain = make({{"type", type}, {"condition_dims", 8}});
    for (const auto& p : plain->module().named_parameters()) EXPECT_EQ(p.key().find("skip"), std::string::npos) << p.key();
    auto d = make({{"type", type}, {"condition_dims", 8}, {"input_skip", true}});
    EXPECT_EQ(d->config().at("input_skip"), true);
    const DenoiserInput in = input(2, 7, 2);
    torch::NoGradGuard no_grad;
    EXPECT_EQ(d->forward(in).abs().max().item<float>(), 0.0f) << "the skip starts at zero gain";
    int64_t skips = 0;
    for (auto& p : d->module().named_parameters()) {
      if (p.key().find("skip.bias") != std::string::npos) {
        p.value().fill_(1.0);
        ++skips;
      }
    }
    EXPECT_EQ(skips, std::string(type) == "denoiser.multihead" ? 3 : 1);
    const at::Tensor scaled = d->forward(in);  // the scale times x_t, wherever each head puts it
    const double scale = ((scaled * in.x_t).sum() / in.x_t.square().sum()).item<double>();
    EXPECT_GT(scale, 1.0);
    for (auto& p : d->module().named_parameters()) {
      if (p.key().find("skip.bias") != std::string::npos) p.value().fill_(1.0 / scale);
    }
    EXPECT_TRUE(torch::allclose(d->forward(in), in.x_t, 1e-5, 1e-5));
  }
}

TEST(Denoisers, PresetsAndBadOptions) {
  auto count = [](Denoiser& d) {
    int64_t n = 0;
    for (const auto& p : d.module().parameters()) n += p.numel();
    return n;
  };
  auto paper = make({{"type", "denoiser.intergen"}, {"preset", "paper"}, {"condition_dims", 512}});
  EXPECT_GT(count(*paper), 30000000);  // 8 blocks at 512/1024
  EXPECT_EQ(paper->config().at("latent"), 512);
  auto small = make({{"type", "denoiser.multihead"}});
  EXPECT_LT(count(*small), 3000000);
  try {
    make({{"type", "denoiser.intergen"}, {"latent", 30}, {"heads", 4}});
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/model/denoiser/latent");
  }
  EXPECT_THROW(make({{"type", "denoiser.multihead"}, {"body_blocks", 0}}), ConfigError);
  EXPECT_THROW(make({{"type", "denoiser.intergen"}, {"preset", "huge"}}), ConfigError);
  EXPECT_THROW(make({{"type", "denoiser.intergen"}, {"latnet", 64}}), ConfigError);
  EXPECT_THROW(make({{"type", "denoiser.multihead"}, {"memory_conditioning", "cached"}}), ConfigError);
  EXPECT_THROW(make({{"type", "denoiser.intergen"}, {"input_skip", "yes"}}), ConfigError);
  auto d = make({{"type", "denoiser.intergen"}, {"condition_dims", 8}});
  DenoiserInput bad = input(2, 5, 2);
  bad.condition = torch::randn({2, 7});
  try {
    d->forward(bad);
    ADD_FAILURE();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("condition has shape (2, 7)"), std::string::npos) << e.what();
  }
  bad = input(2, 5, 1);  // one person is no interaction
  EXPECT_THROW(d->forward(bad), DataError);
}

}  // namespace
}  // namespace interact2ar
