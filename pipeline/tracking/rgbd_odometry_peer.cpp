// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/tracking/rgbd_odometry_peer.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include "pipeline/core/image.h"

namespace lfslam {

struct RgbdOdometryPeer::Impl {
  cv::Ptr<cv::rgbd::RgbdOdometry> odometry;
  cv::Mat previous_image, previous_depth, previous_mask;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  int losses = 0;
};

RgbdOdometryPeer::RgbdOdometryPeer(const cv::Matx33d& camera_matrix,
                                   const RgbdOdometryPeerOptions& o)
    : impl_(std::make_unique<Impl>()) {
  if (!(o.min_depth_m >= 0 && o.max_depth_m > o.min_depth_m && o.max_depth_diff_m > 0 &&
        o.max_points_part > 0 && o.max_points_part <= 1))
    throw std::invalid_argument("RgbdOdometryPeerOptions: out of range");
  impl_->odometry = cv::rgbd::RgbdOdometry::create(
      cv::Mat(cv::Matx33f(camera_matrix)), static_cast<float>(o.min_depth_m),
      static_cast<float>(o.max_depth_m), static_cast<float>(o.max_depth_diff_m), std::vector<int>(),
      std::vector<float>(), static_cast<float>(o.max_points_part));
}

RgbdOdometryPeer::~RgbdOdometryPeer() = default;

int RgbdOdometryPeer::losses() const { return impl_->losses; }

RgbdOdometryPeerResult RgbdOdometryPeer::track(const cv::Mat& image, const cv::Mat& depth,
                                               const cv::Mat& mask) {
  const auto start = std::chrono::steady_clock::now();
  if (image.empty() || image.depth() != CV_8U || depth.type() != CV_32FC1 ||
      depth.size() != image.size() ||
      (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != image.size())))
    throw std::invalid_argument(
        "RgbdOdometryPeer::track: an 8-bit image, a CV_32FC1 depth and a CV_8UC1 mask of one "
        "size");
  const cv::Mat gray = toGray(image).clone();
  // RgbdOdometry takes NaN as unknown depth; the front-ends write 0 there.
  cv::Mat z = depth.clone();
  z.setTo(std::numeric_limits<float>::quiet_NaN(), depth <= 0);
  cv::Mat use = z > 0;  // known depth (NaN compares false)
  if (!mask.empty()) use &= mask;

  RgbdOdometryPeerResult r;
  Impl& s = *impl_;
  if (!s.previous_image.empty()) {
    // src = this snapshot, dst = the previous one: Rt takes this camera's points into the
    // previous camera (dst_p = Rt src_p), i.e. T_previous_current, as OpenCV's own evaluation
    // sample chains it.
    cv::Mat Rt;
    bool ok = false;
    try {
      ok = s.odometry->compute(gray, z, use, s.previous_image, s.previous_depth, s.previous_mask,
                               Rt);
    } catch (const cv::Exception&) {
      ok = false;  // too few valid pixels on some pyramid level throws rather than returns
    }
    if (ok && Rt.rows == 4 && Rt.cols == 4) {
      Eigen::Matrix4d m;
      cv::cv2eigen(Rt, m);
      const Eigen::Isometry3d T_previous_current(m);
      s.T_world_camera = s.T_world_camera * T_previous_current;
    } else {
      r.lost = true;
      ++s.losses;
    }
  }
  s.previous_image = gray;
  s.previous_depth = z;
  s.previous_mask = use;
  r.T_world_camera = s.T_world_camera;
  r.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace lfslam
