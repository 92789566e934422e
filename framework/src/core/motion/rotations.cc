#include "interact2ar/motion/rotations.h"

#include <ATen/ATen.h>

#include <cctype>

#include "interact2ar/errors.h"

namespace interact2ar::motion {

namespace {

// Below this angle (radians) the series expansions replace the exact expressions.
constexpr double kSmallAngle = 1e-4;

at::Tensor entry(const at::Tensor& m, int64_t row, int64_t col) { return m.select(-2, row).select(-1, col); }

// [..., 3] -> [..., 3, 3] cross-product matrix.
at::Tensor skew(const at::Tensor& v) {
  const at::Tensor x = v.select(-1, 0), y = v.select(-1, 1), z = v.select(-1, 2);
  const at::Tensor o = at::zeros_like(x);
  return at::stack({o, -z, y, z, o, -x, -y, x, o}, -1).unflatten(-1, {3, 3});
}

at::Tensor normalize(const at::Tensor& v) {
  return v / v.norm(2, -1, true).clamp_min(1e-12);
}

std::vector<int> parse_order(const std::string& order) {
  std::vector<int> axes;
  for (char c : order) {
    const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (u < 'X' || u > 'Z') break;
    axes.push_back(u - 'X');
  }
  if (axes.size() != 3 || order.size() != 3 || axes[0] == axes[1] || axes[1] == axes[2] || axes[0] == axes[2]) {
    throw DataError("Euler order '" + order + "' is not a permutation of XYZ");
  }
  return axes;
}

}  // namespace

at::Tensor axis_rotation(int axis, const at::Tensor& angle) {
  const at::Tensor c = angle.cos(), s = angle.sin(), one = at::ones_like(angle), o = at::zeros_like(angle);
  std::vector<at::Tensor> e;
  switch (axis) {
    case 0: e = {one, o, o, o, c, -s, o, s, c}; break;
    case 1: e = {c, o, s, o, one, o, -s, o, c}; break;
    case 2: e = {c, -s, o, s, c, o, o, o, one}; break;
    default: throw DataError("rotation axis must be 0, 1 or 2");
  }
  return at::stack(e, -1).unflatten(-1, {3, 3});
}

at::Tensor axis_angle_to_matrix(const at::Tensor& aa) {
  const at::Tensor theta2 = (aa * aa).sum(-1, true);                 // [..., 1]
  const at::Tensor small = theta2 < kSmallAngle * kSmallAngle;
  const at::Tensor theta = at::where(small, at::ones_like(theta2), theta2).sqrt();
  // A = sin(t)/t, B = (1 - cos t)/t^2 = 0.5 (sin(t/2)/(t/2))^2: the half-angle form has no
  // cancellation, so B is accurate in float even for small t.
  const at::Tensor half_sinc = (theta * 0.5).sin() / (theta * 0.5);
  const at::Tensor A = at::where(small, 1.0 - theta2 / 6.0, theta.sin() / theta);
  const at::Tensor B = at::where(small, 0.5 - theta2 / 24.0, 0.5 * half_sinc * half_sinc);
  const at::Tensor K = skew(aa);
  const at::Tensor eye = at::eye(3, aa.options()).expand(K.sizes());
  return eye + A.unsqueeze(-1) * K + B.unsqueeze(-1) * at::matmul(K, K);
}

at::Tensor matrix_to_quaternion(const at::Tensor& m) {
  const at::Tensor m00 = entry(m, 0, 0), m01 = entry(m, 0, 1), m02 = entry(m, 0, 2);
  const at::Tensor m10 = entry(m, 1, 0), m11 = entry(m, 1, 1), m12 = entry(m, 1, 2);
  const at::Tensor m20 = entry(m, 2, 0), m21 = entry(m, 2, 1), m22 = entry(m, 2, 2);
  // Four algebraically equal solutions, each well-conditioned when its t is large (Shepperd):
  // pick the one with the largest t per element.
  const at::Tensor t = at::stack({1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22,
                                  1 - m00 - m11 + m22}, -1);                          // [..., 4]
  const at::Tensor candidates = at::stack({
      at::stack({t.select(-1, 0), m21 - m12, m02 - m20, m10 - m01}, -1),
      at::stack({m21 - m12, t.select(-1, 1), m01 + m10, m02 + m20}, -1),
      at::stack({m02 - m20, m01 + m10, t.select(-1, 2), m12 + m21}, -1),
      at::stack({m10 - m01, m02 + m20, m12 + m21, t.select(-1, 3)}, -1)}, -2);       // [..., 4, 4]
  const at::Tensor scaled = candidates / (2 * t.clamp_min(1e-12).sqrt()).unsqueeze(-1);
  const at::Tensor best = t.argmax(-1, true);                                         // [..., 1]
  std::vector<int64_t> gather_shape = scaled.sizes().vec();
  gather_shape[gather_shape.size() - 2] = 1;                                          // [..., 1, 4]
  at::Tensor q = scaled.gather(-2, best.unsqueeze(-1).expand(gather_shape)).squeeze(-2);
  q = normalize(q);
  return at::where(q.select(-1, 0).unsqueeze(-1) < 0, -q, q);
}

at::Tensor quaternion_to_matrix(const at::Tensor& quaternion) {
  const at::Tensor q = normalize(quaternion);
  const at::Tensor w = q.select(-1, 0), x = q.select(-1, 1), y = q.select(-1, 2), z = q.select(-1, 3);
  return at::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                    2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                    2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}, -1)
      .unflatten(-1, {3, 3});
}

at::Tensor axis_angle_to_quaternion(const at::Tensor& aa) {
  const at::Tensor theta2 = (aa * aa).sum(-1, true);
  const at::Tensor small = theta2 < kSmallAngle * kSmallAngle;
  const at::Tensor theta = at::where(small, at::ones_like(theta2), theta2).sqrt();
  const at::Tensor factor = at::where(small, 0.5 - theta2 / 48.0, (theta * 0.5).sin() / theta);
  const at::Tensor w = at::where(small, 1.0 - theta2 / 8.0, (theta * 0.5).cos());
  return at::cat({w, aa * factor}, -1);
}

at::Tensor quaternion_to_axis_angle(const at::Tensor& quaternion) {
  at::Tensor q = normalize(quaternion);
  q = at::where(q.select(-1, 0).unsqueeze(-1) < 0, -q, q);  // the shorter way round: angle <= pi
  const at::Tensor w = q.narrow(-1, 0, 1), v = q.narrow(-1, 1, 3);
  const at::Tensor n2 = (v * v).sum(-1, true);
  const at::Tensor small = n2 < kSmallAngle * kSmallAngle;
  const at::Tensor n = at::where(small, at::ones_like(n2), n2).sqrt();
  // angle / |v| = 2 atan2(|v|, w) / |v|  ~  2/w - 2|v|^2 / (3 w^3)  for small |v| (then w ~ 1).
  const at::Tensor w_safe = w.clamp_min(1e-6);
  const at::Tensor factor =
      at::where(small, 2.0 / w_safe - 2.0 * n2 / (3.0 * w_safe * w_safe * w_safe), 2.0 * at::atan2(n, w) / n);
  return v * factor;
}

at::Tensor matrix_to_axis_angle(const at::Tensor& m) { return quaternion_to_axis_angle(matrix_to_quaternion(m)); }

at::Tensor matrix_to_rot6d(const at::Tensor& m) {
  return at::cat({m.select(-1, 0), m.select(-1, 1)}, -1);
}

at::Tensor rot6d_to_matrix(const at::Tensor& r) {
  const at::Tensor a1 = r.narrow(-1, 0, 3), a2 = r.narrow(-1, 3, 3);
  const at::Tensor b1 = normalize(a1);
  const at::Tensor b2 = normalize(a2 - (b1 * a2).sum(-1, true) * b1);
  const at::Tensor b3 = at::cross(b1, b2, -1);
  return at::stack({b1, b2, b3}, -1);
}

at::Tensor axis_angle_to_rot6d(const at::Tensor& aa) { return matrix_to_rot6d(axis_angle_to_matrix(aa)); }
at::Tensor rot6d_to_axis_angle(const at::Tensor& r) { return matrix_to_axis_angle(rot6d_to_matrix(r)); }

at::Tensor euler_to_matrix(const at::Tensor& angles, const std::string& order) {
  const std::vector<int> axes = parse_order(order);
  if (angles.size(-1) != 3) throw DataError("Euler angles must have 3 values in the last dimension");
  return at::matmul(at::matmul(axis_rotation(axes[0], angles.select(-1, 0)), axis_rotation(axes[1], angles.select(-1, 1))),
                    axis_rotation(axes[2], angles.select(-1, 2)));
}

at::Tensor matrix_to_euler(const at::Tensor& m, const std::string& order) {
  const std::vector<int> axes = parse_order(order);
  const int i = axes[0], j = axes[1], k = axes[2];
  // +1 for the cyclic orders (XYZ, YZX, ZXY), -1 for the others.
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  // R = R_i(a) R_j(b) R_k(c):  sin b = sign R[i][k];  tan a = -sign R[j][k] / R[k][k];
  // tan c = -sign R[i][j] / R[i][i].
  const at::Tensor sb = (sign * entry(m, i, k)).clamp(-1.0, 1.0);
  const at::Tensor b = sb.asin();
  const at::Tensor a = at::atan2(-sign * entry(m, j, k), entry(m, k, k));
  const at::Tensor c = at::atan2(-sign * entry(m, i, j), entry(m, i, i));
  // Gimbal lock (cos b ~ 0): only a +- c is determined; take c = 0 and read a from R_j-row terms.
  const at::Tensor locked = sb.abs() > 1.0 - 1e-7;
  const at::Tensor a_locked = at::atan2(sign * entry(m, k, j), entry(m, j, j));
  return at::stack({at::where(locked, a_locked, a), b, at::where(locked, at::zeros_like(c), c)}, -1);
}

}  // namespace interact2ar::motion
