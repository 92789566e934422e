// What a denoiser network's raw output stands for, and the x0 the rest of the toolkit sees.
//
// Every caller of Denoiser::forward() (training losses, DDIM, autoregressive windows, probe)
// works with the predicted clean motion x0. Networks may be trained to output something else
// and be turned into an x0 predictor here, so the losses and samplers stay as they are:
//
//   x0  the network's output is x0 itself (MDM, InterGen; the default).
//   v   the output is the velocity v = sqrt(ab) eps - sqrt(1 - ab) x0 (Salimans & Ho 2022), and
//       x0 = sqrt(ab) x_t - sqrt(1 - ab) v. On a unit-variance representation this is Karras et
//       al.'s (EDM) skip connection c_skip x_t + c_out F with sigma_data = 1: at low noise x0 is
//       mostly the input, so the network has to read x_t instead of predicting a motion of its own.
//
// The losses stay on x0, so with v each x0 error costs (1 - ab) times the v error: the same
// per-step weights (Min-SNR included) mean the same thing under both.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "interact2ar/denoiser.h"
#include "interact2ar/export.h"

namespace interact2ar::diffusion {

enum class Prediction { kX0, kV };

// "x0", "v"; the spelling of `model.prediction`.
INTERACT2AR_API const std::vector<std::string>& prediction_names();
INTERACT2AR_API const char* to_string(Prediction prediction);
// Throws ConfigError naming `pointer` for a name that is none of prediction_names().
INTERACT2AR_API Prediction parse_prediction(const std::string& name, const std::string& pointer);

// `network` as an x0 predictor (interact2ar::Denoiser, not the sampler's diffusion::Denoiser): itself for kX0, else a Denoiser whose forward() turns the
// network's output into x0 (on the cosine schedule of diffusion.h). It shares the network's
// module(), parameters and memory cache, so checkpoints are unchanged by it.
INTERACT2AR_API std::unique_ptr<interact2ar::Denoiser> as_x0_predictor(std::unique_ptr<interact2ar::Denoiser> network, Prediction prediction);

}  // namespace interact2ar::diffusion
