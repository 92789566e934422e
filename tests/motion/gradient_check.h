// A gradient check in double precision: the autograd gradient of a random projection of f(x)
// against central finite differences, element by element.
#pragma once

#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <functional>

namespace interact2ar::testing {

inline void expect_gradient_matches(const std::function<at::Tensor(const at::Tensor&)>& f, const at::Tensor& x0,
                                    double eps = 1e-6, double tolerance = 1e-6) {
  ASSERT_EQ(x0.scalar_type(), at::kDouble);
  at::Generator gen = at::detail::createCPUGenerator(99);
  const at::Tensor weights = at::randn(f(x0).sizes(), gen, at::kDouble);
  at::Tensor x = x0.clone().set_requires_grad(true);
  (f(x) * weights).sum().backward();
  const at::Tensor analytic = x.grad();
  ASSERT_TRUE(analytic.defined());
  const at::Tensor flat = x0.reshape({-1});
  for (int64_t i = 0; i < flat.numel(); ++i) {
    at::Tensor plus = flat.clone(), minus = flat.clone();
    plus[i] += eps;
    minus[i] -= eps;
    const double numeric = ((f(plus.view(x0.sizes())) * weights).sum().item<double>() -
                            (f(minus.view(x0.sizes())) * weights).sum().item<double>()) / (2 * eps);
    const double a = analytic.reshape({-1})[i].item<double>();
    EXPECT_NEAR(a, numeric, tolerance * std::max(1.0, std::abs(numeric))) << "element " << i;
  }
}

}  // namespace interact2ar::testing
