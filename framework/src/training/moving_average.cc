#include "interact2ar/training/moving_average.h"

#include <ATen/ATen.h>
#include <c10/core/GradMode.h>

#include "interact2ar/errors.h"

namespace interact2ar::training {

MovingAverage::MovingAverage(std::vector<at::Tensor> parameters, double decay) : parameters_(std::move(parameters)), decay_(decay) {
  if (decay < 0 || decay > 1) throw ConfigError("moving average: decay must be in [0, 1], got " + std::to_string(decay));
  averages_.reserve(parameters_.size());
  for (const auto& p : parameters_) averages_.push_back(p.detach().clone());
}

void MovingAverage::update() {
  c10::NoGradGuard no_grad;
  for (size_t i = 0; i < parameters_.size(); ++i)
    if (parameters_[i].requires_grad()) averages_[i].mul_(decay_).add_(parameters_[i].detach(), 1 - decay_);
}

}  // namespace interact2ar::training
