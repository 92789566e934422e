// The training losses of the diffusion model, on the denoiser's x0 prediction:
//
//   L = w_repr  * mean |x̂ - x|^2                    the representation (normalised units)
//     + w_root  * mean |φ̂ - φ|^2                    root orientation 6D
//     + w_joint * mean |FK(x̂) - FK(x)|^2            global joint positions (metres)
//     + w_vel   * mean |Δ FK(x̂) - Δ FK(x)|^2        joint velocities (per frame)
//     + w_foot  * mean |Δ FK(x̂)_feet|^2 on contact  predicted foot velocity where the ground
//                                                  truth foot is in contact (low and slow)
//     + w_dist  * mean |D̂ - D|^2 on close pairs     pairwise distances between the joints of
//                                                  different people, only where the ground
//                                                  truth pair is closer than a threshold
//     + w_aff   * mean |D̂|^2 on touching pairs      joint affinity (InterGen): the predicted
//                                                  distance of pairs that touch in the ground
//                                                  truth (closer than 0.1 m), pulled to 0
//
// Defaults: 1.0, 0.1, 1.0, 1.0, 1.0, 0.5 (issue 5) and 0 for the joint affinity, which is not
// part of the loss. The distance map reproduces the ground truth's distances, so a model
// that stops a few centimetres short of a contact pays little; the affinity term is biased
// towards touching on purpose. FK and the root orientation use the
// de-normalised motion (x * std + mean). Padding frames are masked out of every term (a velocity
// needs both of its frames valid). Each term is reported on its own, unweighted.
#pragma once

#include <map>
#include <string>

#include <ATen/core/Tensor.h>

#include "interact2ar/export.h"
#include "interact2ar/options.h"

namespace interact2ar::diffusion {

struct INTERACT2AR_API LossOptions {
  double repr = 1.0, root_orientation = 0.1, joints = 1.0, velocity = 1.0, foot_contact = 1.0, distance_map = 0.5;
  double contact_height = 0.05;    // m: a foot joint this close to the floor (y = 0) ...
  double contact_speed = 0.2;      // m/s: ... and slower than this is in contact
  double distance_threshold = 0.5; // m: joint pairs of two people closer than this in the ground truth
  double joint_affinity = 0.0;     // weight of the joint-affinity term (0: off)
  double joint_affinity_threshold = 0.1;  // m: pairs closer than this in the ground truth touch
  // Samples noised to a diffusion step t >= this are left out of the kinematic terms (joints,
  // velocity, foot contact, distance map, joint affinity, seam velocity); the representation and
  // root-orientation terms see every step. 1000 (the schedule's length): none is left out.
  int64_t kinematic_max_timestep = 1000;
  double fps = 30.0;               // frame rate, for the contact speed threshold
  double seam_velocity = 1.0;      // autoregressive training: velocity continuity across the memory/window seam
  // How the representation term weighs each sample's diffusion step t. "uniform": every step
  // alike (the x0 loss as MDM and InterGen train it, which puts most of its weight where the
  // noise is high and the best x0 is a blur of many motions). "min_snr": by min(SNR(t), gamma)
  // with SNR = alpha_bar / (1 - alpha_bar) (Hang et al. 2023's Min-SNR-gamma for x0 prediction,
  // which an epsilon loss would weigh by SNR uncapped), divided by its mean over the schedule so
  // the term keeps its scale. "snr_plus_one": by SNR(t) + 1 = 1 / (1 - alpha_bar), unnormalised:
  // for a v model (diffusion/prediction.h) the term is then exactly the MSE on v, which weighs
  // the low-noise steps, where the last DDIM steps remove the last noise, as much as any other.
  // Needs the timesteps; without them every sample weighs 1.
  std::string timestep_weighting = "uniform";
  double min_snr_gamma = 5.0;

  static LossOptions read(OptionReader& reader);
};

struct INTERACT2AR_API LossTerms {
  at::Tensor total;                       // weighted sum, a scalar with gradient
  std::map<std::string, at::Tensor> terms; // "repr", "root_orientation", "joints", "velocity", "foot_contact", "distance_map", "joint_affinity"
  // How many elements each term's mean is over (detached float scalars): what the parts of a
  // batch computed apart (threads, processes) add up to re-weigh their means as the whole's.
  std::map<std::string, at::Tensor> counts;
};

// The weights of samples at diffusion steps `timesteps` [B] for options.timestep_weighting
// min_snr (min(SNR(t), gamma) over its mean across the schedule's steps, so a uniform draw of t
// weighs 1 on average) or snr_plus_one (SNR(t) + 1). [B] float.
INTERACT2AR_API at::Tensor timestep_weights(const at::Tensor& timesteps, const LossOptions& options);

// predicted, target: [B, T, P, 315] normalised; mean, std: [315]; frame_valid: [B, T] bool or
// undefined (all valid); timesteps: [B] the diffusion step of each sample, or undefined (every
// sample counts in every term, whatever kinematic_max_timestep says). Needs T >= 2 for the
// velocity terms (they are 0 otherwise).
INTERACT2AR_API LossTerms diffusion_losses(const at::Tensor& predicted, const at::Tensor& target, const at::Tensor& mean,
                                           const at::Tensor& std, const at::Tensor& frame_valid, const LossOptions& options,
                                           const at::Tensor& timesteps = at::Tensor());

// Autoregressive training: adds the term "seam_velocity" to `terms` (and its weighted value to
// the total): mean |(FK(x̂_0) - FK(m)) - (FK(x_0) - FK(m))|^2, the velocity from the last memory
// frame m (offset -1) into the window's first frame, predicted against true, over the samples
// where m and the first window frame are valid. The velocity term inside the window does not see
// the seam; without this one a window may start off at the right pose but the wrong speed.
// predicted, target: [B, T, P, 315] normalised; previous: [B, P, 315] normalised; previous_valid,
// first_valid: [B] bool; timesteps as for diffusion_losses.
INTERACT2AR_API void add_seam_velocity_loss(LossTerms& terms, const at::Tensor& predicted, const at::Tensor& target,
                                            const at::Tensor& previous, const at::Tensor& previous_valid,
                                            const at::Tensor& first_valid, const at::Tensor& mean, const at::Tensor& std,
                                            const LossOptions& options, const at::Tensor& timesteps = at::Tensor());

// Turns the terms of one part of a batch into its share of the whole batch's terms: each mean
// over the part's `counts` becomes its sum over `whole_counts` (the counts summed over every
// part), and the total is re-weighed. The shares of all parts then add up to the whole batch's
// terms, and so do their gradients, whatever the parts' sizes or masks.
INTERACT2AR_API void rescale_to_whole(LossTerms& part, const std::map<std::string, at::Tensor>& whole_counts, const LossOptions& options);

}  // namespace interact2ar::diffusion
