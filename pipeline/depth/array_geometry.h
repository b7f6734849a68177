// SPDX-License-Identifier: GPL-3.0-or-later
// The geometry of a calibrated linear array for multi-view matching: generalized disparity and
// the plane-induced homographies between the (undistorted, pinhole) views.
//
// Generalized disparity d of a pixel of view i is its inverse depth scaled by a constant S:
// d = S / Z_i with S = disparityScale() = f_ref * b_unit (f_ref: the reference camera's fx,
// b_unit: the distance from the reference camera to its nearest view in the set). For a
// rectified array, d is the ordinary disparity in pixels against the nearest view. The pixel p of
// view i at disparity d lands in view j at
//   x_j ~ A_ji p + d * c_ji,  A_ji = K_j R_ji K_i^-1,  c_ji = K_j t_ji / S
// (the paper's generalized disparity, docs/method.md, with the third row of K_i^-1 p equal to 1 for
// pinhole K_i), so any calibrated array, any K >= 2 and any reference camera work, rectified or
// not.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/calibration.h"

namespace lfslam {

/// How pixels of view `from` map into view `to` as a function of their disparity.
struct ViewWarp {
  cv::Matx33f A;  ///< K_to R K_from^-1: where a pixel at infinite depth lands (homogeneous).
  cv::Vec3f c;    ///< K_to t / S: added d times to A p before dehomogenising.

  /// The position in view `to` of pixel (u, v) of view `from` at disparity d. Float arithmetic in
  /// this exact order; the OpenCL kernels repeat it so both agree bit for bit.
  cv::Point2f apply(float u, float v, float d) const {
    const float x = A(0, 0) * u + A(0, 1) * v + A(0, 2) + d * c[0];
    const float y = A(1, 0) * u + A(1, 1) * v + A(1, 2) + d * c[1];
    const float z = A(2, 0) * u + A(2, 1) * v + A(2, 2) + d * c[2];
    return {x / z, y / z};
  }
  /// The homogeneous third coordinate z of apply() (the depth ratio Z_to / Z_from).
  float depthRatio(float u, float v, float d) const {
    return A(2, 0) * u + A(2, 1) * v + A(2, 2) + d * c[2];
  }
};

/// A subset of the calibrated cameras, in array order, with one reference among them.
/// All images handled with it are the undistorted pinhole images of the cameras (same camera
/// matrix, no distortion): see undistortMaps().
class ArrayGeometry {
 public:
  /// `cameras`: calibration indices of the views, at least 2, distinct; `reference_camera`: one of
  /// them. Throws std::invalid_argument naming the camera otherwise, or when the reference has no
  /// view at a non-zero distance.
  ArrayGeometry(const Calibration& calibration, std::vector<int> cameras, int reference_camera);
  /// All cameras of the calibration.
  ArrayGeometry(const Calibration& calibration, int reference_camera);

  /// Number of views K.
  int viewCount() const { return static_cast<int>(cameras_.size()); }
  /// Index (into the views) of the reference.
  int referenceView() const { return reference_view_; }
  /// Calibration index of view k.
  int camera(int view) const { return cameras_.at(static_cast<size_t>(view)); }
  /// View k's camera model (with its distortion, as calibrated).
  const CameraModel& model(int view) const { return models_.at(static_cast<size_t>(view)); }
  /// View k's image size.
  cv::Size size(int view) const { return model(view).resolution; }
  /// S = f_ref * b_unit, px * m: depth Z = S / d.
  double disparityScale() const { return scale_; }
  /// b_unit, m.
  double unitBaseline() const { return unit_baseline_; }
  /// Distance of view k's centre from the reference's along the array, in units of b_unit,
  /// signed by the x axis of the reference camera (for messages and ordering).
  double offset(int view) const { return offsets_.at(static_cast<size_t>(view)); }

  /// The warp from view `from` to view `to`.
  const ViewWarp& warp(int to, int from) const {
    return warps_[static_cast<size_t>(to * viewCount() + from)];
  }
  /// The disparity, in view `to`, of the point at pixel (u, v) of view `from` with disparity d
  /// (d / depthRatio), and its pixel there. NaN when the point is behind view `to`.
  float transferDisparity(int to, int from, cv::Point2f p, float d, cv::Point2f* pixel) const;

  /// Depth (m) of disparity d; +inf for d <= 0.
  double depthOf(double disparity) const;
  /// Disparity of depth z (m).
  double disparityOf(double depth_m) const { return scale_ / depth_m; }

  /// Maps for cv::remap from view k's raw image to its pinhole image (same K, same size).
  void undistortMaps(int view, cv::Mat& map_x, cv::Mat& map_y) const;
  /// True when no view has lens distortion (the raw images are already pinhole).
  bool distortionFree() const;
  /// The calibration of just these views, view k as its camera k (for code that takes one).
  Calibration subsetCalibration() const;

 private:
  std::vector<int> cameras_;
  std::vector<CameraModel> models_;
  int reference_view_ = 0;
  double scale_ = 0, unit_baseline_ = 0;
  std::vector<double> offsets_;
  std::vector<ViewWarp> warps_;                  // to * K + from
  std::vector<Eigen::Isometry3d> T_view_view0_;  // view k's frame from view 0's
};

}  // namespace lfslam
