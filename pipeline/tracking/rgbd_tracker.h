// SPDX-License-Identifier: GPL-3.0-or-later
// The RGB-D feature tracker: ORB features of the refocused static image with the static depth,
// a map of 3-D points with descriptors from keyframes, a constant-velocity motion model,
// tracking by projecting the local map with a PnP + RANSAC fallback against the last keyframe,
// a motion-only pose refinement with a robust (Huber) kernel, and relocalisation against all
// keyframes when tracking is lost. The first snapshot's depth starts the map: no initialisation.
// Each new keyframe runs a local bundle adjustment over the newest keyframes and their points,
// then looks for a loop: its ORB descriptors against old keyframes outside the local window, a
// PnP + RANSAC check, and an SE(3) pose-graph optimisation over all keyframes that corrects the
// trajectory and moves the map points with their keyframes. The map stays bounded on a long run:
// a keyframe made where an older one is (a revisit) is dropped once it leaves the local window,
// and beyond max_keyframes the map is thinned where it is densest.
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
  int features = 1500;                   ///< ORB features per image (ORB-SLAM2: 1000-2000).
  float scale_factor = 1.2f;             ///< Scale between pyramid levels.
  int levels = 8;                        ///< Pyramid levels.
  int fast_threshold = 20;               ///< FAST threshold (ORB-SLAM2's iniThFAST).
  int fast_min_threshold = 7;            ///< FAST threshold where too few corners (minThFAST).
  double min_depth_m = 0.2;              ///< Features with depth outside [min, max] get no point.
  double max_depth_m = 12.0;             ///< Farthest depth that makes a map point, m.
  double search_radius_px = 12;          ///< Projection search window around a predicted point.
  int max_descriptor_distance = 60;      ///< Hamming distance a match may have (of 256 bits).
  float ratio = 0.85f;                   ///< Best / second best distance a match needs.
  int min_inliers = 25;                  ///< Fewer pose inliers: tracking is lost.
  double inlier_px = 3.0;                ///< Reprojection error of an inlier, px.
  double keyframe_inlier_share = 0.6;    ///< New keyframe below this share of the last one's
                                         ///< tracked points.
  double keyframe_distance_m = 0.3;      ///< ... or this far from it.
  double keyframe_angle_deg = 10;        ///< ... or turned this much.
  int local_keyframes = 6;               ///< Keyframes whose points form the local map.
  bool local_ba = true;                  ///< Bundle-adjust the local window at each new keyframe.
  int local_ba_keyframes = 6;            ///< Keyframes the local BA refines (older ones fixed).
  int local_ba_iterations = 5;           ///< Levenberg-Marquardt iterations of a local BA.
  double depth_baseline_m = 0.5;         ///< Weight of depth in the BA: a virtual stereo baseline.
  bool loop_closure = true;              ///< Detect revisited places and correct the trajectory.
  int loop_min_separation = 20;          ///< Keyframes between a loop candidate and the newest.
  double loop_min_path_m = 5.0;          ///< ... and path travelled between them, m.
  int loop_min_inliers = 60;             ///< PnP inliers that confirm a loop.
  int loop_candidates = 3;               ///< Best-scoring old keyframes checked geometrically.
  int loop_cooldown = 5;                 ///< Keyframes after a closed loop before the next check.
  double loop_max_drift = 0.02;          ///< A loop may move the newest keyframe by at most this
                                         ///< share of the path since the old one (odometry drift:
                                         ///< RTE 0.3-0.7 %), ...
  double loop_max_drift_floor_m = 0.05;  ///< ... or this much, m; a larger move is a wrong match.
  bool cull_revisits = true;       ///< Drop a keyframe made where an older one is (a revisit).
  int max_keyframes = 400;         ///< Cap on the map; beyond it, thinned where densest (0: none).
  bool keep_trajectory = true;     ///< Record every snapshot for trajectory() (off: O(1) memory).
  bool background_mapping = true;  ///< A keyframe's BA, loop search and culling on a thread,
                                   ///< until the next track() call (same results either way).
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
  int matches = 0;             ///< Map points matched before the pose.
  int inliers = 0;             ///< Matches consistent with the pose.
  bool new_keyframe = false;   ///< This snapshot became a keyframe.
  int map_points = 0;          ///< Points in the map after this snapshot.
  int keyframes = 0;           ///< Keyframes in the map after this snapshot.
  int keyframes_culled = 0;    ///< Keyframes the map bound has removed so far.
  double ms = 0;               ///< Time taken, ms (with background_mapping: the wait included,
                               ///< the new keyframe's mapping not).
  double mapping_wait_ms = 0;  ///< Of which waiting for the last keyframe's mapping, ms.
  // The last keyframe's mapping, finished in this call: with background_mapping that of the
  // previous snapshot's keyframe, else of this snapshot's.
  double local_ba_ms = 0;      ///< Its local bundle adjustment, ms (0: none ran).
  bool loop_detected = false;  ///< It found a loop to an old keyframe (appearance + PnP).
  bool loop_closed = false;    ///< ... and the pose graph corrected the trajectory with it.
};

/// Counters over the tracker's life.
struct TrackerStats {
  int keyframes = 0;         ///< Keyframes in the map.
  int keyframes_culled = 0;  ///< Keyframes removed (revisits and the cap).
  int map_points = 0;        ///< Points in the map.
  int local_ba_runs = 0;     ///< Local bundle adjustments run.
  double local_ba_ms = 0;    ///< Their total time, ms.
  int loop_checks = 0;       ///< Keyframes checked for a loop.
  int loops_detected = 0;    ///< Loops that passed the geometric check.
  int loops_rejected = 0;    ///< Loops that passed it but would move the map beyond the drift.
  int loops_closed = 0;      ///< Loops the pose-graph optimisation closed.
  double loop_ms = 0;        ///< Total time of loop detection and closure, ms.
  double last_loop_correction_m = 0;  ///< How far the last closure moved the newest keyframe.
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

  /// Counters: local BAs, loops detected and closed.
  TrackerStats stats() const;

  /// The pose of every snapshot tracked so far, in order, with the latest keyframe poses (local
  /// BA and loop closures after a snapshot move it with its reference keyframe): the trajectory
  /// as the map now sees it, where TrackingResult::T_world_camera is what was known then.
  /// Empty with TrackerOptions::keep_trajectory off.
  std::vector<Eigen::Isometry3d> trajectory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lfslam
