#include "interact2ar/diffusion/diffusion.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <cmath>

#include "interact2ar/errors.h"
#include "interact2ar/paired_calls.h"

namespace interact2ar::diffusion {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

CosineSchedule::CosineSchedule(int64_t steps, double offset) {
  if (steps < 1) throw ConfigError("diffusion steps must be at least 1, got " + std::to_string(steps));
  auto f = [&](double t) {
    const double c = std::cos((t / static_cast<double>(steps) + offset) / (1 + offset) * kPi / 2);
    return c * c;
  };
  double previous = 1.0;
  for (int64_t t = 0; t < steps; ++t) {
    // beta_t = 1 - abar(t+1)/abar(t), clipped so the last steps do not divide by ~0.
    const double beta = std::min(1.0 - f(static_cast<double>(t + 1)) / f(static_cast<double>(t)), 0.999);
    previous *= 1.0 - beta;
    beta_.push_back(beta);
    alpha_bar_.push_back(previous);
  }
}

double CosineSchedule::alpha_bar(int64_t t) const {
  if (t < 0) return 1.0;
  if (t >= steps()) throw DataError("diffusion step " + std::to_string(t) + " is past the schedule's " + std::to_string(steps()));
  return alpha_bar_[static_cast<size_t>(t)];
}

double CosineSchedule::beta(int64_t t) const { return beta_.at(static_cast<size_t>(t)); }

at::Tensor CosineSchedule::per_sample(const at::Tensor& t, const at::Tensor& like, bool sqrt_one_minus) const {
  const at::Tensor table = at::tensor(alpha_bar_, at::TensorOptions().dtype(at::kDouble));
  at::Tensor ab = table.index_select(0, t.to(at::kLong).reshape({-1}));
  ab = sqrt_one_minus ? (1 - ab).sqrt() : ab.sqrt();
  std::vector<int64_t> shape(static_cast<size_t>(like.dim()), 1);
  shape[0] = like.size(0);
  return ab.to(like.scalar_type()).view(shape);
}

at::Tensor CosineSchedule::add_noise(const at::Tensor& x0, const at::Tensor& t, const at::Tensor& noise) const {
  return per_sample(t, x0, false) * x0 + per_sample(t, x0, true) * noise;
}

at::Tensor CosineSchedule::implied_noise(const at::Tensor& x_t, const at::Tensor& x0, const at::Tensor& t) const {
  return (x_t - per_sample(t, x_t, false) * x0) / per_sample(t, x_t, true);
}

at::Tensor CosineSchedule::x0_from_velocity(const at::Tensor& x_t, const at::Tensor& v, const at::Tensor& t) const {
  return per_sample(t, x_t, false) * x_t - per_sample(t, x_t, true) * v;
}

std::vector<int64_t> ddim_timesteps(int64_t steps, int64_t count) {
  if (count < 1 || count > steps) {
    throw ConfigError("DDIM steps must be 1.." + std::to_string(steps) + ", got " + std::to_string(count));
  }
  std::vector<int64_t> ts;
  for (int64_t k = count - 1; k >= 0; --k) {
    ts.push_back(count == 1 ? steps - 1 : static_cast<int64_t>(std::llround(static_cast<double>(k) * static_cast<double>(steps - 1) / static_cast<double>(count - 1))));
  }
  return ts;
}

void pair_halves(DdimOptions& o) { o.halves = std::make_shared<PairedCalls>(at::get_num_threads()); }

bool halves_paired(const DdimOptions& o) { return o.guidance != 1.0 && o.halves != nullptr && o.halves->parallel(); }

int64_t denoiser_batch(const DdimOptions& o, int64_t B) { return o.guidance != 1.0 && !halves_paired(o) ? 2 * B : B; }

at::Tensor ddim_sample(const CosineSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                       const DdimOptions& o, at::Generator& generator) {
  if (o.eta < 0) throw ConfigError("DDIM eta must be >= 0");
  const std::vector<int64_t> ts = ddim_timesteps(schedule.steps(), o.steps);
  const int64_t B = shape[0];
  const bool guided = o.guidance != 1.0;
  at::Tensor x = at::randn(shape, generator, at::kFloat);
  for (size_t k = 0; k < ts.size(); ++k) {
    const int64_t t = ts[k], t_prev = k + 1 < ts.size() ? ts[k + 1] : -1;
    at::Tensor x0;
    if (halves_paired(o)) {
      const at::Tensor steps = at::full({B}, t, at::kLong);
      const auto [cond, uncond] = o.halves->run([&] { return denoiser(x, steps, at::ones({B}, at::kBool)); },
                                                [&] { return denoiser(x, steps, at::zeros({B}, at::kBool)); });
      x0 = uncond + o.guidance * (cond - uncond);
    } else if (guided) {
      const at::Tensor keep = at::cat({at::ones({B}, at::kBool), at::zeros({B}, at::kBool)});
      const at::Tensor both = denoiser(at::cat({x, x}), at::full({2 * B}, t, at::kLong), keep);
      const at::Tensor cond = both.narrow(0, 0, B), uncond = both.narrow(0, B, B);
      x0 = uncond + o.guidance * (cond - uncond);
    } else {
      x0 = denoiser(x, at::full({B}, t, at::kLong), at::ones({B}, at::kBool));
    }
    if (o.constrain) o.constrain(x0, static_cast<int64_t>(k));
    const double ab = schedule.alpha_bar(t), ab_prev = schedule.alpha_bar(t_prev);
    const at::Tensor eps = (x - std::sqrt(ab) * x0) / std::sqrt(1 - ab);
    // DDIM (Song et al. 2021, eq. 12): sigma interpolates between deterministic and DDPM.
    const double sigma = o.eta * std::sqrt((1 - ab_prev) / (1 - ab)) * std::sqrt(std::max(0.0, 1 - ab / ab_prev));
    x = std::sqrt(ab_prev) * x0 + std::sqrt(std::max(0.0, 1 - ab_prev - sigma * sigma)) * eps;
    if (sigma > 0) x = x + sigma * at::randn(shape, generator, at::kFloat);
  }
  return x;
}

}  // namespace interact2ar::diffusion
