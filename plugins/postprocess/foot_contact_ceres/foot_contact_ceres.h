// postprocess.foot_contact_ceres: removes foot skating and floor penetration by solving, per
// person, a nonlinear least-squares problem (Ceres) over the root translation and the leg joint
// rotations of every frame.
//
// Unknowns, per person and frame t: a root translation change dr_t (3) and, per leg, a rotation
// change of hip, knee and ankle (axis-angle, 3 each) applied on the right of the input local
// rotation, R_j = R_j^in Exp(d_j). The foot joint's own rotation moves no joint, so it stays.
// With p_j(t) the leg joint positions by forward kinematics of the SMPL-X skeleton (written
// generically here, so Ceres differentiates it automatically):
//
//   data        w_data   (p_j(t) - dr_t - p_j^in(t))       hip, knee, ankle, toes of both legs,
//                                                          relative to the pelvis: the leg's shape
//   root        w_root   dr_t                              the upper body moves rigidly with it
//   rotation    w_rot    d_j(t)                            fixes the twist the positions do not see
//   contact     w_contact (p_j(t+1) - p_j(t))              ankle / toes in contact on t and t+1
//   floor       w_floor  max(0, floor - y_j(t))            ankles and toes
//   smoothness  w_smooth (c(t+1) - 2 c(t) + c(t-1))         the correction's acceleration:
//                                                          c = dr (metres) and c = 0.4 m x d_j
//                                                          (radians times a leg segment's length)
//
// The smoothness term acts on the correction, not on the motion: the input's own accelerations
// are motion, and smoothing them would flatten it; what must be smooth is how the fix fades in
// and out around contacts. It acts on the parameters rather than on FK positions because the
// correction is small (its position change is nearly linear in d) and the position form cost
// half the solve time. A body that slides over planted feet (the skating of generated motion) is
// fixed by moving the root, which costs w_root, rather than by bending the legs, which costs
// w_data: the root is the cheaper of the two. Contacts are detected on the input (motion/quality.h thresholds,
// "contacts" options) unless given. Upper body and hand rotations are untouched (their joints
// move only by dr). Sparse normal Cholesky, bounded iterations; people are solved in parallel.
#pragma once

#include "interact2ar/motion/quality.h"
#include "interact2ar/options.h"
#include "interact2ar/postprocess.h"

namespace interact2ar::plugins {

class FootContactCeres : public Postprocess {
 public:
  struct Options {
    double data_weight = 1.0;
    double root_weight = 0.3;
    double rotation_weight = 0.05;
    double contact_weight = 10.0;
    double floor_weight = 10.0;
    double smooth_weight = 15.0;
    int64_t max_iterations = 30;
    int64_t threads = 0;  // people solved at once; 0: the process's thread setting
    motion::ContactOptions contacts;

    // Every weight >= 0, iterations >= 1; unknown keys (also under "contacts") are errors.
    static Options read(OptionReader& reader);
  };

  explicit FootContactCeres(const Options& options) : options_(options) {}

  // Report: {"before": quality, "after": quality, "mean_joint_displacement_m",
  //          "max_joint_displacement_m", "seconds", "people": [{iterations, initial_cost,
  //          final_cost, termination, seconds, jacobian_seconds, linear_solver_seconds}],
//          "contacts": "detected" | "given"}.
  PostprocessResult apply(const at::Tensor& motion, double fps, const at::Tensor& contacts) override;

 private:
  Options options_;
};

}  // namespace interact2ar::plugins
