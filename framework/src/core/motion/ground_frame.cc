#include "interact2ar/motion/ground_frame.h"

#include <string>

#include <ATen/ATen.h>

#include "interact2ar/errors.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/motion/skeleton.h"

namespace interact2ar::motion {

namespace {

// [K, 3, 3] rotations about +Y by `angle` [K].
at::Tensor about_y(const at::Tensor& angle) { return axis_rotation(1, angle); }

// Turns every person of `motion` [K, T, P, 315] by `turn` [K, 3, 3] about the vertical through
// `pivot` [K, 3] (pelvis positions), after which `shift` [K, 3] is added to the pelvis.
at::Tensor rigid(const at::Tensor& motion, const at::Tensor& turn, const at::Tensor& pivot, const at::Tensor& shift) {
  at::Tensor out = motion.clone();
  const at::Tensor rest0 = smplx_skeleton().rest[0].to(motion.scalar_type());
  at::Tensor r = out.narrow(-1, kTranslationOffset, kTranslationSize);  // [K, T, P, 3]
  const at::Tensor pelvis = r + rest0;
  const at::Tensor p = pivot.view({-1, 1, 1, 3}), s = shift.view({-1, 1, 1, 3});
  const at::Tensor rt = turn.view({-1, 1, 1, 3, 3});
  const at::Tensor turned = at::matmul(rt, (pelvis - p).unsqueeze(-1)).squeeze(-1) + p + s;
  r.copy_(turned - rest0);
  at::Tensor root = out.narrow(-1, kRootOffset, kRootSize);
  root.copy_(matrix_to_rot6d(at::matmul(rt, rot6d_to_matrix(root))));
  return out;
}

void check(const at::Tensor& motion, const GroundFrame& f, const char* what) {
  if (!motion.defined() || motion.dim() != 4 || motion.size(3) != kFeatures) {
    throw DataError(std::string(what) + ": expected motions [K, T, P, " + std::to_string(kFeatures) + "]");
  }
  if (!f.yaw.defined() || f.yaw.dim() != 1 || f.yaw.size(0) != motion.size(0) || !f.origin.defined() ||
      f.origin.dim() != 2 || f.origin.size(0) != motion.size(0) || f.origin.size(1) != 2) {
    throw DataError(std::string(what) + ": the ground frame must hold one yaw and one (x, z) origin per sample");
  }
}

at::Tensor on_floor(const at::Tensor& origin_xz) {  // [K, 2] -> [K, 3] with y = 0
  return at::stack({origin_xz.select(1, 0), at::zeros_like(origin_xz.select(1, 0)), origin_xz.select(1, 1)}, 1);
}

}  // namespace

GroundFrame ground_frame_of(const at::Tensor& frames, int64_t person) {
  if (!frames.defined() || frames.dim() != 3 || frames.size(2) != kFeatures || person < 0 || person >= frames.size(1)) {
    throw DataError("ground_frame_of: expected frames [K, P, " + std::to_string(kFeatures) + "] and a person among them");
  }
  const at::Tensor x = frames.select(1, person);                               // [K, 315]
  const at::Tensor forward = rot6d_to_matrix(root_6d(x)).select(-1, 2);        // [K, 3]: R * (0, 0, 1)
  GroundFrame f;
  f.yaw = at::atan2(forward.select(1, 0), forward.select(1, 2));
  const at::Tensor pelvis = translation(x) + smplx_skeleton().rest[0].to(x.scalar_type());
  f.origin = at::stack({pelvis.select(1, 0), pelvis.select(1, 2)}, 1);
  return f;
}

at::Tensor to_ground_frame(const at::Tensor& motion, const GroundFrame& f) {
  check(motion, f, "to_ground_frame");
  const auto type = motion.scalar_type();
  const at::Tensor o = on_floor(f.origin.to(type));
  return rigid(motion, about_y(-f.yaw.to(type)), o, -o);
}

at::Tensor from_ground_frame(const at::Tensor& motion, const GroundFrame& f) {
  check(motion, f, "from_ground_frame");
  const auto type = motion.scalar_type();
  return rigid(motion, about_y(f.yaw.to(type)), at::zeros({motion.size(0), 3}, motion.options()), on_floor(f.origin.to(type)));
}

at::Tensor in_first_ground_frame(const at::Tensor& motion, int64_t person) {
  if (!motion.defined() || motion.dim() != 4 || motion.size(1) < 1) throw DataError("in_first_ground_frame: expected motion [K, T, P, 315]");
  return to_ground_frame(motion, ground_frame_of(motion.select(1, 0), person));
}

}  // namespace interact2ar::motion
