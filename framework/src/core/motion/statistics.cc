#include "interact2ar/motion/statistics.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>

#include "interact2ar/errors.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::motion {

namespace {

double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }

// The deepest capsule overlap (m, 0 when apart) between persons p and q on one frame; pos points
// at that frame's [P, 55, 3] doubles.
double capsule_overlap(const double* pos, int64_t p, int64_t q) {
  double deepest = 0;
  for (const BodyCapsule& a : body_capsules()) {
    const double* a0 = pos + (p * kJoints + a.parent) * 3;
    const double* a1 = pos + (p * kJoints + a.joint) * 3;
    for (const BodyCapsule& b : body_capsules()) {
      const double* b0 = pos + (q * kJoints + b.parent) * 3;
      const double* b1 = pos + (q * kJoints + b.joint) * 3;
      deepest = std::max(deepest, a.radius + b.radius - segment_distance(a0, a1, b0, b1));
    }
  }
  return deepest;
}

double mean_person_penetration(const at::Tensor& positions) {
  const int64_t T = positions.size(0), P = positions.size(1);
  const at::Tensor p = positions.contiguous();
  const double* data = p.data_ptr<double>();
  // Each body inside a sphere about its pelvis (its farthest body joint, plus the widest
  // capsule): two people whose spheres do not meet cannot overlap, and most frames skip the
  // capsule pairs.
  double widest = 0;
  for (const BodyCapsule& c : body_capsules()) widest = std::max(widest, c.radius);
  const at::Tensor body = p.narrow(2, 0, 22);
  const at::Tensor centre = body.select(2, 0).contiguous();                                               // [T, P, 3]
  const at::Tensor reach = std::get<0>((body - centre.unsqueeze(2)).norm(2, -1).max(-1)).add(widest).contiguous();  // [T, P]
  const auto C = centre.accessor<double, 3>();
  const auto R = reach.accessor<double, 2>();
  double sum = 0;
  for (int64_t t = 0; t < T; ++t) {
    double deepest = 0;
    for (int64_t a = 0; a < P; ++a)
      for (int64_t b = a + 1; b < P; ++b) {
        const double dx = C[t][a][0] - C[t][b][0], dy = C[t][a][1] - C[t][b][1], dz = C[t][a][2] - C[t][b][2];
        if (std::sqrt(dx * dx + dy * dy + dz * dz) > R[t][a] + R[t][b]) continue;
        deepest = std::max(deepest, capsule_overlap(data + t * P * kJoints * 3, a, b));
      }
    sum += deepest;
  }
  return sum / static_cast<double>(T);
}

double closest_approach(const at::Tensor& positions) { return closest_distance_per_frame(positions).min().item<double>(); }

}  // namespace

at::Tensor closest_distance_per_frame(const at::Tensor& positions) {
  const int64_t P = positions.size(1);
  at::Tensor closest = at::full({positions.size(0)}, INFINITY, positions.options());
  for (int64_t a = 0; a < P; ++a)
    for (int64_t b = a + 1; b < P; ++b) closest = at::minimum(closest, at::cdist(positions.select(1, a), positions.select(1, b)).amin({1, 2}));
  return closest;
}

const std::vector<BodyCapsule>& body_capsules() {
  // SMPL-X body joints: 0 pelvis, 1/2 hips, 3/6/9 spine, 4/5 knees, 7/8 ankles, 10/11 feet,
  // 12 neck, 13/14 collars, 15 head, 16/17 shoulders, 18/19 elbows, 20/21 wrists.
  static const std::vector<BodyCapsule> capsules = {
      {0, 1, 0.09},   {0, 2, 0.09},   {0, 3, 0.12},   {1, 4, 0.07},   {2, 5, 0.07},   {3, 6, 0.12},   {4, 7, 0.05},
      {5, 8, 0.05},   {6, 9, 0.12},   {7, 10, 0.04},  {8, 11, 0.04},  {9, 12, 0.06},  {9, 13, 0.06},  {9, 14, 0.06},
      {12, 15, 0.09}, {13, 16, 0.05}, {14, 17, 0.05}, {16, 18, 0.045}, {17, 19, 0.045}, {18, 20, 0.035}, {19, 21, 0.035}};
  return capsules;
}

double segment_distance(const double* a0, const double* a1, const double* b0, const double* b1) {
  // Closest points a0 + s d1 and b0 + t d2 (s, t in [0, 1]): minimise over s with t the best for
  // it, then clamp t and redo s, which is exact for segments.
  const double d1[3] = {a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2]};
  const double d2[3] = {b1[0] - b0[0], b1[1] - b0[1], b1[2] - b0[2]};
  const double r[3] = {a0[0] - b0[0], a0[1] - b0[1], a0[2] - b0[2]};
  const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
  constexpr double kDegenerate = 1e-18;  // a segment shorter than a nanometre is a point
  double s = 0, t = 0;
  if (a <= kDegenerate && e <= kDegenerate) {
    s = t = 0;
  } else if (a <= kDegenerate) {
    t = clamp01(f / e);
  } else {
    const double c = dot(d1, r);
    if (e <= kDegenerate) {
      s = clamp01(-c / a);
    } else {
      const double b = dot(d1, d2), denominator = a * e - b * b;
      s = denominator > kDegenerate ? clamp01((b * f - c * e) / denominator) : 0.0;  // parallel: any s, take 0
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = clamp01(-c / a);
      } else if (t > 1) {
        t = 1;
        s = clamp01((b - c) / a);
      }
    }
  }
  double d = 0;
  for (int i = 0; i < 3; ++i) {
    const double x = a0[i] + s * d1[i] - (b0[i] + t * d2[i]);
    d += x * x;
  }
  return std::sqrt(d);
}

MotionStatistics motion_statistics(const at::Tensor& positions, double fps, const ContactOptions& contacts) {
  if (!positions.defined() || positions.dim() != 4 || positions.size(2) != kJoints || positions.size(3) != 3 || positions.size(0) < 4) {
    throw DataError("motion_statistics: expected joint positions [T >= 4, P, 55, 3]");
  }
  const at::Tensor p = positions.to(at::kDouble);
  const int64_t T = p.size(0), P = p.size(1);
  MotionStatistics s;
  const at::Tensor velocity = p.narrow(0, 1, T - 1) - p.narrow(0, 0, T - 1);
  s.mean_speed = velocity.norm(2, -1).mean().item<double>() * fps;
  const at::Tensor acceleration = velocity.narrow(0, 1, T - 2) - velocity.narrow(0, 0, T - 2);
  s.mean_acceleration = acceleration.norm(2, -1).mean().item<double>() * fps * fps;
  s.mean_jerk = (acceleration.narrow(0, 1, T - 3) - acceleration.narrow(0, 0, T - 3)).norm(2, -1).mean().item<double>() * fps * fps * fps;
  const at::Tensor jerk = frame_jerk(p, fps).flatten();
  s.jerk_median = at::quantile(jerk, 0.5).item<double>();
  s.jerk_p95 = at::quantile(jerk, 0.95).item<double>();
  s.foot_skating = measure_quality(p, detect_foot_contacts(p, fps, contacts), fps, contacts.floor_height).foot_skating;
  const at::Tensor lowest = std::get<0>(p.select(-1, 1).min(-1));  // [T, P]
  s.floor_penetration = (contacts.floor_height - lowest).clamp_min(0).mean().item<double>();
  if (P >= 2) {
    s.person_penetration = mean_person_penetration(p);
    s.closest_approach = closest_approach(p);
  }
  return s;
}

const std::vector<std::string>& statistics_keys() {
  static const std::vector<std::string> keys = {"mean_speed_m_per_s",  "mean_acceleration_m_per_s2", "mean_jerk_m_per_s3", "jerk_median_m_per_s3",
                                                "jerk_p95_m_per_s3",   "foot_skating_m_per_s",       "floor_penetration_m",
                                                "person_penetration_m", "closest_approach_m"};
  return keys;
}

namespace {

// The fields in statistics_keys() order.
const std::vector<double MotionStatistics::*>& fields() {
  static const std::vector<double MotionStatistics::*> f = {&MotionStatistics::mean_speed,   &MotionStatistics::mean_acceleration, &MotionStatistics::mean_jerk, &MotionStatistics::jerk_median,
          &MotionStatistics::jerk_p95,     &MotionStatistics::foot_skating,      &MotionStatistics::floor_penetration,
          &MotionStatistics::person_penetration, &MotionStatistics::closest_approach};
  return f;
}

}  // namespace

double statistic(const MotionStatistics& s, const std::string& key) {
  const auto& keys = statistics_keys();
  const auto it = std::find(keys.begin(), keys.end(), key);
  if (it == keys.end()) throw ConfigError("no motion statistic named \"" + key + "\"");
  return s.*fields()[static_cast<size_t>(it - keys.begin())];
}

nlohmann::json MotionStatistics::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  const auto& f = fields();
  for (size_t i = 0; i < f.size(); ++i) j[statistics_keys()[i]] = this->*f[i];
  return j;
}

MotionStatistics MotionStatistics::from_json(const nlohmann::json& j) {
  MotionStatistics s;
  const auto& f = fields();
  for (size_t i = 0; i < f.size(); ++i) s.*f[i] = j.at(statistics_keys()[i]).get<double>();
  return s;
}

void StatisticsMean::add(const MotionStatistics& s) {
  for (auto f : fields()) sum_.*f += s.*f;
  ++count_;
}

MotionStatistics StatisticsMean::mean() const {
  MotionStatistics m;
  if (count_ == 0) return m;
  for (auto f : fields()) m.*f = sum_.*f / static_cast<double>(count_);
  return m;
}

}  // namespace interact2ar::motion
