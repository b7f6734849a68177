// SPDX-License-Identifier: GPL-3.0-or-later
// Calibration of a camera array in Kalibr's camchain.yaml format.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace lfslam {

/// A calibration file that cannot be used; what() names the file, the key and the reason.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Lens distortion models of Kalibr's pinhole camera.
enum class DistortionModel {
  kRadTan,       ///< k1 k2 r1 r2 (OpenCV's k1 k2 p1 p2); Kalibr "radtan".
  kEquidistant,  ///< k1 k2 k3 k4 (OpenCV's cv::fisheye); Kalibr "equidistant".
};

/// Kalibr's name of a distortion model ("radtan", "equidistant").
const char* toString(DistortionModel model);

/// One pinhole camera: intrinsics, distortion and the bookkeeping Kalibr keeps.
struct CameraModel {
  std::string label = "cam0";  ///< Kalibr key of the camera, e.g. "cam0".
  cv::Size resolution;         ///< Image size in pixels.
  double fx = 0;               ///< Focal length along x, pixels.
  double fy = 0;               ///< Focal length along y, pixels.
  double cx = 0;  ///< Principal point x, pixels (OpenCV convention: pixel centres at integers).
  double cy = 0;  ///< Principal point y, pixels.
  DistortionModel distortion_model = DistortionModel::kRadTan;  ///< Lens model.
  cv::Vec4d distortion;       ///< Coefficients in Kalibr order for distortion_model.
  std::string rostopic;       ///< Kalibr's rostopic, kept for round trips.
  std::vector<int> overlaps;  ///< Kalibr's cam_overlaps, kept for round trips.

  /// The 3x3 camera matrix.
  cv::Matx33d cameraMatrix() const;
  /// Projects points in this camera's frame to distorted pixels. Points with z <= 0 give NaN.
  std::vector<cv::Point2d> project(const std::vector<cv::Point3d>& points_cam) const;
  /// Undistorts pixels to normalised image coordinates (x/z, y/z) of their rays.
  std::vector<cv::Point2d> unproject(const std::vector<cv::Point2d>& pixels) const;
  /// Normalised ray coordinates (x/z, y/z) for every pixel, CV_64FC2 of the camera's resolution.
  cv::Mat normalizedRayMap() const;
  /// Maps for cv::remap that undistort this camera's images into a pinhole image with
  /// camera matrix `new_camera_matrix` and size `new_size` (CV_32FC1 x and y maps).
  void undistortMaps(const cv::Matx33d& new_camera_matrix, cv::Size new_size, cv::Mat& map_x,
                     cv::Mat& map_y) const;
};

/// A rigid array of calibrated cameras. Camera k's pose is kept relative to camera 0 and can be
/// re-based on any camera as the reference.
class Calibration {
 public:
  Calibration() = default;
  /// `T_cam_cam0[k]` maps points from camera 0's frame to camera k's (identity for k = 0).
  Calibration(std::vector<CameraModel> cameras, std::vector<Eigen::Isometry3d> T_cam_cam0);

  /// Reads a Kalibr camchain.yaml; throws CalibrationError naming the file, key and reason.
  static Calibration loadKalibr(const std::filesystem::path& file);
  /// Parses camchain YAML text; `source` names it in error messages.
  static Calibration parseKalibr(const std::string& yaml_text, const std::string& source);
  /// Writes a Kalibr camchain.yaml that loadKalibr reads back to the same calibration.
  void saveKalibr(const std::filesystem::path& file) const;
  /// The camchain YAML text.
  std::string toKalibrYaml() const;

  /// Number of cameras.
  int size() const { return static_cast<int>(cameras_.size()); }
  /// Camera k's model; k in [0, size()).
  const CameraModel& camera(int k) const;
  /// Maps points from camera `from`'s frame to camera `to`'s.
  Eigen::Isometry3d transform(int to, int from) const;
  /// Camera k's frame relative to the reference camera: p_k = T_cam_ref(k, ref) * p_ref.
  Eigen::Isometry3d T_cam_ref(int k, int ref) const { return transform(k, ref); }

 private:
  std::vector<CameraModel> cameras_;
  std::vector<Eigen::Isometry3d> T_cam_cam0_;
  // T_cn_cnm1 as read from the file (k = 0: identity), written back verbatim: recomputing it from
  // the chained poses is off in the last bits, and a round trip must give identical doubles.
  std::vector<Eigen::Isometry3d> T_cn_cnm1_;
};

}  // namespace lfslam
