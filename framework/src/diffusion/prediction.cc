#include "interact2ar/diffusion/prediction.h"

#include <ATen/ATen.h>

#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"

namespace interact2ar::diffusion {

namespace {

// A velocity-predicting network seen as an x0 predictor. Stateless beyond the schedule, so
// forward() may run on several threads at once, as the Denoiser contract asks.
class VelocityToX0 final : public interact2ar::Denoiser {
 public:
  explicit VelocityToX0(std::unique_ptr<interact2ar::Denoiser> network) : network_(std::move(network)) {}

  at::Tensor forward(const DenoiserInput& input) override {
    const at::Tensor v = network_->forward(input);
    // In the input's dtype (fp32), whatever autocast made of the network's output.
    return schedule_.x0_from_velocity(input.x_t, v.to(input.x_t.scalar_type()), input.timesteps);
  }
  torch::nn::Module& module() override { return network_->module(); }
  int64_t features() const override { return network_->features(); }
  int64_t condition_dims() const override { return network_->condition_dims(); }
  std::shared_ptr<const MemoryCache> cache_memory(const DenoiserInput& input) override { return network_->cache_memory(input); }

 private:
  std::unique_ptr<interact2ar::Denoiser> network_;
  const CosineSchedule schedule_;
};

}  // namespace

const std::vector<std::string>& prediction_names() {
  static const std::vector<std::string> names = {"x0", "v"};
  return names;
}

const char* to_string(Prediction prediction) { return prediction == Prediction::kV ? "v" : "x0"; }

Prediction parse_prediction(const std::string& name, const std::string& pointer) {
  if (name == "x0") return Prediction::kX0;
  if (name == "v") return Prediction::kV;
  ConfigError e("prediction must be \"x0\" or \"v\", got \"" + name + "\"");
  e.set_pointer(pointer);
  throw e;
}

std::unique_ptr<interact2ar::Denoiser> as_x0_predictor(std::unique_ptr<interact2ar::Denoiser> network, Prediction prediction) {
  if (prediction == Prediction::kX0) return network;
  return std::make_unique<VelocityToX0>(std::move(network));
}

}  // namespace interact2ar::diffusion
