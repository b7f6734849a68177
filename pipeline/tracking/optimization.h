// SPDX-License-Identifier: GPL-3.0-or-later
// The tracker's back-end optimisers, Eigen only: a bundle adjustment of camera poses and points
// (RGB-D reprojection with a depth term, Huber kernel, Levenberg-Marquardt with the points
// eliminated by the Schur complement) and an SE(3) pose-graph optimisation (Levenberg-Marquardt,
// sparse Cholesky) for loop closure.
#pragma once

#include <vector>

#include <Eigen/Geometry>

namespace lfslam {

/// A pinhole camera without distortion.
struct Pinhole {
  double fx = 1, fy = 1, cx = 0, cy = 0;
};

/// One observation of a point by a camera: its pixel and, if known (> 0), its measured depth.
struct BundleObservation {
  int camera = 0;            ///< Index into the cameras.
  int point = 0;             ///< Index into the points.
  Eigen::Vector2d uv{0, 0};  ///< Measured pixel.
  double depth_m = 0;        ///< Measured z-depth, m; 0: none (pixel term only).
};

struct BundleOptions {
  int iterations = 10;             ///< Levenberg-Marquardt iterations at most.
  double huber_px = 2.5;           ///< Huber threshold on an observation's error norm, px.
  double depth_baseline_m = 0.08;  ///< The depth term is that of a virtual stereo pair with this
                                   ///< baseline (ORB-SLAM2's RGB-D: u_right = u - f b / z), px.
};

struct BundleResult {
  int iterations = 0;         ///< Iterations run.
  double initial_rms_px = 0;  ///< RMS of the observations' error norms before, px.
  double final_rms_px = 0;    ///< ... and after.
};

/// Refines `T_world_camera` (those not `fixed`) and `points` (world, m) to minimise the robust
/// reprojection error of `observations`. `fixed`: one flag per camera (at least one camera
/// should be fixed, or the gauge is free). Observations behind a camera are ignored.
BundleResult bundleAdjust(const Pinhole& camera, std::vector<Eigen::Isometry3d>& T_world_camera,
                          const std::vector<char>& fixed, std::vector<Eigen::Vector3d>& points,
                          const std::vector<BundleObservation>& observations,
                          const BundleOptions& options = {});

/// The error of one observation under the current estimate (2 or 3 components, px), as
/// bundleAdjust minimises it; infinite behind the camera.
double observationError(const Pinhole& camera, const Eigen::Isometry3d& T_world_camera,
                        const Eigen::Vector3d& point, const BundleObservation& observation,
                        double depth_baseline_m);

/// A relative pose measurement between two nodes: T_from_to = T_world_from^-1 * T_world_to.
struct PoseGraphEdge {
  int from = 0, to = 0;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  double weight = 1;  ///< Information scale of the whole edge.
};

struct PoseGraphResult {
  int iterations = 0;
  double initial_cost = 0;  ///< Sum of weighted squared residuals (m^2, rad^2).
  double final_cost = 0;
};

/// The 6-vector residual of an edge: translation (m) and rotation vector (rad) of
/// T_from_to^-1 * T_world_from^-1 * T_world_to.
Eigen::Matrix<double, 6, 1> edgeResidual(const std::vector<Eigen::Isometry3d>& T_world_node,
                                         const PoseGraphEdge& edge);

/// Refines the nodes that are not `fixed` (one flag per node) to fit the edges, in place.
PoseGraphResult optimizePoseGraph(std::vector<Eigen::Isometry3d>& T_world_node,
                                  const std::vector<PoseGraphEdge>& edges,
                                  const std::vector<char>& fixed, int iterations = 20);

}  // namespace lfslam
