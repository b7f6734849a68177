// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/array_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace lfslam {
namespace {

cv::Matx33d inverseCameraMatrix(const CameraModel& m) {
  return cv::Matx33d(1 / m.fx, 0, -m.cx / m.fx, 0, 1 / m.fy, -m.cy / m.fy, 0, 0, 1);
}

}  // namespace

ArrayGeometry::ArrayGeometry(const Calibration& calibration, int reference_camera)
    : ArrayGeometry(
          calibration,
          [&] {
            std::vector<int> all(static_cast<size_t>(calibration.size()));
            std::iota(all.begin(), all.end(), 0);
            return all;
          }(),
          reference_camera) {}

ArrayGeometry::ArrayGeometry(const Calibration& calibration, std::vector<int> cameras,
                             int reference_camera)
    : cameras_(std::move(cameras)) {
  if (cameras_.size() < 2)
    throw std::invalid_argument("the array needs at least 2 views, got " +
                                std::to_string(cameras_.size()));
  for (size_t i = 0; i < cameras_.size(); ++i) {
    const int cam = cameras_[i];
    if (cam < 0 || cam >= calibration.size())
      throw std::invalid_argument("camera " + std::to_string(cam) +
                                  " is not in the calibration (it has " +
                                  std::to_string(calibration.size()) + ")");
    if (std::find(cameras_.begin(), cameras_.begin() + static_cast<long>(i), cam) !=
        cameras_.begin() + static_cast<long>(i))
      throw std::invalid_argument("camera " + std::to_string(cam) + " is listed twice");
    models_.push_back(calibration.camera(cam));
  }
  const auto ref_it = std::find(cameras_.begin(), cameras_.end(), reference_camera);
  if (ref_it == cameras_.end())
    throw std::invalid_argument("reference camera " + std::to_string(reference_camera) +
                                " is not one of the views");
  reference_view_ = static_cast<int>(ref_it - cameras_.begin());

  // b_unit: the nearest view's distance from the reference.
  const int K = viewCount();
  std::vector<Eigen::Vector3d> centres(static_cast<size_t>(K));
  unit_baseline_ = std::numeric_limits<double>::infinity();
  for (int k = 0; k < K; ++k) {
    const Eigen::Isometry3d T_k_ref = calibration.T_cam_ref(camera(k), reference_camera);
    centres[static_cast<size_t>(k)] = T_k_ref.inverse().translation();  // in the ref frame
    const double dist = centres[static_cast<size_t>(k)].norm();
    if (k != reference_view_) {
      if (!(dist > 1e-9))
        throw std::invalid_argument("camera " + std::to_string(camera(k)) +
                                    " sits at the reference camera's centre: no baseline");
      unit_baseline_ = std::min(unit_baseline_, dist);
    }
  }
  scale_ = models_[static_cast<size_t>(reference_view_)].fx * unit_baseline_;
  for (int k = 0; k < K; ++k)
    offsets_.push_back(centres[static_cast<size_t>(k)].x() / unit_baseline_);

  for (int k = 0; k < K; ++k) T_view_view0_.push_back(calibration.transform(camera(k), camera(0)));
  warps_.resize(static_cast<size_t>(K * K));
  for (int to = 0; to < K; ++to) {
    for (int from = 0; from < K; ++from) {
      const Eigen::Isometry3d T = calibration.transform(camera(to), camera(from));
      cv::Matx33d R;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R(r, c) = T.linear()(r, c);
      const cv::Vec3d t(T.translation().x(), T.translation().y(), T.translation().z());
      const cv::Matx33d K_to = model(to).cameraMatrix();
      const cv::Matx33d A = K_to * R * inverseCameraMatrix(model(from));
      const cv::Vec3d c = (K_to * t) * (1.0 / scale_);
      ViewWarp& w = warps_[static_cast<size_t>(to * K + from)];
      w.A = cv::Matx33f(A);
      w.c = cv::Vec3f(c);
    }
  }
}

float ArrayGeometry::transferDisparity(int to, int from, cv::Point2f p, float d,
                                       cv::Point2f* pixel) const {
  const ViewWarp& w = warp(to, from);
  const float ratio = w.depthRatio(p.x, p.y, d);
  if (!(ratio > 0)) return std::numeric_limits<float>::quiet_NaN();
  if (pixel) *pixel = w.apply(p.x, p.y, d);
  return d / ratio;
}

double ArrayGeometry::depthOf(double disparity) const {
  return disparity > 0 ? scale_ / disparity : std::numeric_limits<double>::infinity();
}

void ArrayGeometry::undistortMaps(int view, cv::Mat& map_x, cv::Mat& map_y) const {
  const CameraModel& m = model(view);
  m.undistortMaps(m.cameraMatrix(), m.resolution, map_x, map_y);
}

Calibration ArrayGeometry::subsetCalibration() const { return Calibration(models_, T_view_view0_); }

bool ArrayGeometry::distortionFree() const {
  return std::all_of(models_.begin(), models_.end(),
                     [](const CameraModel& m) { return m.distortion == cv::Vec4d(0, 0, 0, 0); });
}

}  // namespace lfslam
