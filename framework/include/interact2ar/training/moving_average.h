// The exponential moving average of a model's parameters (EMA): what generation samples from.
#pragma once

#include <vector>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"

namespace interact2ar::training {

class INTERACT2AR_API MovingAverage {
 public:
  // The averages start as copies of `parameters` (which the average then follows by reference).
  MovingAverage(std::vector<at::Tensor> parameters, double decay);

  // average = decay * average + (1 - decay) * parameter, for every parameter that requires a
  // gradient: a frozen one keeps its average, since averaging a constant still moves it by rounding.
  void update();

  // In the parameters' order (a checkpoint stores them by index).
  std::vector<at::Tensor>& averages() { return averages_; }
  const std::vector<at::Tensor>& averages() const { return averages_; }

 private:
  std::vector<at::Tensor> parameters_, averages_;
  double decay_;
};

}  // namespace interact2ar::training
