#include "interact2ar/diffusion/losses.h"

#include <ATen/ATen.h>

#include <algorithm>

#include "interact2ar/diffusion/diffusion.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"

namespace interact2ar::diffusion {

namespace {

// Term `name` of `out`: the mean of `values` over the elements where `mask` (broadcastable) is
// true, 0 when none is; its count beside it.
void set_masked_mean(LossTerms& out, const std::string& name, const at::Tensor& values, const at::Tensor& mask) {
  const at::Tensor m = mask.to(values.scalar_type()).expand_as(values);
  const at::Tensor count = m.sum().detach().to(at::kFloat);
  out.terms[name] = (values * m).sum() / count.clamp_min(1.0).to(values.scalar_type());
  out.counts[name] = count;
}

// The total of `terms` under the weights of `o`; joint affinity only when weighted (off by
// default: then reported only, so the backward pass does not run through it for nothing), the
// seam velocity when present.
at::Tensor weighted_total(const std::map<std::string, at::Tensor>& terms, const LossOptions& o) {
  at::Tensor total = o.repr * terms.at("repr") + o.root_orientation * terms.at("root_orientation") + o.joints * terms.at("joints") +
                     o.velocity * terms.at("velocity") + o.foot_contact * terms.at("foot_contact") +
                     o.distance_map * terms.at("distance_map");
  if (o.joint_affinity > 0) total = total + o.joint_affinity * terms.at("joint_affinity");
  if (const auto seam = terms.find("seam_velocity"); seam != terms.end()) total = total + o.seam_velocity * seam->second;
  return total;
}

constexpr int64_t kFeet[4] = {7, 8, 10, 11};  // ankles and toes

// `valid` ([B] or [B, T] bool) limited to the samples noised less than kinematic_max_timestep
// (InterGen's T̄), the ones the kinematic terms count: far up the schedule the x0 prediction is a
// blur of many motions, and pulling its joints or contacts to one ground truth fights the
// representation loss rather than teaching anything. Undefined timesteps: `valid` as it is.
at::Tensor kinematic_valid(const at::Tensor& valid, const at::Tensor& timesteps, const LossOptions& o) {
  if (!timesteps.defined() || o.kinematic_max_timestep >= kTrainingSteps) return valid;
  const at::Tensor counted = timesteps.to(at::kLong) < o.kinematic_max_timestep;  // [B]
  return valid & (valid.dim() == 2 ? counted.view({-1, 1}) : counted);
}

}  // namespace

at::Tensor timestep_weights(const at::Tensor& timesteps, const LossOptions& o) {
  // SNR of every step, once: the weights are a lookup into it.
  static const at::Tensor snr = [] {
    const CosineSchedule schedule;
    const at::Tensor ab = at::tensor(schedule.alpha_bars(), at::kDouble);
    return ab / (1 - ab);
  }();
  const at::Tensor t = timesteps.to(at::kLong);
  // Unnormalised on purpose: for a v model this makes the term exactly the MSE on v.
  if (o.timestep_weighting == "snr_plus_one") return (snr + 1).index_select(0, t).to(at::kFloat);
  const at::Tensor capped = snr.clamp_max(o.min_snr_gamma);
  return (capped.index_select(0, t) / capped.mean()).to(at::kFloat);
}

LossOptions LossOptions::read(OptionReader& r) {
  LossOptions o;
  const Bounds weight = Bounds::at_least(0);
  o.repr = r.get<double>("repr", o.repr, "weight of the L2 loss on the representation", weight);
  o.root_orientation = r.get<double>("root_orientation", o.root_orientation, "weight of the root orientation (6D) loss", weight);
  o.joints = r.get<double>("joints", o.joints, "weight of the FK joint position loss", weight);
  o.velocity = r.get<double>("velocity", o.velocity, "weight of the joint velocity loss", weight);
  o.foot_contact = r.get<double>("foot_contact", o.foot_contact, "weight of the foot velocity loss on ground-truth contact frames", weight);
  o.distance_map = r.get<double>("distance_map", o.distance_map, "weight of the loss on distances between the people's joints", weight);
  o.joint_affinity = r.get<double>("joint_affinity", o.joint_affinity,
                                   "weight of the pull to contact: predicted distances of joint pairs that touch in the ground truth, towards 0", weight);
  o.joint_affinity_threshold = r.get<double>("joint_affinity_threshold", o.joint_affinity_threshold,
                                             "metres: joint pairs of two people closer than this in the ground truth touch", Bounds::greater_than(0));
  o.kinematic_max_timestep = r.get<int64_t>("kinematic_max_timestep", o.kinematic_max_timestep,
                                           "diffusion steps t >= this leave the kinematic terms out (1000: every step counts)",
                                           Bounds::in_range(1, kTrainingSteps));
  o.contact_height = r.get<double>("contact_height", o.contact_height, "metres: a foot this close to the floor may be in contact", Bounds::greater_than(0));
  o.contact_speed = r.get<double>("contact_speed", o.contact_speed, "m/s: a low foot slower than this is in contact", Bounds::greater_than(0));
  o.distance_threshold = r.get<double>("distance_threshold", o.distance_threshold, "metres: distance-map pairs closer than this in the ground truth count", Bounds::greater_than(0));
  o.fps = r.get<double>("fps", o.fps, "frame rate of the motion", Bounds::greater_than(0));
  o.seam_velocity = r.get<double>("seam_velocity", o.seam_velocity,
                                  "weight of the velocity continuity across the memory/window seam (autoregressive training)", weight);
  o.timestep_weighting = r.choice("timestep_weighting", o.timestep_weighting, {"uniform", "min_snr", "snr_plus_one"},
                                  "how the representation term weighs a sample's diffusion step: alike, by min(SNR, min_snr_gamma) normalised to mean 1, "
                                  "or by SNR + 1 (for a v model, the plain MSE on v)");
  o.min_snr_gamma = r.get<double>("min_snr_gamma", o.min_snr_gamma, "the cap of the min_snr weighting", Bounds::greater_than(0));
  return o;
}

LossTerms diffusion_losses(const at::Tensor& pred, const at::Tensor& target, const at::Tensor& mean, const at::Tensor& std,
                           const at::Tensor& frame_valid, const LossOptions& o, const at::Tensor& timesteps) {
  if (timesteps.defined() && (timesteps.dim() != 1 || timesteps.size(0) != pred.size(0))) {
    throw DataError("losses: timesteps must be [B], one per sample");
  }
  if (pred.sizes() != target.sizes() || pred.dim() != 4 || pred.size(3) != motion::kFeatures) {
    throw DataError("losses: prediction and target must both be [B, T, P, " + std::to_string(motion::kFeatures) + "]");
  }
  const int64_t B = pred.size(0), T = pred.size(1), P = pred.size(2);
  const at::Tensor valid = frame_valid.defined() ? frame_valid : at::ones({B, T}, at::kBool);
  const at::Tensor v4 = valid.view({B, T, 1, 1});
  LossTerms out;
  at::Tensor squared = (pred - target).square();
  if (o.timestep_weighting != "uniform" && timesteps.defined()) squared = squared * timestep_weights(timesteps, o).to(pred.scalar_type()).view({B, 1, 1, 1});
  set_masked_mean(out, "repr", squared, v4);

  const at::Tensor pred_raw = pred * std + mean, target_raw = target * std + mean;
  set_masked_mean(out, "root_orientation", (motion::root_6d(pred_raw) - motion::root_6d(target_raw)).square(), v4);

  const at::Tensor kvalid = kinematic_valid(valid, timesteps, o);
  const at::Tensor jp = motion::forward_kinematics(pred_raw).positions;  // [B, T, P, 55, 3]
  at::Tensor jt;
  {
    at::NoGradGuard no_grad;
    jt = motion::forward_kinematics(target_raw).positions;
  }
  const at::Tensor v5 = kvalid.view({B, T, 1, 1, 1});
  set_masked_mean(out, "joints", (jp - jt).square(), v5);

  if (T >= 2) {
    const at::Tensor pair_valid = (kvalid.narrow(1, 1, T - 1) & kvalid.narrow(1, 0, T - 1)).view({B, T - 1, 1, 1, 1});
    const at::Tensor vp = jp.narrow(1, 1, T - 1) - jp.narrow(1, 0, T - 1);
    const at::Tensor vt = jt.narrow(1, 1, T - 1) - jt.narrow(1, 0, T - 1);
    set_masked_mean(out, "velocity", (vp - vt).square(), pair_valid);
    // Contact from the ground truth: a foot joint low (both frames) and slow.
    const at::Tensor feet = at::tensor(std::vector<int64_t>(std::begin(kFeet), std::end(kFeet)), at::kLong);
    const at::Tensor ft = jt.index_select(3, feet), fvt = vt.index_select(3, feet), fvp = vp.index_select(3, feet);  // [B, T(-1), P, 4, 3]
    const at::Tensor low = (ft.select(-1, 1) < o.contact_height);
    const at::Tensor slow = fvt.norm(2, -1) * o.fps < o.contact_speed;
    const at::Tensor contact = (low.narrow(1, 1, T - 1) & low.narrow(1, 0, T - 1) & slow).unsqueeze(-1) &
                               pair_valid.view({B, T - 1, 1, 1, 1});
    set_masked_mean(out, "foot_contact", fvp.square(), contact);
  } else {
    for (const char* name : {"velocity", "foot_contact"}) {
      out.terms[name] = at::zeros({}, pred.options());
      out.counts[name] = at::zeros({}, at::kFloat);
    }
  }

  // Distances between the joints of every pair of different people, where they are close.
  const at::Tensor pair_frames = kvalid.reshape({B * T, 1, 1});
  at::Tensor numerator = at::zeros({}, pred.options()), count = at::zeros({}, pred.options());
  at::Tensor affinity = at::zeros({}, pred.options()), affinity_count = at::zeros({}, pred.options());
  for (int64_t a = 0; a < P; ++a) {
    for (int64_t b = a + 1; b < P; ++b) {
      // sqrt(|d|^2 + eps): finite gradients where two joints touch (cdist's are not at 0).
      auto distances = [](const at::Tensor& u, const at::Tensor& w) {
        return (u.unsqueeze(-2) - w.unsqueeze(-3)).square().sum(-1).add(1e-8).sqrt();  // [B*T, 55, 55]
      };
      const at::Tensor dp = distances(jp.select(2, a).flatten(0, 1), jp.select(2, b).flatten(0, 1));
      at::Tensor dt;
      {
        at::NoGradGuard no_grad;
        dt = distances(jt.select(2, a).flatten(0, 1), jt.select(2, b).flatten(0, 1));
      }
      const at::Tensor close = (dt < o.distance_threshold) & pair_frames;
      const at::Tensor m = close.to(pred.scalar_type());
      numerator = numerator + ((dp - dt).square() * m).sum();
      count = count + m.sum();
      const at::Tensor touching = ((dt < o.joint_affinity_threshold) & pair_frames).to(pred.scalar_type());
      affinity = affinity + (dp.square() * touching).sum();
      affinity_count = affinity_count + touching.sum();
    }
  }
  out.terms["distance_map"] = numerator / count.clamp_min(1.0);
  out.counts["distance_map"] = count.detach().to(at::kFloat);
  out.terms["joint_affinity"] = affinity / affinity_count.clamp_min(1.0);
  out.counts["joint_affinity"] = affinity_count.detach().to(at::kFloat);
  out.total = weighted_total(out.terms, o);
  return out;
}

void add_seam_velocity_loss(LossTerms& terms, const at::Tensor& pred, const at::Tensor& target, const at::Tensor& previous,
                            const at::Tensor& previous_valid, const at::Tensor& first_valid, const at::Tensor& mean, const at::Tensor& std,
                            const LossOptions& o, const at::Tensor& timesteps) {
  const at::Tensor jp = motion::forward_kinematics(pred.select(1, 0) * std + mean).positions;  // [B, P, 55, 3]
  at::Tensor jt, jm;
  {
    at::NoGradGuard no_grad;
    jt = motion::forward_kinematics(target.select(1, 0) * std + mean).positions;
    jm = motion::forward_kinematics(previous * std + mean).positions;
  }
  const at::Tensor both = kinematic_valid(previous_valid & first_valid, timesteps, o).view({-1, 1, 1, 1});
  set_masked_mean(terms, "seam_velocity", ((jp - jm) - (jt - jm)).square(), both);
  terms.total = terms.total + o.seam_velocity * terms.terms.at("seam_velocity");
}

void rescale_to_whole(LossTerms& part, const std::map<std::string, at::Tensor>& whole_counts, const LossOptions& o) {
  for (auto& [name, value] : part.terms) {
    const auto whole = whole_counts.find(name);
    if (whole == whole_counts.end()) throw DataError("losses: the whole batch has no count of the term \"" + name + "\"");
    // mean * max(count, 1) is the part's sum (0 where count is 0).
    const at::Tensor factor = part.counts.at(name).clamp_min(1.0) / whole->second.clamp_min(1.0);
    value = value * factor.to(value.scalar_type());
  }
  part.total = weighted_total(part.terms, o);
}

}  // namespace interact2ar::diffusion
