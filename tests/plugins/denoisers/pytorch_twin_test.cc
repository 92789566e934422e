// The PyTorch twin (scripts/pytorch_twin.py, Debian's python3-torch) against the plugins: a small
// checkpoint of each cooperative denoiser, trained by the toolkit, run by both on the same inputs
// (memory, padding and a dropped condition included), with memory conditioned per step and
// step-free, with and without the input skip.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "interact2ar/checkpoint.h"
#include "interact2ar/denoiser.h"
#include "interact2ar/io/npy.h"
#include "training/tiny_training.h"

namespace interact2ar {
namespace {

using nlohmann::json;

constexpr double kTolerance = 1e-4;  // fp32, max abs difference (the issue's bound)

// Two blocks (the ModuleList), heads of their own widths, every weight away from its zero start.
json tiny_denoiser(const std::string& type) {
  if (type == "denoiser.intergen") return {{"type", type}, {"condition_dims", 8}, {"blocks", 2}, {"heads", 2}, {"latent", 16}, {"ff", 24}};
  json d = {{"type", type}, {"condition_dims", 8}};
  for (const char* stack : {"encoder_", "trajectory_", "body_", "hands_"}) {
    const bool encoder = std::string(stack) == "encoder_";
    d[std::string(stack) + "blocks"] = encoder ? 2 : 1;
    d[std::string(stack) + "heads"] = 2;
    d[std::string(stack) + "latent"] = encoder ? 16 : 8;
    d[std::string(stack) + "ff"] = 24;
  }
  return d;
}

DenoiserInput test_input() {
  torch::manual_seed(11);
  const int64_t B = 2, T = 7, P = 2, M = 5;
  DenoiserInput in;
  in.x_t = torch::randn({B, T, P, 315});
  in.timesteps = torch::tensor({17, 903}, torch::kLong);
  in.condition = torch::randn({B, 8});
  in.keep_condition = torch::tensor({true, false});
  in.frame_valid = torch::ones({B, T}, torch::kBool);
  in.frame_valid[1].narrow(0, T - 2, 2).fill_(false);
  in.memory = torch::randn({B, M, P, 315});
  in.memory_offsets = torch::arange(-M, 0, torch::kLong).repeat({B, 1});
  in.memory_valid = torch::ones({B, M}, torch::kBool);
  in.memory_valid[0].narrow(0, 0, 2).fill_(false);
  return in;
}

// (denoiser type, memory conditioning, input skip)
class PytorchTwin : public ::testing::TestWithParam<std::tuple<std::string, std::string, bool>> {};

TEST_P(PytorchTwin, GivesTheToolkitsOutputOnTheSameInputs) {
  testing::TinyTraining t;
  t.experiment()["model"]["denoiser"] = tiny_denoiser(std::get<0>(GetParam()));
  t.experiment()["model"]["denoiser"]["memory_conditioning"] = std::get<1>(GetParam());
  t.experiment()["model"]["denoiser"]["input_skip"] = std::get<2>(GetParam());
  // Windows after memory, so that the memory's own parameters move too.
  t.train("model", {"training.learning_rate=0.03", "training.warmup_steps=0", "training.steps=4", "training.window_frames=6",
                    R"(training.memory={"type": "memory.mixed", "short_frames": 3, "long_frames": 2, "stride": 2})"});
  const std::filesystem::path checkpoint = t.out("model") / "checkpoint.pt";
  const TrainedModel model = load_trained_model(checkpoint, t.registry(), /*ema=*/false);
  for (const auto& p : model.denoiser->module().named_parameters()) {
    if (p.key().find("memory_") != std::string::npos || p.key().find("skip") != std::string::npos) {
      EXPECT_GT(p.value().abs().sum().item<double>(), 0) << p.key() << " never trained";
    }
  }
  const DenoiserInput in = test_input();
  torch::Tensor output;
  {
    torch::NoGradGuard no_grad;
    output = model.denoiser->forward(in);
  }
  ASSERT_GT(output.std().item<double>(), 0.05) << "an output near zero would agree with anything";
  io::NpzArchive npz;
  const std::pair<const char*, torch::Tensor> arrays[] = {
      {"x_t", in.x_t}, {"timesteps", in.timesteps}, {"condition", in.condition}, {"keep_condition", in.keep_condition},
      {"frame_valid", in.frame_valid}, {"memory", in.memory}, {"memory_offsets", in.memory_offsets}, {"memory_valid", in.memory_valid},
      {"output", output}};
  for (const auto& [name, tensor] : arrays) npz[name] = io::NpyArray::from_tensor(tensor.contiguous());
  const std::filesystem::path case_file = t.out("case.npz");
  io::write_npz(case_file, npz);

  const std::string command = std::string(PYTHON3) + " " + TWIN_SCRIPT + " check --checkpoint '" + checkpoint.string() + "' --case '" +
                              case_file.string() + "' --tolerance " + std::to_string(kTolerance);
  std::string report;
  ASSERT_EQ(testing::run_shell(command + " 2>&1", report), 0) << report;
  EXPECT_LE(json::parse(report).at("max_abs_difference").get<double>(), kTolerance) << report;
  // The check can fail: noise of std 0.01 on one weight moves the output past the tolerance.
  std::string perturbed;
  EXPECT_EQ(testing::run_shell(command + " --perturb tokenizer.input.weight 2>&1", perturbed), 1) << perturbed;
}

INSTANTIATE_TEST_SUITE_P(Denoisers, PytorchTwin,
                         ::testing::Combine(::testing::Values("denoiser.multihead", "denoiser.intergen"), ::testing::Values("per_step", "step_free"),
                                            ::testing::Bool()),
                         [](const auto& info) {
                           return std::get<0>(info.param).substr(9) + "_" + std::get<1>(info.param) + (std::get<2>(info.param) ? "_skip" : "");
                         });

}  // namespace
}  // namespace interact2ar
