// motion/statistics.h against closed forms: speed and acceleration of a translation and of an
// oscillation, segment distances against dense sampling, capsule overlap of two people standing
// in one place, floor depth, closest approach, skating of sliding feet.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include <cmath>
#include <random>

#include "interact2ar/errors.h"
#include "interact2ar/motion/skeleton.h"
#include "interact2ar/motion/statistics.h"

namespace interact2ar::motion {
namespace {

constexpr double kFps = 30.0;

// T frames of P people in the SMPL-X rest pose standing on the floor (lowest joint at y = 0),
// person k 3 m to the side of person 0.
at::Tensor rest_pose(int64_t T, int64_t P) {
  at::Tensor rest = smplx_skeleton().rest.clone();
  rest.select(-1, 1).sub_(rest.select(-1, 1).min());
  at::Tensor p = rest.expand({T, P, kJoints, 3}).clone();
  for (int64_t k = 0; k < P; ++k) p.select(1, k).select(-1, 0).add_(3.0 * static_cast<double>(k));
  return p;
}

TEST(Statistics, ATranslationMovesAtItsSpeedWithoutAccelerating) {
  at::Tensor p = rest_pose(40, 2);
  for (int64_t t = 0; t < 40; ++t) p[t].select(-1, 2).add_(1.2 * static_cast<double>(t) / kFps);  // 1.2 m/s forward
  const MotionStatistics s = motion_statistics(p, kFps);
  EXPECT_NEAR(s.mean_speed, 1.2, 1e-9);
  EXPECT_NEAR(s.mean_acceleration, 0.0, 1e-9);
  EXPECT_NEAR(s.mean_jerk, 0.0, 1e-6);
  EXPECT_NEAR(s.jerk_p95, 0.0, 1e-6);
}

TEST(Statistics, AnOscillationMovesAtTwoOverPiOfItsPeakSpeed) {
  // x = A sin(w t) over whole periods: mean |v| = 2 A w / pi, mean |a| = 2 A w^2 / pi, mean |j| =
  // 2 A w^3 / pi (up to the
  // finite differences' error, below 0.1% here).
  const double A = 0.1, w = M_PI / 2;  // 0.25 Hz: 120 frames a period, fine enough for the quantiles
  at::Tensor p = rest_pose(241, 1);    // two periods and a frame
  for (int64_t t = 0; t < 241; ++t) p[t].select(-1, 0).add_(A * std::sin(w * static_cast<double>(t) / kFps));
  const MotionStatistics s = motion_statistics(p, kFps);
  EXPECT_NEAR(s.mean_speed, 2 * A * w / M_PI, 0.01 * 2 * A * w / M_PI);
  EXPECT_NEAR(s.mean_acceleration, 2 * A * w * w / M_PI, 0.02 * 2 * A * w * w / M_PI);
  EXPECT_NEAR(s.mean_jerk, 2 * A * w * w * w / M_PI, 0.02 * 2 * A * w * w * w / M_PI);
  // Jerk A w^3 |cos w t| on every joint: its median is cos(pi / 4) of the peak, its 95th percentile
  // cos(0.05 pi / 2) of it.
  const double peak = A * w * w * w;
  EXPECT_NEAR(s.jerk_median, std::cos(M_PI / 4) * peak, 0.03 * peak);
  EXPECT_NEAR(s.jerk_p95, std::cos(0.05 * M_PI / 2) * peak, 0.03 * peak);
}

TEST(Statistics, SegmentDistanceMatchesDenseSampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    double a0[3], a1[3], b0[3], b1[3];
    for (int i = 0; i < 3; ++i) a0[i] = u(rng), a1[i] = u(rng), b0[i] = u(rng), b1[i] = u(rng);
    if (trial % 10 == 0)
      for (int i = 0; i < 3; ++i) b1[i] = b0[i] + (a1[i] - a0[i]);  // parallel segments
    if (trial % 10 == 1)
      for (int i = 0; i < 3; ++i) a1[i] = a0[i];  // a point
    double best = INFINITY;
    constexpr int kSteps = 400;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; j <= kSteps; ++j) {
        const double s = static_cast<double>(i) / kSteps, t = static_cast<double>(j) / kSteps;
        double d = 0;
        for (int k = 0; k < 3; ++k) {
          const double x = a0[k] + s * (a1[k] - a0[k]) - b0[k] - t * (b1[k] - b0[k]);
          d += x * x;
        }
        best = std::min(best, std::sqrt(d));
      }
    }
    const double exact = segment_distance(a0, a1, b0, b1);
    EXPECT_LE(exact, best + 1e-12) << "trial " << trial;
    EXPECT_NEAR(exact, best, 1e-4) << "trial " << trial;  // a grid of 1/400 misses the minimum by at most that much
  }
}

TEST(Statistics, PeopleInOnePlaceOverlapByTheirTrunksAndApartNotAtAll) {
  at::Tensor apart = rest_pose(10, 2);
  MotionStatistics s = motion_statistics(apart, kFps);
  EXPECT_EQ(s.person_penetration, 0.0);
  at::Tensor together = apart.clone();
  together.select(1, 1).copy_(together.select(1, 0));
  s = motion_statistics(together, kFps);
  EXPECT_NEAR(s.person_penetration, 0.24, 1e-9);  // the two 0.12 m trunk capsules cross
  EXPECT_NEAR(s.closest_approach, 0.0, 1e-9);
}

TEST(Statistics, ClosestApproachIsTheNearestJointPair) {
  at::Tensor p = rest_pose(8, 2);
  p.select(1, 1).fill_(0.0);
  p.select(1, 1).select(-1, 0).fill_(10.0);   // person 2: every joint at (10, 0, 0)
  p.select(1, 0).fill_(0.0);
  p[5][0][20][0] = 9.5;                        // person 1's left wrist reaches 0.5 m from it, once
  EXPECT_NEAR(motion_statistics(p, kFps).closest_approach, 0.5, 1e-12);
  EXPECT_EQ(motion_statistics(p.narrow(1, 0, 1), kFps).closest_approach, 0.0);  // one person: no approach
}

TEST(Statistics, FloorPenetrationIsTheLowestJointsDepth) {
  at::Tensor p = rest_pose(10, 2);
  p.select(1, 0).select(-1, 1).sub_(0.1);  // person 1 10 cm into the floor, person 2 on it
  EXPECT_NEAR(motion_statistics(p, kFps).floor_penetration, 0.05, 1e-12);
}

TEST(Statistics, SlidingPlantedFeetSkate) {
  at::Tensor p = rest_pose(30, 1);
  for (int64_t t = 0; t < 30; ++t) p[t].select(-1, 0).add_(0.15 * static_cast<double>(t) / kFps);  // the whole body slides at 0.15 m/s
  EXPECT_NEAR(motion_statistics(p, kFps).foot_skating, 0.15, 1e-9);
  EXPECT_NEAR(motion_statistics(rest_pose(30, 1), kFps).foot_skating, 0.0, 1e-12);
}

TEST(Statistics, JsonRoundTripAndMeans) {
  MotionStatistics a, b;
  a.mean_speed = 1;
  a.closest_approach = 0.5;
  b.mean_speed = 3;
  b.closest_approach = 1.5;
  StatisticsMean m;
  m.add(a);
  m.add(b);
  EXPECT_EQ(m.count(), 2);
  EXPECT_DOUBLE_EQ(m.mean().mean_speed, 2.0);
  EXPECT_DOUBLE_EQ(m.mean().closest_approach, 1.0);
  const MotionStatistics c = MotionStatistics::from_json(m.mean().to_json());
  EXPECT_DOUBLE_EQ(statistic(c, "mean_speed_m_per_s"), 2.0);
  EXPECT_EQ(c.to_json().size(), statistics_keys().size());
  EXPECT_THROW(statistic(c, "speed"), ConfigError);
  EXPECT_THROW(motion_statistics(rest_pose(3, 1), kFps), DataError);
}

}  // namespace
}  // namespace interact2ar::motion
