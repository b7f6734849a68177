// The RGB-D feature tracker: ORB features of the refocused static image with the static depth,
// a map of 3-D points with descriptors from keyframes, a constant-velocity motion model,
// tracking by projecting the local map with a PnP + RANSAC fallback against the last keyframe,
// a motion-only pose refinement with a robust (Huber) kernel, and relocalisation against all
// keyframes when tracking is lost. The first snapshot's depth starts the map: no initialisation.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace lfslam {

/// Parameters of the tracker; ORB-SLAM2's feature settings by default.
struct TrackerOptions {
  int features = 1500;                 ///< ORB features per image (ORB-SLAM2: 1000-2000).
  float scale_factor = 1.2f;           ///< Scale between pyramid levels.
  int levels = 8;                      ///< Pyramid levels.
  int fast_threshold = 20;             ///< FAST threshold (ORB-SLAM2's iniThFAST).
  int fast_min_threshold = 7;          ///< FAST threshold where too few corners (minThFAST).
  double min_depth_m = 0.2;            ///< Features with depth outside [min, max] get no point.
  double max_depth_m = 12.0;           ///< Farthest depth that makes a map point, m.
  double search_radius_px = 12;        ///< Projection search window around a predicted point.
  int max_descriptor_distance = 60;    ///< Hamming distance a match may have (of 256 bits).
  float ratio = 0.85f;                 ///< Best / second best distance a match needs.
  int min_inliers = 25;                ///< Fewer pose inliers: tracking is lost.
  double inlier_px = 3.0;              ///< Reprojection error of an inlier, px.
  double keyframe_inlier_share = 0.6;  ///< New keyframe below this share of the last one's
                                       ///< tracked points.
  double keyframe_distance_m = 0.3;    ///< ... or this far from it.
  double keyframe_angle_deg = 10;      ///< ... or turned this much.
  int local_keyframes = 6;             ///< Keyframes whose points form the local map.
};

/// The tracker's state after a snapshot.
enum class TrackingState {
  kTracking,     ///< Pose from the local map.
  kRecovered,    ///< Pose from the PnP fallback against the last keyframe.
  kRelocalized,  ///< Lost before; found again against a keyframe.
  kLost,         ///< No pose; the motion model's prediction is reported.
};
/// "tracking", "recovered", "relocalized", "lost".
const char* toString(TrackingState state);

/// What track() found.
struct TrackingResult {
  TrackingState state = TrackingState::kLost;                        ///< How the pose was found.
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();  ///< Camera to world.
  int features = 0;                                                  ///< ORB features of the image.
  int matches = 0;            ///< Map points matched before the pose.
  int inliers = 0;            ///< Matches consistent with the pose.
  bool new_keyframe = false;  ///< This snapshot became a keyframe.
  int map_points = 0;         ///< Points in the map after this snapshot.
  double ms = 0;              ///< Time taken, ms.
};

class RgbdTracker {
 public:
  /// `camera_matrix`: the pinhole camera of the images (undistorted). Throws
  /// std::invalid_argument for options out of range.
  RgbdTracker(const cv::Matx33d& camera_matrix, const TrackerOptions& options = {});
  ~RgbdTracker();

  /// One snapshot: 8-bit image (gray or BGR) and CV_32FC1 z-depth in m (0 or NaN: unknown),
  /// the same size. The first call starts the map at the identity pose (world = first camera).
  /// `mask` (optional, CV_8UC1 of the image's size): features only where it is non-zero.
  /// `time_s` (optional): the snapshot's time; with it the motion model scales its prediction
  /// to the time since the last snapshot (snapshots dropped upstream), without it assumes
  /// evenly spaced snapshots.
  TrackingResult track(const cv::Mat& image, const cv::Mat& depth, const cv::Mat& mask = {},
                       double time_s = std::numeric_limits<double>::quiet_NaN());

  /// Keyframes so far.
  int keyframeCount() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
