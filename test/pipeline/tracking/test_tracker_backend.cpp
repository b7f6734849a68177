// SPDX-License-Identifier: GPL-3.0-or-later
// The tracker's back-end on synthetic data with known truth: the pose-graph optimisation removes
// the drift of a loop, the bundle adjustment brings noisy poses and points back to the truth.
#include "pipeline/tracking/optimization.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace lfslam {
namespace {

Eigen::Isometry3d pose(double yaw, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = t;
  return T;
}

double rotationDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd((a.inverse() * b).rotation()).angle() * 180 / M_PI;
}

// A circle of 60 poses (radius 3 m) driven with biased odometry (0.4 deg of yaw and 2 % of
// scale per step, and noise): the last pose drifts by tens of cm. One loop edge from the truth
// between the last and the first pose; node 0 fixed.
TEST(PoseGraph, LoopEdgeRemovesMostOfTheDrift) {
  const int n = 60;
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    truth.push_back(pose(a + M_PI / 2, {3 * std::cos(a), 3 * std::sin(a), 0.1 * std::sin(3 * a)}));
  }
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1);
  std::vector<Eigen::Isometry3d> drifted{truth[0]};
  std::vector<PoseGraphEdge> edges;
  for (int i = 1; i < n; ++i) {
    Eigen::Isometry3d rel =
        truth[static_cast<size_t>(i - 1)].inverse() * truth[static_cast<size_t>(i)];
    rel.translation() *= 1.02;
    rel.translation() += 0.002 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    rel.linear() = (Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(0.002 * noise(rng), Eigen::Vector3d::UnitX()))
                       .matrix() *
                   rel.linear();
    drifted.push_back(drifted.back() * rel);
    edges.push_back({i - 1, i, rel, 1.0});
  }
  edges.push_back({n - 1, 0, truth[n - 1].inverse() * truth[0], 1.0});  // the loop
  auto rmse = [&](const std::vector<Eigen::Isometry3d>& est) {
    double s = 0;
    for (int i = 0; i < n; ++i)
      s += (est[static_cast<size_t>(i)].translation() - truth[static_cast<size_t>(i)].translation())
               .squaredNorm();
    return std::sqrt(s / n);
  };
  const double before = rmse(drifted);
  const double end_before = (drifted.back().translation() - truth.back().translation()).norm();
  std::vector<char> fixed(n, 0);
  fixed[0] = 1;
  std::vector<Eigen::Isometry3d> est = drifted;
  const PoseGraphResult r = optimizePoseGraph(est, edges, fixed);
  const double after = rmse(est);
  const double end_after = (est.back().translation() - truth.back().translation()).norm();
  std::printf("  rmse %.3f -> %.3f m, last pose %.3f -> %.3f m (%.1f -> %.1f deg), %d iterations\n",
              before, after, end_before, end_after, rotationDeg(drifted.back(), truth.back()),
              rotationDeg(est.back(), truth.back()), r.iterations);
  EXPECT_GT(end_before, 0.5) << "the odometry drifted";
  EXPECT_LT(after, 0.25 * before) << "most of the drift removed";
  EXPECT_LT(end_after, 0.1 * end_before);
  EXPECT_LT(rotationDeg(est.back(), truth.back()), 2.0);
  EXPECT_TRUE(est[0].isApprox(truth[0])) << "the fixed node stays";
  EXPECT_LT(r.final_cost, 0.1 * r.initial_cost);
}

TEST(PoseGraph, ConsistentGraphStaysPut) {
  std::vector<Eigen::Isometry3d> T{pose(0, {0, 0, 0}), pose(0.3, {1, 0, 0}), pose(0.6, {2, 1, 0})};
  std::vector<PoseGraphEdge> edges{
      {0, 1, T[0].inverse() * T[1]}, {1, 2, T[1].inverse() * T[2]}, {0, 2, T[0].inverse() * T[2]}};
  std::vector<Eigen::Isometry3d> est = T;
  optimizePoseGraph(est, edges, {1, 0, 0});
  for (size_t i = 0; i < T.size(); ++i) EXPECT_TRUE(est[i].isApprox(T[i], 1e-9)) << i;
}

// Five RGB-D cameras on a line looking at 400 points 2-6 m away; pixel noise 0.3 px, depth noise
// 0.2 %, 5 % of the observations wrong by 20-60 px (the robust kernel's work). Cameras 1-4 start 3
// cm and 1 deg off, the points 5 cm off; camera 0 is fixed.
TEST(BundleAdjustment, NoisyPosesAndPointsConvergeToTheTruth) {
  const Pinhole cam{500, 500, 360, 270};
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  std::vector<Eigen::Isometry3d> truth;
  for (int c = 0; c < 5; ++c) truth.push_back(pose(0.05 * c, {0.15 * c, 0.02 * c, 0}));
  // The cameras look along +z; the yaw above turns about the world z, i.e. their optical axis
  // only: add a pan about y too.
  for (int c = 0; c < 5; ++c)
    truth[static_cast<size_t>(c)].linear() =
        Eigen::AngleAxisd(0.04 * c, Eigen::Vector3d::UnitY()).matrix() *
        truth[static_cast<size_t>(c)].linear();
  std::vector<Eigen::Vector3d> X_true;
  for (int p = 0; p < 400; ++p)
    X_true.emplace_back(4 * (uni(rng) - 0.5) + 0.3, 3 * (uni(rng) - 0.5), 2 + 4 * uni(rng));
  std::vector<BundleObservation> obs;
  int outliers = 0;
  for (int c = 0; c < 5; ++c)
    for (int p = 0; p < 400; ++p) {
      const Eigen::Vector3d q =
          truth[static_cast<size_t>(c)].inverse() * X_true[static_cast<size_t>(p)];
      if (q.z() < 0.5) continue;
      BundleObservation o;
      o.camera = c;
      o.point = p;
      o.uv = {cam.fx * q.x() / q.z() + cam.cx + 0.3 * noise(rng),
              cam.fy * q.y() / q.z() + cam.cy + 0.3 * noise(rng)};
      o.depth_m = q.z() * (1 + 0.002 * noise(rng));
      if (uni(rng) < 0.05) {
        o.uv += Eigen::Vector2d(20 + 40 * uni(rng), -20 - 40 * uni(rng));
        ++outliers;
      }
      obs.push_back(o);
    }
  std::vector<Eigen::Isometry3d> T = truth;
  for (int c = 1; c < 5; ++c) {
    Eigen::Isometry3d d = pose(1.0 * M_PI / 180, {0.03, -0.02, 0.02});
    T[static_cast<size_t>(c)] = T[static_cast<size_t>(c)] * d;
  }
  std::vector<Eigen::Vector3d> X = X_true;
  for (auto& x : X) x += 0.05 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized();
  auto errors = [&](double* cam_m, double* cam_deg, double* point_median) {
    *cam_m = *cam_deg = 0;
    for (int c = 1; c < 5; ++c) {
      *cam_m = std::max(*cam_m, (T[static_cast<size_t>(c)].translation() -
                                 truth[static_cast<size_t>(c)].translation())
                                    .norm());
      *cam_deg =
          std::max(*cam_deg, rotationDeg(T[static_cast<size_t>(c)], truth[static_cast<size_t>(c)]));
    }
    std::vector<double> e;
    for (size_t p = 0; p < X.size(); ++p) e.push_back((X[p] - X_true[p]).norm());
    std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
    *point_median = e[e.size() / 2];
  };
  double m0, d0, p0, m1, d1, p1;
  errors(&m0, &d0, &p0);
  BundleOptions options;
  options.iterations = 20;
  options.depth_baseline_m = 0.5;  // depth good to 0.2 %: worth a wide virtual stereo pair
  const BundleResult r = bundleAdjust(cam, T, {1, 0, 0, 0, 0}, X, obs, options);
  errors(&m1, &d1, &p1);
  std::printf(
      "  %zu observations (%d outliers): camera %.4f m / %.3f deg -> %.4f m / %.3f deg, point "
      "median %.4f -> %.4f m, rms %.1f -> %.1f px, %d iterations\n",
      obs.size(), outliers, m0, d0, m1, d1, p0, p1, r.initial_rms_px, r.final_rms_px, r.iterations);
  EXPECT_LT(m1, 0.004) << "from 4 cm";
  EXPECT_LT(d1, 0.1);
  EXPECT_LT(p1, 0.012) << "from 5 cm; the noise floor is about 6 mm";
  EXPECT_TRUE(T[0].isApprox(truth[0])) << "the fixed camera stays";
  EXPECT_LT(r.final_rms_px, r.initial_rms_px);
}

}  // namespace
}  // namespace lfslam
