#include "interact2ar/motion/quality.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <vector>

#include "interact2ar/errors.h"

namespace interact2ar::motion {

namespace {

void check_positions(const at::Tensor& positions, const char* what) {
  if (!positions.defined() || positions.dim() != 4 || positions.size(2) != 55 || positions.size(3) != 3) {
    throw DataError(std::string(what) + ": expected joint positions [T, P, 55, 3]");
  }
}

at::Tensor foot_index() { return at::tensor(std::vector<int64_t>(std::begin(kFootJoints), std::end(kFootJoints)), at::kLong); }

}  // namespace

ContactOptions ContactOptions::read(OptionReader& r) {
  ContactOptions o;
  o.ankle_height = r.get<double>("ankle_height", o.ankle_height, "m above the floor: a lower, slow ankle comes into contact", Bounds::greater_than(0));
  o.toe_height = r.get<double>("toe_height", o.toe_height, "m above the floor: a lower, slow foot joint (toes) comes into contact", Bounds::greater_than(0));
  o.release_margin = r.get<double>("release_margin", o.release_margin,
                                   "m: a joint in contact leaves it only this far above its height threshold (hysteresis)", Bounds::at_least(0));
  o.speed = r.get<double>("speed", o.speed, "m/s: a low foot joint slower than this (or than relative_speed x the pelvis) is in contact",
                          Bounds::greater_than(0));
  o.relative_speed = r.get<double>("relative_speed", o.relative_speed,
                                   "the speed threshold rises to this times the person's horizontal pelvis speed when that is more (0: off)",
                                   Bounds::at_least(0));
  o.min_frames = r.get<int64_t>("min_frames", o.min_frames, "contacts shorter than this many frames are dropped", Bounds::at_least(1));
  o.floor_height = r.get<double>("floor_height", o.floor_height, "m: the floor's height (y)");
  return o;
}

namespace {

// Speeds [T, ...] of points [T, ..., C] by central differences, one-sided at the ends.
at::Tensor point_speed(const at::Tensor& points, double fps) {
  const int64_t T = points.size(0);
  at::Tensor v = at::zeros_like(points);
  if (T >= 2) {
    if (T > 2) v.narrow(0, 1, T - 2).copy_((points.narrow(0, 2, T - 2) - points.narrow(0, 0, T - 2)) * (fps / 2));
    v.select(0, 0).copy_((points.select(0, 1) - points.select(0, 0)) * fps);
    v.select(0, T - 1).copy_((points.select(0, T - 1) - points.select(0, T - 2)) * fps);
  }
  return v.norm(2, -1);
}

// Drops runs of true shorter than `min_frames` from one joint's flags.
void drop_short_runs(std::vector<char>& flags, int64_t min_frames) {
  const int64_t T = static_cast<int64_t>(flags.size());
  for (int64_t t = 0; t < T;) {
    if (!flags[static_cast<size_t>(t)]) {
      ++t;
      continue;
    }
    int64_t end = t;
    while (end < T && flags[static_cast<size_t>(end)]) ++end;
    if (end - t < min_frames) std::fill(flags.begin() + t, flags.begin() + end, 0);
    t = end;
  }
}

}  // namespace

at::Tensor detect_foot_contacts(const at::Tensor& positions, double fps, const ContactOptions& o) {
  check_positions(positions, "detect_foot_contacts");
  const at::Tensor p = positions.to(at::kDouble);
  const at::Tensor feet = p.index_select(2, foot_index());  // [T, P, 4, 3]
  const int64_t T = feet.size(0), P = feet.size(1);
  const at::Tensor speed = point_speed(feet, fps).contiguous();  // [T, P, 4]
  const at::Tensor pelvis = at::stack({p.select(2, 0).select(-1, 0), p.select(2, 0).select(-1, 2)}, -1);  // [T, P, 2]
  const at::Tensor threshold = point_speed(pelvis, fps).mul(o.relative_speed).clamp_min(o.speed).contiguous();  // [T, P]
  const at::Tensor height = feet.select(-1, 1).contiguous();
  const auto h = height.accessor<double, 3>();
  const auto v = speed.accessor<double, 3>();
  const auto limit = threshold.accessor<double, 2>();
  const double enter[4] = {o.ankle_height, o.ankle_height, o.toe_height, o.toe_height};
  at::Tensor contacts = at::zeros({T, P, 4}, at::kBool);
  auto c = contacts.accessor<bool, 3>();
  for (int64_t person = 0; person < P; ++person) {
    for (int64_t j = 0; j < 4; ++j) {
      std::vector<char> flags(static_cast<size_t>(T), 0);
      bool in_contact = false;
      for (int64_t t = 0; t < T; ++t) {
        const double above = h[t][person][j] - o.floor_height;
        const bool slow = v[t][person][j] < limit[t][person];
        in_contact = slow && above < enter[j] + (in_contact ? o.release_margin : 0.0);
        flags[static_cast<size_t>(t)] = in_contact;
      }
      drop_short_runs(flags, o.min_frames);
      for (int64_t t = 0; t < T; ++t) c[t][person][j] = flags[static_cast<size_t>(t)] != 0;
    }
  }
  return contacts;
}

at::Tensor frame_jerk(const at::Tensor& positions, double fps) {
  check_positions(positions, "frame_jerk");
  const int64_t T = positions.size(0);
  if (T < 4) return at::zeros({0, positions.size(1)}, positions.options().dtype(at::kDouble));
  const at::Tensor p = positions.to(at::kDouble);
  const at::Tensor d3 = p.narrow(0, 3, T - 3) - 3 * p.narrow(0, 2, T - 3) + 3 * p.narrow(0, 1, T - 3) - p.narrow(0, 0, T - 3);
  return std::get<0>((d3.abs().sum(-1) * (fps * fps * fps)).max(-1));  // [T-3, P]
}

QualityReport measure_quality(const at::Tensor& positions, const at::Tensor& contacts, double fps, double floor_height) {
  check_positions(positions, "measure_quality");
  const int64_t T = positions.size(0), P = positions.size(1);
  if (!contacts.defined() || contacts.dim() != 3 || contacts.size(0) != T || contacts.size(1) != P || contacts.size(2) != 4) {
    throw DataError("measure_quality: contacts must be [T, P, 4] bool for joint positions of " + std::to_string(T) + " frames and " +
                    std::to_string(P) + " people");
  }
  QualityReport q;
  const at::Tensor feet = positions.index_select(2, foot_index()).to(at::kDouble);
  const at::Tensor c = contacts.to(at::kBool);
  q.contact_fraction = c.to(at::kDouble).mean().item<double>();
  if (T >= 2) {
    // Horizontal speed between frames t and t+1, counted where the joint is in contact on both.
    const at::Tensor step = feet.narrow(0, 1, T - 1) - feet.narrow(0, 0, T - 1);
    const at::Tensor horizontal = at::stack({step.select(-1, 0), step.select(-1, 2)}, -1).norm(2, -1) * fps;  // [T-1, P, 4]
    const at::Tensor both = c.narrow(0, 1, T - 1) & c.narrow(0, 0, T - 1);
    const int64_t n = both.sum().item<int64_t>();
    q.foot_skating = n > 0 ? (horizontal * both.to(at::kDouble)).sum().item<double>() / static_cast<double>(n) : 0.0;
  }
  const at::Tensor depth = (floor_height - feet.select(-1, 1)).clamp_min(0);
  q.penetration_mean = depth.mean().item<double>();
  q.penetration_max = depth.max().item<double>();
  const at::Tensor jerk = frame_jerk(positions, fps);
  q.jerk = jerk.numel() > 0 ? jerk.mean().item<double>() : 0.0;
  return q;
}

double mean_joint_displacement(const at::Tensor& a, const at::Tensor& b) {
  check_positions(a, "mean_joint_displacement");
  check_positions(b, "mean_joint_displacement");
  if (!a.sizes().equals(b.sizes())) throw DataError("mean_joint_displacement: the two motions differ in frames or people");
  return (a.to(at::kDouble) - b.to(at::kDouble)).norm(2, -1).mean().item<double>();
}

nlohmann::json QualityReport::to_json() const {
  return {{"foot_skating_m_per_s", foot_skating},
          {"contact_fraction", contact_fraction},
          {"penetration_mean_m", penetration_mean},
          {"penetration_max_m", penetration_max},
          {"jerk_m_per_s3", jerk}};
}

}  // namespace interact2ar::motion
