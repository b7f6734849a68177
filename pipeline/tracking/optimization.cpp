// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/tracking/optimization.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace lfslam {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix63d = Eigen::Matrix<double, 6, 3>;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// [w; v] -> rotation exp(w), translation v (the first-order SE(3) retraction the tracker's
// motion-only refinement uses too).
Eigen::Isometry3d expSe3(const Vector6d& xi) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double angle = xi.head<3>().norm();
  if (angle > 1e-15) T.linear() = Eigen::AngleAxisd(angle, xi.head<3>() / angle).matrix();
  T.translation() = xi.tail<3>();
  return T;
}

// The residual of one observation (2 or 3 rows) and, if asked, its Jacobians with respect to the
// left perturbation of T_camera_world and to the point. False behind the camera.
bool residual(const Pinhole& cam, const Eigen::Isometry3d& T_cw, const Eigen::Vector3d& X,
              const BundleObservation& ob, double baseline, Eigen::Vector3d* e, int* rows,
              Eigen::Matrix<double, 3, 6>* J_cam, Eigen::Matrix3d* J_point) {
  const Eigen::Vector3d p = T_cw * X;
  if (p.z() <= 1e-6) return false;
  const double iz = 1.0 / p.z(), iz2 = iz * iz;
  const double u = cam.fx * p.x() * iz + cam.cx, v = cam.fy * p.y() * iz + cam.cy;
  const bool stereo = ob.depth_m > 0 && baseline > 0;
  const double bf = cam.fx * baseline;
  *rows = stereo ? 3 : 2;
  (*e)(0) = u - ob.uv.x();
  (*e)(1) = v - ob.uv.y();
  (*e)(2) = stereo ? (u - bf * iz) - (ob.uv.x() - bf / ob.depth_m) : 0.0;
  if (J_cam || J_point) {
    Eigen::Matrix3d Jp = Eigen::Matrix3d::Zero();
    Jp.row(0) << cam.fx * iz, 0, -cam.fx * p.x() * iz2;
    Jp.row(1) << 0, cam.fy * iz, -cam.fy * p.y() * iz2;
    if (stereo) Jp.row(2) << cam.fx * iz, 0, -cam.fx * p.x() * iz2 + bf * iz2;
    if (J_cam) {
      Eigen::Matrix<double, 3, 6> dp;
      dp << -skew(p), Eigen::Matrix3d::Identity();
      *J_cam = Jp * dp;
    }
    if (J_point) *J_point = Jp * T_cw.linear();
  }
  return true;
}

double huberCost(double norm, double delta) {
  return norm <= delta ? norm * norm : 2 * delta * norm - delta * delta;
}

}  // namespace

double observationError(const Pinhole& camera, const Eigen::Isometry3d& T_world_camera,
                        const Eigen::Vector3d& point, const BundleObservation& observation,
                        double depth_baseline_m) {
  Eigen::Vector3d e;
  int rows = 0;
  if (!residual(camera, T_world_camera.inverse(), point, observation, depth_baseline_m, &e, &rows,
                nullptr, nullptr))
    return std::numeric_limits<double>::infinity();
  return (rows == 3 ? e.norm() : e.head<2>().norm());
}

namespace {

// The bundle adjustment's problem and its normal equations, reduced by the Schur complement
// over the points: cameras are solved first, then each point alone.
struct BundleProblem {
  const Pinhole& camera;
  const std::vector<BundleObservation>& observations;
  double delta, baseline;
  int n_cams, n_points, n_free = 0;
  std::vector<int> free_index;             // per camera: its block among the free ones, or -1
  std::vector<std::vector<int>> of_point;  // per point: its observations
  Eigen::MatrixXd Hcc;                     // camera blocks
  Eigen::VectorXd gc;
  std::vector<Eigen::Matrix3d> Hpp;  // per point
  std::vector<Eigen::Vector3d> gp;
  std::vector<std::vector<std::pair<int, Matrix63d>>> W;  // per point: its free cameras' Jc^T w Jp

  BundleProblem(const Pinhole& cam, int cams, const std::vector<char>& fixed, int points,
                const std::vector<BundleObservation>& obs, const BundleOptions& options)
      : camera(cam),
        observations(obs),
        delta(options.huber_px),
        baseline(options.depth_baseline_m),
        n_cams(cams),
        n_points(points),
        free_index(static_cast<size_t>(cams), -1),
        of_point(static_cast<size_t>(points)) {
    for (int c = 0; c < n_cams; ++c)
      if (!(c < static_cast<int>(fixed.size()) && fixed[static_cast<size_t>(c)]))
        free_index[static_cast<size_t>(c)] = n_free++;
    for (size_t i = 0; i < observations.size(); ++i) {
      const BundleObservation& ob = observations[i];
      if (valid(ob)) of_point[static_cast<size_t>(ob.point)].push_back(static_cast<int>(i));
    }
    Hcc.resize(6 * n_free, 6 * n_free);
    gc.resize(6 * n_free);
    Hpp.resize(static_cast<size_t>(n_points));
    gp.resize(static_cast<size_t>(n_points));
    W.resize(static_cast<size_t>(n_points));
  }

  bool valid(const BundleObservation& ob) const {
    return ob.camera >= 0 && ob.camera < n_cams && ob.point >= 0 && ob.point < n_points;
  }

  // The robust cost; `sq_sum` and `count`: the plain squared errors, for the rms.
  double cost(const std::vector<Eigen::Isometry3d>& Tc, const std::vector<Eigen::Vector3d>& X,
              double* sq_sum, int* count) const {
    double total = 0;
    *sq_sum = 0;
    *count = 0;
    for (const BundleObservation& ob : observations) {
      if (!valid(ob)) continue;
      Eigen::Vector3d e;
      int rows = 0;
      if (!residual(camera, Tc[static_cast<size_t>(ob.camera)], X[static_cast<size_t>(ob.point)],
                    ob, baseline, &e, &rows, nullptr, nullptr))
        continue;
      const double n = (rows == 3 ? e.norm() : e.head<2>().norm());
      total += huberCost(n, delta);
      *sq_sum += n * n;
      ++*count;
    }
    return total;
  }

  // The Huber-weighted normal equations at (T_cw, points).
  void linearize(const std::vector<Eigen::Isometry3d>& T_cw,
                 const std::vector<Eigen::Vector3d>& points) {
    Hcc.setZero();
    gc.setZero();
    for (int p = 0; p < n_points; ++p) {
      Hpp[static_cast<size_t>(p)].setZero();
      gp[static_cast<size_t>(p)].setZero();
      W[static_cast<size_t>(p)].clear();
      for (int oi : of_point[static_cast<size_t>(p)]) addObservation(T_cw, points, p, oi);
    }
  }

  void addObservation(const std::vector<Eigen::Isometry3d>& T_cw,
                      const std::vector<Eigen::Vector3d>& points, int p, int oi) {
    const BundleObservation& ob = observations[static_cast<size_t>(oi)];
    Eigen::Vector3d e;
    int rows = 0;
    Eigen::Matrix<double, 3, 6> Jc;
    Eigen::Matrix3d Jx;
    if (!residual(camera, T_cw[static_cast<size_t>(ob.camera)], points[static_cast<size_t>(p)], ob,
                  baseline, &e, &rows, &Jc, &Jx))
      return;
    if (rows == 2) {
      e(2) = 0;
      Jc.row(2).setZero();
      Jx.row(2).setZero();
    }
    const double n = e.norm();
    const double w = n <= delta ? 1.0 : delta / n;
    Hpp[static_cast<size_t>(p)] += w * Jx.transpose() * Jx;
    gp[static_cast<size_t>(p)] += w * Jx.transpose() * e;
    const int f = free_index[static_cast<size_t>(ob.camera)];
    if (f < 0) return;
    Hcc.block<6, 6>(6 * f, 6 * f) += w * Jc.transpose() * Jc;
    gc.segment<6>(6 * f) += w * Jc.transpose() * e;
    auto& blocks = W[static_cast<size_t>(p)];
    const Matrix63d Wb = w * Jc.transpose() * Jx;
    bool merged = false;
    for (auto& b : blocks)
      if (b.first == f) {
        b.second += Wb;
        merged = true;
      }
    if (!merged) blocks.emplace_back(f, Wb);
  }

  // The damped step: the cameras from the reduced system, then every point; false when the
  // solve is not finite.
  bool step(double lambda, const std::vector<Eigen::Isometry3d>& T_cw,
            const std::vector<Eigen::Vector3d>& points, std::vector<Eigen::Isometry3d>& T_new,
            std::vector<Eigen::Vector3d>& X_new) const {
    Eigen::MatrixXd S = Hcc;
    Eigen::VectorXd rhs = -gc;
    for (int i = 0; i < 6 * n_free; ++i) S(i, i) += lambda * (1.0 + S(i, i));
    std::vector<Eigen::Matrix3d> Hinv(static_cast<size_t>(n_points));
    for (int p = 0; p < n_points; ++p) {
      Eigen::Matrix3d H = Hpp[static_cast<size_t>(p)];
      for (int i = 0; i < 3; ++i) H(i, i) += lambda * (1.0 + H(i, i)) + 1e-9;
      Hinv[static_cast<size_t>(p)] = H.inverse();
      const auto& blocks = W[static_cast<size_t>(p)];
      for (const auto& a : blocks) {
        const Matrix63d WH = a.second * Hinv[static_cast<size_t>(p)];
        rhs.segment<6>(6 * a.first) += WH * gp[static_cast<size_t>(p)];
        for (const auto& b : blocks)
          S.block<6, 6>(6 * a.first, 6 * b.first) -= WH * b.second.transpose();
      }
    }
    Eigen::VectorXd dc = Eigen::VectorXd::Zero(6 * n_free);
    if (n_free > 0) dc = S.ldlt().solve(rhs);
    if (!dc.allFinite()) return false;
    T_new = T_cw;
    for (int c = 0; c < n_cams; ++c) {
      const int f = free_index[static_cast<size_t>(c)];
      if (f >= 0)
        T_new[static_cast<size_t>(c)] = expSe3(dc.segment<6>(6 * f)) * T_cw[static_cast<size_t>(c)];
    }
    X_new = points;
    for (int p = 0; p < n_points; ++p) {
      Eigen::Vector3d r = -gp[static_cast<size_t>(p)];
      for (const auto& a : W[static_cast<size_t>(p)])
        r -= a.second.transpose() * dc.segment<6>(6 * a.first);
      const Eigen::Vector3d dp = Hinv[static_cast<size_t>(p)] * r;
      if (dp.allFinite()) X_new[static_cast<size_t>(p)] += dp;
    }
    return true;
  }
};

}  // namespace

BundleResult bundleAdjust(const Pinhole& camera, std::vector<Eigen::Isometry3d>& T_world_camera,
                          const std::vector<char>& fixed, std::vector<Eigen::Vector3d>& points,
                          const std::vector<BundleObservation>& observations,
                          const BundleOptions& options) {
  BundleResult result;
  const int n_cams = static_cast<int>(T_world_camera.size());
  BundleProblem problem(camera, n_cams, fixed, static_cast<int>(points.size()), observations,
                        options);
  std::vector<Eigen::Isometry3d> T_cw(static_cast<size_t>(n_cams));
  for (int c = 0; c < n_cams; ++c)
    T_cw[static_cast<size_t>(c)] = T_world_camera[static_cast<size_t>(c)].inverse();
  double sq = 0;
  int count = 0;
  double current = problem.cost(T_cw, points, &sq, &count);
  result.initial_rms_px = count ? std::sqrt(sq / count) : 0;
  result.final_rms_px = result.initial_rms_px;
  double lambda = 1e-4;
  for (int it = 0; it < options.iterations; ++it) {
    problem.linearize(T_cw, points);
    // Damped solve, retried with more damping until the cost falls.
    bool improved = false;
    for (int attempt = 0; attempt < 6 && !improved; ++attempt) {
      std::vector<Eigen::Isometry3d> T_new;
      std::vector<Eigen::Vector3d> X_new;
      if (!problem.step(lambda, T_cw, points, T_new, X_new)) {
        lambda *= 10;
        continue;
      }
      double sq_new = 0;
      int count_new = 0;
      const double next = problem.cost(T_new, X_new, &sq_new, &count_new);
      if (next < current) {
        const bool converged = current - next < 1e-8 * current;
        T_cw.swap(T_new);
        points.swap(X_new);
        current = next;
        result.final_rms_px = count_new ? std::sqrt(sq_new / count_new) : 0;
        lambda = std::max(lambda / 10, 1e-9);
        improved = true;
        if (converged) it = options.iterations;  // leave after this one
      } else {
        lambda *= 10;
      }
    }
    ++result.iterations;
    if (!improved) break;
  }
  for (int c = 0; c < n_cams; ++c)
    if (problem.free_index[static_cast<size_t>(c)] >= 0)
      T_world_camera[static_cast<size_t>(c)] = T_cw[static_cast<size_t>(c)].inverse();
  return result;
}

Eigen::Matrix<double, 6, 1> edgeResidual(const std::vector<Eigen::Isometry3d>& T_world_node,
                                         const PoseGraphEdge& edge) {
  const Eigen::Isometry3d E = edge.T_from_to.inverse() *
                              T_world_node[static_cast<size_t>(edge.from)].inverse() *
                              T_world_node[static_cast<size_t>(edge.to)];
  const Eigen::AngleAxisd aa(E.rotation());
  Vector6d r;
  r.head<3>() = E.translation();
  r.tail<3>() = aa.angle() * aa.axis();
  return r;
}

PoseGraphResult optimizePoseGraph(std::vector<Eigen::Isometry3d>& T_world_node,
                                  const std::vector<PoseGraphEdge>& edges,
                                  const std::vector<char>& fixed, int iterations) {
  PoseGraphResult result;
  const int n = static_cast<int>(T_world_node.size());
  std::vector<int> free_index(static_cast<size_t>(n), -1);
  int n_free = 0;
  for (int i = 0; i < n; ++i)
    if (!(i < static_cast<int>(fixed.size()) && fixed[static_cast<size_t>(i)]))
      free_index[static_cast<size_t>(i)] = n_free++;
  auto valid = [&](const PoseGraphEdge& e) {
    return e.from >= 0 && e.from < n && e.to >= 0 && e.to < n && e.from != e.to;
  };
  auto cost = [&](const std::vector<Eigen::Isometry3d>& T) {
    double c = 0;
    for (const PoseGraphEdge& e : edges)
      if (valid(e)) c += e.weight * edgeResidual(T, e).squaredNorm();
    return c;
  };
  double current = cost(T_world_node);
  result.initial_cost = result.final_cost = current;
  if (n_free == 0) return result;
  double lambda = 1e-6;
  const double h = 1e-7;
  for (int it = 0; it < iterations; ++it) {
    // Gauss-Newton normal equations with numeric Jacobians of each edge with respect to the right
    // perturbation T_world_node * exp(d) of its two nodes.
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd g = Eigen::VectorXd::Zero(6 * n_free);
    std::vector<Eigen::Isometry3d> T = T_world_node;
    for (const PoseGraphEdge& e : edges) {
      if (!valid(e)) continue;
      const Vector6d r0 = edgeResidual(T, e);
      Eigen::Matrix<double, 6, 12> J = Eigen::Matrix<double, 6, 12>::Zero();
      const int nodes[2] = {e.from, e.to};
      for (int s = 0; s < 2; ++s) {
        const int node = nodes[s];
        if (free_index[static_cast<size_t>(node)] < 0) continue;
        const Eigen::Isometry3d keep = T[static_cast<size_t>(node)];
        for (int k = 0; k < 6; ++k) {
          Vector6d d = Vector6d::Zero();
          d(k) = h;
          T[static_cast<size_t>(node)] = keep * expSe3(d);
          const Vector6d rp = edgeResidual(T, e);
          d(k) = -h;
          T[static_cast<size_t>(node)] = keep * expSe3(d);
          const Vector6d rm = edgeResidual(T, e);
          J.col(6 * s + k) = (rp - rm) / (2 * h);
        }
        T[static_cast<size_t>(node)] = keep;
      }
      for (int a = 0; a < 2; ++a) {
        const int fa = free_index[static_cast<size_t>(nodes[a])];
        if (fa < 0) continue;
        const auto Ja = J.block<6, 6>(0, 6 * a);
        g.segment<6>(6 * fa) += e.weight * Ja.transpose() * r0;
        for (int b = 0; b < 2; ++b) {
          const int fb = free_index[static_cast<size_t>(nodes[b])];
          if (fb < 0) continue;
          const Matrix6d Hab = e.weight * Ja.transpose() * J.block<6, 6>(0, 6 * b);
          for (int i = 0; i < 6; ++i)
            for (int j = 0; j < 6; ++j) triplets.emplace_back(6 * fa + i, 6 * fb + j, Hab(i, j));
        }
      }
    }
    Eigen::SparseMatrix<double> H(6 * n_free, 6 * n_free);
    H.setFromTriplets(triplets.begin(), triplets.end());
    bool improved = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      Eigen::SparseMatrix<double> A = H;
      for (int i = 0; i < 6 * n_free; ++i)
        A.coeffRef(i, i) += lambda * (1.0 + A.coeff(i, i)) + 1e-12;
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
      if (solver.info() != Eigen::Success) {
        lambda *= 10;
        continue;
      }
      const Eigen::VectorXd d = solver.solve(-g);
      if (!d.allFinite()) {
        lambda *= 10;
        continue;
      }
      std::vector<Eigen::Isometry3d> T_new = T_world_node;
      for (int i = 0; i < n; ++i) {
        const int f = free_index[static_cast<size_t>(i)];
        if (f >= 0)
          T_new[static_cast<size_t>(i)] =
              T_world_node[static_cast<size_t>(i)] * expSe3(d.segment<6>(6 * f));
      }
      const double next = cost(T_new);
      if (next < current) {
        const bool converged = current - next < 1e-10 * current || next < 1e-20;
        T_world_node.swap(T_new);
        current = next;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (converged) it = iterations;
      } else {
        lambda *= 10;
      }
    }
    ++result.iterations;
    if (!improved) break;
  }
  result.final_cost = current;
  return result;
}

}  // namespace lfslam
