#include "interact2ar/synth/plausibility.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::synth {

namespace {

constexpr int64_t kJ = motion::kJoints;
constexpr int64_t kAnkles[2] = {7, 8}, kFeet[4] = {7, 8, 10, 11}, kKnees[2] = {4, 5};

// Flat views: positions [T][P][55][3], angles [T][P][55], knee_x [T][P][2] (the flexion
// component of the knee's axis-angle: positive bends the shin backwards).
struct Measures {
  int64_t T = 0, P = 0;
  std::vector<double> positions, angles, knee_x;
  double p(int64_t t, int64_t q, int64_t j, int c) const { return positions[static_cast<size_t>(((t * P + q) * kJ + j) * 3 + c)]; }
};

double standing_ankle_height() {
  const motion::Skeleton& s = motion::smplx_skeleton();
  const at::Tensor rest = s.rest.to(at::kDouble).contiguous();
  const double* r = rest.data_ptr<double>();
  double lowest = 1e9;
  for (int64_t j : kFeet) lowest = std::min(lowest, r[3 * j + 1]);
  return r[3 * 7 + 1] - lowest;
}

PlausibilityReport measure(const Measures& m, double fps) {
  PlausibilityReport r;
  r.frames = m.T;
  r.min_foot_height = 1e9;
  r.min_pelvis_distance = m.P >= 2 ? 1e9 : 0.0;
  const double ankle_height = standing_ankle_height();
  const double contact_height = PlausibilityLimits{}.contact_height;
  double slide_sum = 0;
  for (int64_t t = 0; t < m.T; ++t) {
    for (int64_t q = 0; q < m.P; ++q) {
      for (int64_t j : kFeet) r.min_foot_height = std::min(r.min_foot_height, m.p(t, q, j, 1));
      if (t > 0) {
        for (int64_t a : kAnkles) {
          if (m.p(t, q, a, 1) < ankle_height + contact_height && m.p(t - 1, q, a, 1) < ankle_height + contact_height) {
            const double speed = std::hypot(m.p(t, q, a, 0) - m.p(t - 1, q, a, 0), m.p(t, q, a, 2) - m.p(t - 1, q, a, 2)) * fps;
            ++r.contact_frames;
            slide_sum += speed;
            r.contact_speed_max = std::max(r.contact_speed_max, speed);
          }
        }
        for (int64_t j = 0; j < kJ; ++j) {
          double v2 = 0, a2 = 0;
          for (int c = 0; c < 3; ++c) {
            const double v = (m.p(t, q, j, c) - m.p(t - 1, q, j, c)) * fps;
            v2 += v * v;
            if (t > 1) {
              const double acc = (m.p(t, q, j, c) - 2 * m.p(t - 1, q, j, c) + m.p(t - 2, q, j, c)) * fps * fps;
              a2 += acc * acc;
            }
          }
          // Fingertips ride on the wrist's rotation: their limits are 1.5x the body's, so
          // both are reported as the body-equivalent figure.
          const double scale = j >= 25 ? 1.0 / 1.5 : 1.0;
          r.max_joint_speed = std::max(r.max_joint_speed, std::sqrt(v2) * scale);
          r.max_joint_acceleration = std::max(r.max_joint_acceleration, std::sqrt(a2) * scale);
        }
      }
      const std::vector<double>& limits = joint_angle_limits();
      for (int64_t j = 1; j < kJ; ++j) {
        const double excess = m.angles[static_cast<size_t>((t * m.P + q) * kJ + j)] - limits[static_cast<size_t>(j)];
        if (excess > r.joint_limit_excess) {
          r.joint_limit_excess = excess;
          r.joint_limit_joint = motion::smplx_skeleton().joint_names[static_cast<size_t>(j)];
        }
      }
      for (int k = 0; k < 2; ++k) {
        // A knee bending forwards (hyperextension) beyond 0.1 rad counts as a limit violation.
        const double excess = -m.knee_x[static_cast<size_t>((t * m.P + q) * 2 + k)] - 0.1;
        if (excess > r.joint_limit_excess) {
          r.joint_limit_excess = excess;
          r.joint_limit_joint = motion::smplx_skeleton().joint_names[static_cast<size_t>(kKnees[k])] + " (hyperextended)";
        }
      }
    }
    for (int64_t q = 0; q < m.P; ++q) {
      for (int64_t o = q + 1; o < m.P; ++o) {
        r.min_pelvis_distance = std::min(r.min_pelvis_distance, std::hypot(m.p(t, q, 0, 0) - m.p(t, o, 0, 0), m.p(t, q, 0, 2) - m.p(t, o, 0, 2)));
      }
    }
  }
  if (m.T == 0) r.min_foot_height = 0;
  r.contact_speed_mean = r.contact_frames > 0 ? slide_sum / static_cast<double>(r.contact_frames) : 0.0;
  return r;
}

std::string fixed(double v, int digits = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

const std::vector<double>& joint_angle_limits() {
  // Generous human ranges for the rotation angle of each local joint (rad), SMPL-X order. The
  // shoulders are measured from the T-pose, so arms at the sides already use 1.25 rad.
  static const std::vector<double> limits = [] {
    std::vector<double> l(static_cast<size_t>(kJ), 1.9);  // fingers (thumb included)
    const std::pair<int, double> body[] = {
        {0, 1e9}, {1, 2.4}, {2, 2.4}, {3, 0.8}, {4, 2.6}, {5, 2.6}, {6, 0.8}, {7, 1.0}, {8, 1.0}, {9, 0.8},
        {10, 0.8}, {11, 0.8}, {12, 1.0}, {13, 0.7}, {14, 0.7}, {15, 1.0}, {16, 2.8}, {17, 2.8}, {18, 2.9},
        {19, 2.9}, {20, 1.6}, {21, 1.6}, {22, 0.5}, {23, 0.5}, {24, 0.5}};
    for (const auto& [j, v] : body) l[static_cast<size_t>(j)] = v;
    return l;
  }();
  return limits;
}

std::vector<std::string> PlausibilityReport::violations(const PlausibilityLimits& l, double min_pelvis) const {
  std::vector<std::string> v;
  if (min_foot_height < -l.floor_penetration) v.push_back("a foot is " + fixed(-min_foot_height) + " m below the floor");
  if (contact_speed_mean > l.contact_speed_mean) v.push_back("feet slide " + fixed(contact_speed_mean) + " m/s on average while in contact");
  if (contact_speed_max > l.contact_speed_max) v.push_back("a planted foot slides at " + fixed(contact_speed_max) + " m/s");
  if (min_pelvis > 0 && min_pelvis_distance < min_pelvis) {
    v.push_back("pelvises come within " + fixed(min_pelvis_distance) + " m (minimum " + fixed(min_pelvis) + ")");
  }
  if (max_joint_speed > l.max_joint_speed) v.push_back("a joint moves at " + fixed(max_joint_speed, 2) + " m/s");
  if (max_joint_acceleration > l.max_joint_acceleration) v.push_back("a joint accelerates at " + fixed(max_joint_acceleration, 1) + " m/s^2");
  if (joint_limit_excess > l.joint_limit_tolerance) v.push_back(joint_limit_joint + " exceeds its limit by " + fixed(joint_limit_excess) + " rad");
  return v;
}

nlohmann::json PlausibilityReport::to_json() const {
  return {{"frames", frames},
          {"min_foot_height_m", min_foot_height},
          {"contact_frames", contact_frames},
          {"contact_speed_mean_mps", contact_speed_mean},
          {"contact_speed_max_mps", contact_speed_max},
          {"min_pelvis_distance_m", min_pelvis_distance},
          {"max_joint_speed_mps", max_joint_speed},
          {"max_joint_acceleration_mps2", max_joint_acceleration},
          {"joint_limit_excess_rad", joint_limit_excess},
          {"joint_limit_joint", joint_limit_joint}};
}

PlausibilityReport measure_plausibility(const Rig& rig, const std::vector<std::vector<Pose>>& people, double fps) {
  Measures m;
  m.P = static_cast<int64_t>(people.size());
  m.T = people.empty() ? 0 : static_cast<int64_t>(people.front().size());
  for (const auto& p : people) {
    if (static_cast<int64_t>(p.size()) != m.T) throw DataError("plausibility: people have different numbers of frames");
  }
  m.positions.resize(static_cast<size_t>(m.T * m.P * kJ * 3));
  m.angles.resize(static_cast<size_t>(m.T * m.P * kJ));
  m.knee_x.resize(static_cast<size_t>(m.T * m.P * 2));
  for (int64_t t = 0; t < m.T; ++t) {
    for (int64_t q = 0; q < m.P; ++q) {
      const Pose& pose = people[static_cast<size_t>(q)][static_cast<size_t>(t)];
      const WorldPose w = rig.forward(pose);
      for (int64_t j = 0; j < kJ; ++j) {
        const Vec3& x = w.position[static_cast<size_t>(j)];
        double* dst = &m.positions[static_cast<size_t>(((t * m.P + q) * kJ + j) * 3)];
        dst[0] = x.x;
        dst[1] = x.y;
        dst[2] = x.z;
        m.angles[static_cast<size_t>((t * m.P + q) * kJ + j)] = pose.local[static_cast<size_t>(j)].axis_angle().norm();
      }
      for (int k = 0; k < 2; ++k) m.knee_x[static_cast<size_t>((t * m.P + q) * 2 + k)] = pose.local[static_cast<size_t>(kKnees[k])].axis_angle().x;
    }
  }
  return measure(m, fps);
}

PlausibilityReport measure_plausibility(const at::Tensor& motion, double fps) {
  if (motion.dim() != 3 || motion.size(-1) != motion::kFeatures) throw DataError("plausibility: expected a motion [T, P, " + std::to_string(motion::kFeatures) + "]");
  const at::Tensor x = motion.to(at::kDouble);
  Measures m;
  m.T = x.size(0);
  m.P = x.size(1);
  const at::Tensor local = motion::local_rotations(x);  // [T, P, 55, 3, 3]
  const at::Tensor positions = motion::forward_kinematics(x).positions.contiguous();
  const at::Tensor aa = motion::matrix_to_axis_angle(local).contiguous();  // [T, P, 55, 3]
  m.positions.assign(positions.data_ptr<double>(), positions.data_ptr<double>() + positions.numel());
  const at::Tensor angles = aa.norm(2, -1).contiguous();
  m.angles.assign(angles.data_ptr<double>(), angles.data_ptr<double>() + angles.numel());
  const at::Tensor knees = aa.index_select(2, at::tensor({kKnees[0], kKnees[1]}, at::kLong)).select(-1, 0).contiguous();
  m.knee_x.assign(knees.data_ptr<double>(), knees.data_ptr<double>() + knees.numel());
  return measure(m, fps);
}

}  // namespace interact2ar::synth
