#include "foot_contact_ceres.h"

#include <ATen/ATen.h>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <tbb/task_arena.h>

#include <array>
#include <chrono>

#include "interact2ar/parallel.h"
#include "interact2ar/errors.h"
#include "interact2ar/motion/kinematics.h"
#include "interact2ar/motion/representation.h"
#include "interact2ar/motion/rotations.h"
#include "interact2ar/threads.h"

namespace interact2ar::plugins {

namespace {

// Leg chains in SMPL-X order: hip, knee, ankle, foot (toes); the last three are the joints whose
// positions the hip, knee and ankle rotations move.
constexpr int64_t kLegJoints[2][4] = {{1, 4, 7, 10}, {2, 5, 8, 11}};
constexpr int kLegParams = 9;  // hip, knee, ankle: axis-angle each

// Everything about one person, frame and leg that the residuals treat as constant.
struct LegFrame {
  double root_rotation[9];   // G_0, row-major
  double root_position[3];   // r^in + rest_0: the pelvis before the change dr
  double local[3][9];        // R^in of hip, knee, ankle, row-major
  double input[4][3];        // p^in of hip, knee, ankle, toes
};

struct LegOffsets {
  double offset[4][3];  // rest offsets: hip from pelvis, knee from hip, ankle from knee, toes from ankle
};

template <class T>
void mat_mul(const T a[9], const T b[9], T out[9]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

// Forward kinematics of one leg: out[k] = position of hip, knee, ankle, toes.
template <class T>
void leg_positions(const LegFrame& f, const LegOffsets& o, const T* dr, const T* dleg, T out[4][3]) {
  T G[9];
  for (int i = 0; i < 9; ++i) G[i] = T(f.root_rotation[i]);
  T p[3] = {T(f.root_position[0]) + dr[0], T(f.root_position[1]) + dr[1], T(f.root_position[2]) + dr[2]};
  for (int k = 0; k < 4; ++k) {
    for (int i = 0; i < 3; ++i) p[i] = p[i] + G[3 * i] * o.offset[k][0] + G[3 * i + 1] * o.offset[k][1] + G[3 * i + 2] * o.offset[k][2];
    for (int i = 0; i < 3; ++i) out[k][i] = p[i];
    if (k == 3) break;
    T delta[9], local[9], R[9], next[9];
    ceres::AngleAxisToRotationMatrix(dleg + 3 * k, ceres::RowMajorAdapter3x3(delta));
    for (int i = 0; i < 9; ++i) local[i] = T(f.local[k][i]);
    mat_mul(local, delta, R);
    mat_mul(G, R, next);
    for (int i = 0; i < 9; ++i) G[i] = next[i];
  }
}

// Data, floor and rotation terms of one leg on one frame: 12 + 2 + 9 residuals. The data term
// keeps the leg's shape relative to the pelvis (the change dr taken out), so that a whole body
// that slides over planted feet is fixed by moving the root, not by bending the legs.
struct FrameCost {
  const LegFrame* f;
  const LegOffsets* o;
  double w_data, w_floor, w_rot, floor;
  template <class T>
  bool operator()(const T* dr, const T* dleg, T* r) const {
    T p[4][3];
    leg_positions(*f, *o, dr, dleg, p);
    for (int k = 0; k < 4; ++k)
      for (int i = 0; i < 3; ++i) r[3 * k + i] = w_data * (p[k][i] - dr[i] - f->input[k][i]);
    for (int k = 0; k < 2; ++k) {
      const T& y = p[2 + k][1];
      r[12 + k] = y < T(floor) ? w_floor * (T(floor) - y) : T(0);
    }
    for (int i = 0; i < kLegParams; ++i) r[14 + i] = w_rot * dleg[i];
    return true;
  }
};

// Zero velocity of the ankle and toes between frames t and t+1 where each is in contact on both.
struct ContactCost {
  const LegFrame* f0;
  const LegFrame* f1;
  const LegOffsets* o;
  double w_ankle, w_toes;
  template <class T>
  bool operator()(const T* dr0, const T* dleg0, const T* dr1, const T* dleg1, T* r) const {
    T p0[4][3], p1[4][3];
    leg_positions(*f0, *o, dr0, dleg0, p0);
    leg_positions(*f1, *o, dr1, dleg1, p1);
    for (int i = 0; i < 3; ++i) {
      r[i] = w_ankle * (p1[2][i] - p0[2][i]);
      r[3 + i] = w_toes * (p1[3][i] - p0[3][i]);
    }
    return true;
  }
};

// Acceleration of the leg rotations' correction over frames t-1, t, t+1, on the parameters (see
// the header): radians weighted as the displacement they make at the end of a 0.4 m segment.
constexpr double kLegLeverM = 0.4;
struct SmoothLegCost {
  double w;
  template <class T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    for (int i = 0; i < kLegParams; ++i) r[i] = w * (c[i] - 2.0 * b[i] + a[i]);
    return true;
  }
};

struct RootCost {
  double w;
  template <class T>
  bool operator()(const T* dr, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = w * dr[i];
    return true;
  }
};

struct SmoothRootCost {
  double w;
  template <class T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = w * (c[i] - 2.0 * b[i] + a[i]);
    return true;
  }
};

struct PersonSolution {
  std::vector<std::array<double, 3>> dr;
  std::vector<std::array<std::array<double, kLegParams>, 2>> dleg;
  nlohmann::json summary;
};

// The normal equations are banded (each frame couples to its neighbours only). Eigen's sparse
// Cholesky factors such small banded systems faster than SuiteSparse's on top of the system
// BLAS (`bench refine`), so it goes first.
void choose_sparse_solver(ceres::Solver::Options* options) {
  for (const ceres::SparseLinearAlgebraLibraryType library : {ceres::EIGEN_SPARSE, ceres::SUITE_SPARSE, ceres::CX_SPARSE}) {
    if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(library)) {
      options->linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      options->sparse_linear_algebra_library_type = library;
      return;
    }
  }
  options->linear_solver_type = ceres::DENSE_QR;  // a Ceres built without sparse libraries; slow but correct
}

PersonSolution solve_person(const std::vector<std::array<LegFrame, 2>>& frames, const LegOffsets (&offsets)[2],
                            const std::vector<std::array<std::array<bool, 2>, 2>>& contact,  // [t][leg][ankle, toes]
                            const FootContactCeres::Options& o) {
  const size_t T = frames.size();
  PersonSolution s;
  s.dr.assign(T, {0, 0, 0});
  s.dleg.resize(T);
  for (auto& legs : s.dleg)
    for (auto& l : legs) l.fill(0);
  ceres::Problem problem;
  const double floor = o.contacts.floor_height;
  for (size_t t = 0; t < T; ++t) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RootCost, 3, 3>(new RootCost{o.root_weight}), nullptr, s.dr[t].data());
    for (int leg = 0; leg < 2; ++leg) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FrameCost, 23, 3, kLegParams>(
                                   new FrameCost{&frames[t][leg], &offsets[leg], o.data_weight, o.floor_weight, o.rotation_weight, floor}),
                               nullptr, s.dr[t].data(), s.dleg[t][leg].data());
      if (t + 1 < T) {
        const double w_ankle = contact[t][leg][0] && contact[t + 1][leg][0] ? o.contact_weight : 0.0;
        const double w_toes = contact[t][leg][1] && contact[t + 1][leg][1] ? o.contact_weight : 0.0;
        if (w_ankle > 0 || w_toes > 0) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ContactCost, 6, 3, kLegParams, 3, kLegParams>(
                                       new ContactCost{&frames[t][leg], &frames[t + 1][leg], &offsets[leg], w_ankle, w_toes}),
                                   nullptr, s.dr[t].data(), s.dleg[t][leg].data(), s.dr[t + 1].data(), s.dleg[t + 1][leg].data());
        }
      }
      if (t >= 1 && t + 1 < T && o.smooth_weight > 0) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SmoothLegCost, kLegParams, kLegParams, kLegParams, kLegParams>(
                                     new SmoothLegCost{o.smooth_weight * kLegLeverM}),
                                 nullptr, s.dleg[t - 1][leg].data(), s.dleg[t][leg].data(), s.dleg[t + 1][leg].data());
      }
    }
    if (t >= 1 && t + 1 < T && o.smooth_weight > 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SmoothRootCost, 3, 3, 3, 3>(new SmoothRootCost{o.smooth_weight}), nullptr,
                               s.dr[t - 1].data(), s.dr[t].data(), s.dr[t + 1].data());
    }
  }
  ceres::Solver::Options options;
  choose_sparse_solver(&options);
  options.max_num_iterations = static_cast<int>(o.max_iterations);
  options.num_threads = 1;  // one person per task; the people run in parallel
  options.minimizer_progress_to_stdout = false;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  s.summary = {{"iterations", summary.iterations.size()},
               {"initial_cost", summary.initial_cost},
               {"final_cost", summary.final_cost},
               {"termination", ceres::TerminationTypeToString(summary.termination_type)},
               {"seconds", summary.total_time_in_seconds},
               {"jacobian_seconds", summary.jacobian_evaluation_time_in_seconds},
               {"linear_solver_seconds", summary.linear_solver_time_in_seconds},
               {"converged", summary.termination_type == ceres::CONVERGENCE}};
  if (!summary.IsSolutionUsable()) {
    throw DataError("postprocess.foot_contact_ceres: the solver found no usable solution: " + summary.message);
  }
  return s;
}

}  // namespace

FootContactCeres::Options FootContactCeres::Options::read(OptionReader& r) {
  Options o;
  const Bounds weight = Bounds::at_least(0);
  o.data_weight = r.get<double>("data_weight", o.data_weight, "keeps the leg joints near the input (per metre)", weight);
  o.root_weight = r.get<double>("root_weight", o.root_weight, "keeps the root translation near the input (per metre)", weight);
  o.rotation_weight = r.get<double>("rotation_weight", o.rotation_weight, "keeps leg rotations near the input (per radian)", weight);
  o.contact_weight = r.get<double>("contact_weight", o.contact_weight, "zero ankle / toe velocity on contact frames (per metre per frame)", weight);
  o.floor_weight = r.get<double>("floor_weight", o.floor_weight, "ankles and toes not below the floor (per metre)", weight);
  o.smooth_weight = r.get<double>("smooth_weight", o.smooth_weight, "acceleration of the correction (per metre per frame^2)", weight);
  o.max_iterations = r.get<int64_t>("max_iterations", o.max_iterations, "Levenberg-Marquardt iterations at most", Bounds::at_least(1));
  o.threads = r.get<int64_t>("threads", o.threads, "people solved at once (0: the process's thread count)", Bounds::at_least(0));
  OptionReader c(r.raw("contacts", nlohmann::json::object(), "contact detection thresholds (used when no contacts are given)"),
                 r.pointer_of("contacts"), r.owner());
  c.set_documenting(r.documenting());
  o.contacts = motion::ContactOptions::read(c);
  c.finish();
  r.set_resolved("contacts", c.resolved());
  return o;
}

// Contacts, the per-leg constants as plain doubles, the per-person solves, the write-back and the
// report, in that order.
PostprocessResult FootContactCeres::apply(const at::Tensor& motion_in, double fps, const at::Tensor& given_contacts) {
  const auto start = std::chrono::steady_clock::now();
  if (!motion_in.defined() || motion_in.dim() != 3 || motion_in.size(2) != motion::kFeatures) {
    throw DataError("postprocess.foot_contact_ceres: expected a motion [T, P, 315]");
  }
  if (!(fps > 0)) throw DataError("postprocess.foot_contact_ceres: the frame rate must be positive");
  const at::Tensor x = motion_in.to(at::kDouble).contiguous();
  const int64_t T = x.size(0), P = x.size(1);
  const at::Tensor positions = motion::forward_kinematics(x).positions;  // [T, P, 55, 3]
  at::Tensor contacts;
  if (given_contacts.defined()) {
    if (given_contacts.dim() != 3 || given_contacts.size(0) != T || given_contacts.size(1) != P || given_contacts.size(2) != 4) {
      throw DataError("postprocess.foot_contact_ceres: contacts must be [T, P, 4] (left ankle, right ankle, left toes, right toes) for " +
                      std::to_string(T) + " frames and " + std::to_string(P) + " people");
    }
    contacts = given_contacts.to(at::kBool).contiguous();
  } else {
    contacts = motion::detect_foot_contacts(positions, fps, options_.contacts);
  }

  // Constants for the residuals, as plain doubles (no torch inside the parallel solves).
  const at::Tensor local = motion::local_rotations(x).contiguous();                            // [T, P, 55, 3, 3]
  const at::Tensor global_root = motion::rot6d_to_matrix(motion::root_6d(x)).contiguous();     // [T, P, 3, 3]
  const motion::Skeleton& sk = motion::smplx_skeleton();
  const at::Tensor rest = sk.rest.to(at::kDouble).contiguous(), offsets_t = sk.offsets().to(at::kDouble).contiguous();
  const auto L = local.accessor<double, 5>();
  const auto G = global_root.accessor<double, 4>();
  const auto X = x.accessor<double, 3>();
  const auto Pin = positions.accessor<double, 4>();
  const auto Rest = rest.accessor<double, 2>();
  const auto Off = offsets_t.accessor<double, 2>();
  const auto C = contacts.accessor<bool, 3>();
  LegOffsets offsets[2];
  for (int leg = 0; leg < 2; ++leg)
    for (int k = 0; k < 4; ++k)
      for (int i = 0; i < 3; ++i) offsets[leg].offset[k][i] = Off[kLegJoints[leg][k]][i];
  std::vector<std::vector<std::array<LegFrame, 2>>> frames(static_cast<size_t>(P), std::vector<std::array<LegFrame, 2>>(static_cast<size_t>(T)));
  std::vector<std::vector<std::array<std::array<bool, 2>, 2>>> contact(static_cast<size_t>(P),
                                                                       std::vector<std::array<std::array<bool, 2>, 2>>(static_cast<size_t>(T)));
  for (int64_t p = 0; p < P; ++p)
    for (int64_t t = 0; t < T; ++t)
      for (int leg = 0; leg < 2; ++leg) {
        LegFrame& f = frames[p][t][leg];
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) f.root_rotation[3 * i + j] = G[t][p][i][j];
          f.root_position[i] = X[t][p][motion::kTranslationOffset + i] + Rest[0][i];
        }
        for (int k = 0; k < 3; ++k)
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) f.local[k][3 * i + j] = L[t][p][kLegJoints[leg][k]][i][j];
        for (int k = 0; k < 4; ++k)
          for (int i = 0; i < 3; ++i) f.input[k][i] = Pin[t][p][kLegJoints[leg][k]][i];
        // Contact tensor order: left ankle, right ankle, left toes, right toes.
        contact[p][t][leg] = {C[t][p][leg], C[t][p][2 + leg]};
      }

  std::vector<PersonSolution> solutions(static_cast<size_t>(P));
  const int threads = static_cast<int>(options_.threads > 0 ? options_.threads : configured_threads());
  tbb::task_arena arena(std::max(1, std::min<int>(threads, static_cast<int>(P))));
  arena.execute([&] {
    interact2ar::parallel_for(int64_t{0}, P, [&](int64_t p) {
      solutions[static_cast<size_t>(p)] = solve_person(frames[static_cast<size_t>(p)], offsets, contact[static_cast<size_t>(p)], options_);
    });
  });

  // Write the solution back: translation, and hip / knee / ankle local rotations as 6D.
  at::Tensor out = x.clone();
  at::Tensor dr = at::zeros({T, P, 3}, at::kDouble), dleg = at::zeros({T, P, 2, 3, 3}, at::kDouble);
  auto DR = dr.accessor<double, 3>();
  auto DL = dleg.accessor<double, 5>();
  for (int64_t p = 0; p < P; ++p)
    for (int64_t t = 0; t < T; ++t) {
      for (int i = 0; i < 3; ++i) DR[t][p][i] = solutions[static_cast<size_t>(p)].dr[static_cast<size_t>(t)][static_cast<size_t>(i)];
      for (int leg = 0; leg < 2; ++leg)
        for (int k = 0; k < 3; ++k)
          for (int i = 0; i < 3; ++i) DL[t][p][leg][k][i] = solutions[static_cast<size_t>(p)].dleg[static_cast<size_t>(t)][static_cast<size_t>(leg)][static_cast<size_t>(3 * k + i)];
    }
  motion::translation(out).add_(dr);
  const at::Tensor body = motion::body_6d(out);  // [T, P, 21, 6] view: joint j is row j - 1
  const at::Tensor delta = motion::axis_angle_to_matrix(dleg);  // [T, P, 2, 3, 3, 3]
  for (int leg = 0; leg < 2; ++leg)
    for (int k = 0; k < 3; ++k) {
      const int64_t j = kLegJoints[leg][k];
      const at::Tensor R = at::matmul(local.select(2, j), delta.select(2, leg).select(2, k));
      body.select(2, j - 1).copy_(motion::matrix_to_rot6d(R));
    }

  const at::Tensor after = motion::forward_kinematics(out).positions;
  const double floor = options_.contacts.floor_height;
  const double displacement = motion::mean_joint_displacement(after, positions);
  const double max_displacement = (after - positions).norm(2, -1).max().item<double>();
  nlohmann::json people = nlohmann::json::array();
  for (const auto& s : solutions) people.push_back(s.summary);
  PostprocessResult result;
  result.motion = out.to(at::kFloat);
  // Which contacts skating is measured on: the report's before / after use the same set the
  // solve pinned, so it says which (a detector's choice is not ground truth).
  result.report = {{"contacts", given_contacts.defined() ? "given" : "detected"},
                   {"measured_on", given_contacts.defined() ? "the given contacts"
                                                            : "contacts detected on the input with the contacts options (motion/quality.h)"},
                   {"before", motion::measure_quality(positions, contacts, fps, floor).to_json()},
                   {"after", motion::measure_quality(after, contacts, fps, floor).to_json()},
                   {"mean_joint_displacement_m", displacement},
                   {"max_joint_displacement_m", max_displacement},
                   {"people", people},
                   {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()}};
  return result;
}

}  // namespace interact2ar::plugins
