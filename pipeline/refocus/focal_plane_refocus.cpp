// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/refocus/focal_plane_refocus.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace lfslam {

FocalPlaneRefocus::FocalPlaneRefocus(const Calibration& calibration, int reference,
                                     FocalPlaneRefocusOptions options)
    : reference_(reference), options_(options) {
  if (reference < 0 || reference >= calibration.size())
    throw std::invalid_argument("reference camera " + std::to_string(reference) +
                                " is not in the calibration");
  if (!(options.depth_m > 0) || !std::isfinite(options.depth_m))
    throw std::invalid_argument("focal plane depth must be a positive number of metres");
  const CameraModel& ref = calibration.camera(reference);
  const cv::Size size = ref.resolution;
  // Points of the focal plane, one per output pixel, in the reference camera's frame.
  std::vector<cv::Point3d> plane;
  plane.reserve(static_cast<size_t>(size.area()));
  const double z = options.depth_m;
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u)
      plane.emplace_back((u - ref.cx) / ref.fx * z, (v - ref.cy) / ref.fy * z, z);
  for (int k = 0; k < calibration.size(); ++k) {
    const Eigen::Isometry3d T = calibration.T_cam_ref(k, reference);
    std::vector<cv::Point3d> in_k(plane.size());
    for (size_t i = 0; i < plane.size(); ++i) {
      const Eigen::Vector3d p = T * Eigen::Vector3d(plane[i].x, plane[i].y, plane[i].z);
      in_k[i] = cv::Point3d(p.x(), p.y(), p.z());
    }
    const std::vector<cv::Point2d> px = calibration.camera(k).project(in_k);
    cv::Mat mx(size, CV_32F), my(size, CV_32F);
    for (int i = 0; i < size.area(); ++i) {
      // Behind the camera (NaN) maps outside the image: the view does not contribute.
      const bool ok = std::isfinite(px[static_cast<size_t>(i)].x);
      mx.at<float>(i) = ok ? static_cast<float>(px[static_cast<size_t>(i)].x) : -1e6f;
      my.at<float>(i) = ok ? static_cast<float>(px[static_cast<size_t>(i)].y) : -1e6f;
    }
    // Which output pixels this view sees (the maps are fixed, so this is too).
    const cv::Size raw = calibration.camera(k).resolution;
    sees_.push_back((mx >= 0) & (my >= 0) & (mx <= raw.width - 1) & (my <= raw.height - 1));
    map_x_.push_back(mx);
    map_y_.push_back(my);
    resolution_.push_back(raw);
  }
}

cv::Mat FocalPlaneRefocus::refocus(const std::vector<cv::Mat>& images,
                                   const std::vector<bool>& usable) const {
  if (images.size() != map_x_.size() || usable.size() != map_x_.size())
    throw std::invalid_argument("refocus needs one image and one usable flag per camera");
  const cv::Size size = map_x_[0].size();
  int type = -1;
  for (size_t k = 0; k < images.size(); ++k)
    if (usable[k]) type = images[k].type();
  if (type < 0)
    return cv::Mat::zeros(size, images[static_cast<size_t>(reference_)].empty()
                                    ? CV_8UC3
                                    : images[static_cast<size_t>(reference_)].type());
  const int channels = CV_MAT_CN(type);
  cv::Mat sum = cv::Mat::zeros(size, CV_32FC(channels)), count = cv::Mat::zeros(size, CV_32F);
  cv::Mat warped, warped_f;
  for (size_t k = 0; k < images.size(); ++k) {
    if (!usable[k]) continue;
    if (images[k].type() != type)
      throw std::invalid_argument("refocus: views differ in pixel type");
    if (images[k].size() != resolution_[k])
      throw std::invalid_argument("refocus: camera " + std::to_string(k) +
                                  "'s image size differs from its calibration");
    cv::remap(images[k], warped, map_x_[k], map_y_[k], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    warped.convertTo(warped_f, CV_32F);
    cv::add(sum, warped_f, sum, sees_[k]);
    cv::add(count, 1.0, count, sees_[k]);
  }
  cv::Mat denom;
  cv::max(count, 1.0, denom);
  std::vector<cv::Mat> planes;
  cv::split(sum, planes);
  for (cv::Mat& p : planes) cv::divide(p, denom, p);
  cv::Mat mean, out;
  cv::merge(planes, mean);
  mean.convertTo(out, CV_MAT_DEPTH(type) == CV_8U ? CV_8UC(channels) : type);
  return out;
}

cv::Mat FocalPlaneRefocus::undistortReference(const cv::Mat& image) const {
  // The reference camera's own map is its undistortion map: its plane points are on its rays.
  cv::Mat out;
  cv::remap(image, out, map_x_[static_cast<size_t>(reference_)],
            map_y_[static_cast<size_t>(reference_)], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

}  // namespace lfslam
