// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/tracking/rgbd_tracker.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <exception>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/image.h"
#include "pipeline/tracking/optimization.h"

namespace lfslam {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kDescriptorBytes = 32;  // ORB's 256 bits

// 64 bytes a point: a cv::Mat row of its own cost three times that (header and heap block).
struct MapPoint {
  Eigen::Vector3d position;  // world, m
  std::array<uint8_t, kDescriptorBytes> descriptor;
  int keyframe = 0;  // the keyframe that owns it (moves it on a loop closure); -1: a free slot
};

struct Keyframe {
  Eigen::Isometry3d T_wc;
  std::vector<cv::Point2f> uv;   // per keypoint: its position in the image, px
  cv::Mat descriptors;           // per keypoint: a row of kDescriptorBytes
  std::vector<int> point_of;     // per keypoint: map point id, -1: none
  std::vector<float> depth_of;   // per keypoint: measured depth, m; 0: none
  int points = 0;                // keypoints with a map point
  cv::Mat summary;               // descriptors of its strongest keypoints: the loop search's
  bool revisit_checked = false;  // cullKeyframes() has looked for an older keyframe at its place
  double path_m = 0;             // path travelled from keyframe 0 when it was made, m
};

// A tracked snapshot, relative to its reference keyframe (so that it moves with it).
struct FrameRecord {
  int keyframe;
  Eigen::Isometry3d T_keyframe_camera;
};

constexpr int kSummaryFeatures = 300;

// One feature of the current image matched to a map point.
struct Match {
  int keypoint;
  int point;
};

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

const char* toString(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kRecovered:
      return "recovered";
    case TrackingState::kRelocalized:
      return "relocalized";
    case TrackingState::kLost:
      return "lost";
  }
  return "?";
}

struct RgbdTracker::Impl {
  cv::Matx33d K;
  TrackerOptions o;
  cv::Ptr<cv::ORB> orb, orb_low;
  std::vector<MapPoint> points;
  std::vector<int> free_points;  // slots of culled points, reused by new ones
  std::vector<Keyframe> keyframes;
  std::vector<FrameRecord> frames;
  TrackerStats stats;
  int last_loop_keyframe = -1000000;
  bool started = false, lost = false;
  Eigen::Isometry3d T_last = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d velocity = Eigen::Isometry3d::Identity();     // T_last_prev^-1 * T_last
  double last_time = std::numeric_limits<double>::quiet_NaN();    // s, of T_last
  double velocity_dt = std::numeric_limits<double>::quiet_NaN();  // s, that velocity spans

  // The motion over `dt` at the last velocity: its rotation angle and translation scaled by
  // dt / velocity_dt (constant velocity); unscaled without times.
  Eigen::Isometry3d motion(double time) const {
    const double dt = time - last_time;
    if (!(dt > 0) || !(velocity_dt > 0)) return velocity;
    const double f = std::min(dt / velocity_dt, 10.0);  // a long gap: do not extrapolate far
    const Eigen::AngleAxisd r(velocity.rotation());
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = Eigen::AngleAxisd(r.angle() * f, r.axis()).matrix();
    m.translation() = velocity.translation() * f;
    return m;
  }
  int last_keyframe_tracked = 0;
  int last_inliers = 0;  // pose inliers of the last tracked snapshot

  // The mapping of the newest keyframe (local BA, loop closure, culling), on its own thread
  // with background_mapping (ORB-SLAM2's local mapping thread), else inline. Either way its
  // results take effect at the same point, the start of the next track() call, so a run gives
  // the same poses with and without it.
  struct MappingResult {
    bool pending = false;  // run, its results not yet taken by finishMapping()
    double local_ba_ms = 0, loop_ms = 0;
    bool ran_ba = false, loop_detected = false, loop_closed = false;
    std::exception_ptr error;
  };
  MappingResult mapped;      // written by the mapping, read once it has finished
  MappingResult unreported;  // finished, for the next TrackingResult
  std::thread mapper;

  void mapping() {
    MappingResult m;
    try {
      if (o.local_ba) {
        const auto t0 = Clock::now();
        localBundleAdjustment();
        m.local_ba_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        m.ran_ba = true;
      }
      if (o.loop_closure) {
        const auto t0 = Clock::now();
        m.loop_detected = closeLoop(&m.loop_closed);
        m.loop_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      }
      cullKeyframes();
    } catch (...) {
      m.error = std::current_exception();
    }
    m.pending = true;
    mapped = m;
  }
  void startMapping() {
    mapper = std::thread([this] { mapping(); });
  }
  // Waits for the mapping, if one runs, and takes its results. The local BA moved the newest
  // keyframe, which is where the last snapshot was: the motion model goes on from there.
  void finishMapping() {
    if (mapper.joinable()) mapper.join();
    if (!mapped.pending) return;
    const MappingResult m = mapped;
    mapped = {};
    if (m.error) std::rethrow_exception(m.error);
    if (m.ran_ba) {
      ++stats.local_ba_runs;
      stats.local_ba_ms += m.local_ba_ms;
    }
    stats.loop_ms += m.loop_ms;
    T_last = keyframes.back().T_wc;
    unreported = m;
  }
  // The finished mapping's figures, once, into the result of a track() call.
  void reportMapping(TrackingResult& r) {
    if (!unreported.pending) return;
    r.local_ba_ms = unreported.local_ba_ms;
    r.loop_detected = unreported.loop_detected;
    r.loop_closed = unreported.loop_closed;
    unreported = {};
  }
  ~Impl() {
    if (mapper.joinable()) mapper.join();
  }

  // Current image.
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  std::vector<double> depth_of;  // per keypoint, m; 0: none
  std::vector<std::vector<int>> grid;
  int grid_cols = 0, grid_rows = 0;
  static constexpr int kCell = 16;

  bool project(const Eigen::Isometry3d& T_cw, const Eigen::Vector3d& X, cv::Point2d* uv) const {
    const Eigen::Vector3d p = T_cw * X;
    if (p.z() <= 1e-6) return false;
    *uv = {K(0, 0) * p.x() / p.z() + K(0, 2), K(1, 1) * p.y() / p.z() + K(1, 2)};
    return true;
  }

  void detect(const cv::Mat& image, const cv::Mat& depth, const cv::Mat& mask) {
    const cv::Mat gray = toGray(image);
    // An empty Mat is "no mask" to detectAndCompute.
    const cv::Mat& where = mask;
    orb->detectAndCompute(gray, where, keypoints, descriptors);
    if (static_cast<int>(keypoints.size()) < o.features / 2) {
      // Little texture: ORB-SLAM2 lowers the FAST threshold for such cells; we do it per image.
      orb_low->detectAndCompute(gray, where, keypoints, descriptors);
    }
    if (!descriptors.empty() &&
        (descriptors.cols != kDescriptorBytes || descriptors.type() != CV_8U))
      throw std::logic_error("tracker: ORB gave descriptors of an unexpected size");
    depth_of.assign(keypoints.size(), 0.0);
    for (size_t i = 0; i < keypoints.size(); ++i) {
      const int x = cvRound(keypoints[i].pt.x), y = cvRound(keypoints[i].pt.y);
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      const float z = depth.at<float>(y, x);
      if (std::isfinite(z) && z >= o.min_depth_m && z <= o.max_depth_m) depth_of[i] = z;
    }
    grid_cols = (image.cols + kCell - 1) / kCell;
    grid_rows = (image.rows + kCell - 1) / kCell;
    grid.assign(static_cast<size_t>(grid_cols * grid_rows), {});
    for (size_t i = 0; i < keypoints.size(); ++i) {
      const int cx = std::clamp(static_cast<int>(keypoints[i].pt.x) / kCell, 0, grid_cols - 1);
      const int cy = std::clamp(static_cast<int>(keypoints[i].pt.y) / kCell, 0, grid_rows - 1);
      grid[static_cast<size_t>(cy * grid_cols + cx)].push_back(static_cast<int>(i));
    }
  }

  int newPoint(const MapPoint& p) {
    if (free_points.empty()) {
      points.push_back(p);
      return static_cast<int>(points.size()) - 1;
    }
    const int id = free_points.back();
    free_points.pop_back();
    points[static_cast<size_t>(id)] = p;
    return id;
  }

  // Keyframes that culling leaves alone: the local BA's window and the fixed ones before it.
  int protectedKeyframes() const { return o.local_ba_keyframes + 2 * o.local_keyframes; }

  // Removes keyframe j (never 0, the world's anchor). Its points that other keyframes observe
  // pass to one of them (they move with it on a loop closure); the rest are freed. Snapshots
  // recorded against it are re-anchored to its predecessor, so trajectory() is unchanged.
  void cullKeyframe(int j) {
    Keyframe& gone = keyframes[static_cast<size_t>(j)];
    for (size_t k = 0; k < keyframes.size(); ++k) {
      if (static_cast<int>(k) == j) continue;
      for (int id : keyframes[k].point_of)
        if (id >= 0 && points[static_cast<size_t>(id)].keyframe == j)
          points[static_cast<size_t>(id)].keyframe = static_cast<int>(k);
    }
    for (int id : gone.point_of)
      if (id >= 0 && points[static_cast<size_t>(id)].keyframe == j) {
        points[static_cast<size_t>(id)].keyframe = -1;
        free_points.push_back(id);
      }
    const Eigen::Isometry3d T_prev_gone =
        keyframes[static_cast<size_t>(j - 1)].T_wc.inverse() * gone.T_wc;
    for (FrameRecord& f : frames) {
      if (f.keyframe == j) {
        f.keyframe = j - 1;
        f.T_keyframe_camera = T_prev_gone * f.T_keyframe_camera;
      } else if (f.keyframe > j) {
        --f.keyframe;
      }
    }
    for (MapPoint& p : points)
      if (p.keyframe > j) --p.keyframe;
    if (last_loop_keyframe >= j) --last_loop_keyframe;
    keyframes.erase(keyframes.begin() + j);
    ++stats.keyframes_culled;
  }

  // Keeps the map bounded on a long run. A keyframe that leaves the protected window within
  // half the keyframe distance and angle of an older one is a revisit: it goes (the older one,
  // which the loop search knows, stays). Beyond max_keyframes the map is thinned where it is
  // densest: the keyframe whose neighbours are closest to each other goes.
  void cullKeyframes() {
    if (o.cull_revisits) {
      for (int j = 1; j < static_cast<int>(keyframes.size()) - protectedKeyframes(); ++j) {
        Keyframe& kf = keyframes[static_cast<size_t>(j)];
        if (kf.revisit_checked) continue;
        kf.revisit_checked = true;
        for (int i = 0; i < j; ++i)
          if (near(keyframes[static_cast<size_t>(i)].T_wc, kf.T_wc, 0.5)) {
            cullKeyframe(j--);
            break;
          }
      }
    }
    while (o.max_keyframes > 0 && static_cast<int>(keyframes.size()) > o.max_keyframes) {
      const int last = static_cast<int>(keyframes.size()) - protectedKeyframes();
      int best = -1;
      double best_gap = std::numeric_limits<double>::infinity();
      for (int j = 1; j < last; ++j) {
        const double gap = poseGap(keyframes[static_cast<size_t>(j - 1)].T_wc,
                                   keyframes[static_cast<size_t>(j + 1)].T_wc);
        if (gap < best_gap) {
          best_gap = gap;
          best = j;
        }
      }
      if (best < 0) break;  // all protected: max_keyframes is below the window (refused)
      cullKeyframe(best);
    }
  }

  // Whether b is within `share` of the keyframe distance and angle of a.
  bool near(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double share) const {
    const Eigen::Isometry3d rel = a.inverse() * b;
    return rel.translation().norm() < share * o.keyframe_distance_m &&
           Eigen::AngleAxisd(rel.rotation()).angle() * 180.0 / M_PI < share * o.keyframe_angle_deg;
  }
  // Distance between two poses in keyframe units: translation over the keyframe distance plus
  // angle over the keyframe angle.
  double poseGap(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) const {
    const Eigen::Isometry3d rel = a.inverse() * b;
    return rel.translation().norm() / o.keyframe_distance_m +
           Eigen::AngleAxisd(rel.rotation()).angle() * 180.0 / M_PI / o.keyframe_angle_deg;
  }

  Eigen::Vector3d backProject(int i, const Eigen::Isometry3d& T_wc) const {
    const cv::Point2f& pt = keypoints[static_cast<size_t>(i)].pt;
    const double z = depth_of[static_cast<size_t>(i)];
    const Eigen::Vector3d p((pt.x - K(0, 2)) * z / K(0, 0), (pt.y - K(1, 2)) * z / K(1, 1), z);
    return T_wc * p;
  }

  void addKeyframe(const Eigen::Isometry3d& T_wc, const std::vector<Match>& matches) {
    Keyframe kf;
    kf.T_wc = T_wc;
    kf.uv.reserve(keypoints.size());
    for (const cv::KeyPoint& k : keypoints) kf.uv.push_back(k.pt);
    kf.descriptors = descriptors.clone();
    kf.point_of.assign(keypoints.size(), -1);
    kf.depth_of.assign(depth_of.begin(), depth_of.end());
    if (!keyframes.empty())
      kf.path_m = keyframes.back().path_m +
                  (T_wc.translation() - keyframes.back().T_wc.translation()).norm();
    const int index = static_cast<int>(keyframes.size());
    for (const Match& m : matches) kf.point_of[static_cast<size_t>(m.keypoint)] = m.point;
    for (size_t i = 0; i < keypoints.size(); ++i) {
      if (kf.point_of[i] >= 0 || depth_of[i] <= 0) continue;
      MapPoint p;
      p.position = backProject(static_cast<int>(i), T_wc);
      std::copy_n(descriptors.ptr<uint8_t>(static_cast<int>(i)), kDescriptorBytes,
                  p.descriptor.begin());
      p.keyframe = index;
      kf.point_of[i] = newPoint(p);
    }
    kf.points = static_cast<int>(
        std::count_if(kf.point_of.begin(), kf.point_of.end(), [](int p) { return p >= 0; }));
    last_keyframe_tracked = kf.points;
    // The strongest keypoints with a point summarise the view for the loop search.
    std::vector<int> order;
    for (size_t i = 0; i < keypoints.size(); ++i)
      if (kf.point_of[i] >= 0) order.push_back(static_cast<int>(i));
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return keypoints[static_cast<size_t>(a)].response >
             keypoints[static_cast<size_t>(b)].response;
    });
    if (static_cast<int>(order.size()) > kSummaryFeatures) order.resize(kSummaryFeatures);
    kf.summary = cv::Mat(static_cast<int>(order.size()), descriptors.cols, descriptors.type());
    for (size_t i = 0; i < order.size(); ++i)
      descriptors.row(order[i]).copyTo(kf.summary.row(static_cast<int>(i)));
    keyframes.push_back(std::move(kf));
  }

  Pinhole pinhole() const { return {K(0, 0), K(1, 1), K(0, 2), K(1, 2)}; }

  // Local bundle adjustment (ORB-SLAM2's LocalBundleAdjustment, on a window of the newest
  // keyframes): the window's poses and every point they observe are refined; the older keyframes
  // that also observe those points constrain them, fixed (the gauge; keyframe 0 where there are
  // none). Observations that stay far off afterwards are dropped from their keyframes.
  void localBundleAdjustment() {
    const int n = static_cast<int>(keyframes.size());
    const int first = std::max(0, n - o.local_ba_keyframes);
    std::unordered_map<int, int> point_index;  // map point id -> BA index
    std::vector<int> point_ids;
    for (int k = first; k < n; ++k)
      for (int id : keyframes[static_cast<size_t>(k)].point_of)
        if (id >= 0 && point_index.emplace(id, static_cast<int>(point_ids.size())).second)
          point_ids.push_back(id);
    if (point_ids.empty()) return;
    std::vector<int> cameras;  // keyframe ids
    std::vector<char> fixed;
    std::vector<BundleObservation> obs;
    std::vector<std::pair<int, int>> obs_source;  // keyframe, keypoint
    auto addCamera = [&](int k, bool is_fixed) {
      const Keyframe& kf = keyframes[static_cast<size_t>(k)];
      const int c = static_cast<int>(cameras.size());
      bool any = false;
      for (size_t i = 0; i < kf.point_of.size(); ++i) {
        if (kf.point_of[i] < 0) continue;
        const auto it = point_index.find(kf.point_of[i]);
        if (it == point_index.end()) continue;
        BundleObservation ob;
        ob.camera = c;
        ob.point = it->second;
        ob.uv = {kf.uv[i].x, kf.uv[i].y};
        ob.depth_m = kf.depth_of[i];
        obs.push_back(ob);
        obs_source.emplace_back(k, static_cast<int>(i));
        any = true;
      }
      if (!any) return;
      cameras.push_back(k);
      fixed.push_back(is_fixed);
    };
    for (int k = std::max(0, first - 2 * o.local_keyframes); k < first; ++k) addCamera(k, true);
    const bool gauge = !cameras.empty();
    for (int k = first; k < n; ++k) addCamera(k, !gauge && k == 0);
    if (std::count(fixed.begin(), fixed.end(), 1) == 0) return;  // no gauge: nothing to hold
    std::vector<Eigen::Isometry3d> T;
    for (int k : cameras) T.push_back(keyframes[static_cast<size_t>(k)].T_wc);
    std::vector<Eigen::Vector3d> X;
    for (int id : point_ids) X.push_back(points[static_cast<size_t>(id)].position);
    BundleOptions bo;
    bo.iterations = o.local_ba_iterations;
    bo.huber_px = std::sqrt(7.815);  // chi-square 95 % with 3 degrees of freedom, 1 px noise
    bo.depth_baseline_m = o.depth_baseline_m;
    bundleAdjust(pinhole(), T, fixed, X, obs, bo);
    // ORB-SLAM2's second pass: without the observations the first left beyond the kernel (a
    // person's edge that slipped past the mask, a wrong match), which the Huber kernel only
    // down-weights.
    std::vector<BundleObservation> kept;
    for (const BundleObservation& ob : obs)
      if (observationError(pinhole(), T[static_cast<size_t>(ob.camera)],
                           X[static_cast<size_t>(ob.point)], ob,
                           bo.depth_baseline_m) <= bo.huber_px)
        kept.push_back(ob);
    bundleAdjust(pinhole(), T, fixed, X, kept, bo);
    for (size_t c = 0; c < cameras.size(); ++c)
      if (!fixed[c]) keyframes[static_cast<size_t>(cameras[c])].T_wc = T[c];
    for (size_t p = 0; p < point_ids.size(); ++p)
      points[static_cast<size_t>(point_ids[p])].position = X[p];
    // Outliers: the observation leaves its keyframe (never the point's own, which made it).
    const double limit = bo.huber_px;
    for (size_t i = 0; i < obs.size(); ++i) {
      const BundleObservation& ob = obs[i];
      if (fixed[static_cast<size_t>(ob.camera)]) continue;
      const double e = observationError(pinhole(), T[static_cast<size_t>(ob.camera)],
                                        X[static_cast<size_t>(ob.point)], ob, bo.depth_baseline_m);
      if (e <= limit) continue;
      Keyframe& kf = keyframes[static_cast<size_t>(obs_source[i].first)];
      int& id = kf.point_of[static_cast<size_t>(obs_source[i].second)];
      if (points[static_cast<size_t>(id)].keyframe != obs_source[i].first) id = -1;
    }
  }

  // Appearance score of keyframe k for the newest: summary descriptors matched with the ratio test.
  int summaryScore(const Keyframe& a, const Keyframe& b) const {
    if (a.summary.empty() || b.summary.empty()) return 0;
    cv::BFMatcher matcher(cv::NORM_HAMMING);
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(a.summary, b.summary, knn, 2);
    int score = 0;
    for (const auto& m : knn)
      if (!m.empty() && m[0].distance <= 50 &&
          (m.size() < 2 || m[0].distance < 0.8f * m[1].distance))
        ++score;
    return score;
  }

  // Loop detection and closure for the newest keyframe (the current image is its view).
  // Returns whether a loop was detected; *closed whether the pose graph closed it.
  bool closeLoop(bool* closed) {
    *closed = false;
    const int n = static_cast<int>(keyframes.size()) - 1;
    const int last_candidate = n - o.loop_min_separation;
    if (last_candidate < 0 || n - last_loop_keyframe < o.loop_cooldown) return false;
    ++stats.loop_checks;
    const Keyframe& current = keyframes[static_cast<size_t>(n)];
    // Candidates by appearance; the neighbour's score is what a true revisit looks like, a
    // candidate must reach a share of it.
    const int neighbour = summaryScore(current, keyframes[static_cast<size_t>(n - 1)]);
    std::vector<std::pair<int, int>> scored;  // score, keyframe
    for (int k = 0; k <= last_candidate; ++k)
      if (current.path_m - keyframes[static_cast<size_t>(k)].path_m >= o.loop_min_path_m)
        scored.emplace_back(summaryScore(current, keyframes[static_cast<size_t>(k)]), k);
    std::sort(scored.rbegin(), scored.rend());
    const int min_score = std::max(15, neighbour / 4);
    for (int c = 0; c < std::min<int>(o.loop_candidates, static_cast<int>(scored.size())); ++c) {
      if (scored[static_cast<size_t>(c)].first < min_score) break;
      const int k = scored[static_cast<size_t>(c)].second;
      std::vector<Match> matches = matchKeyframe(keyframes[static_cast<size_t>(k)]);
      Eigen::Isometry3d T_loop = keyframes[static_cast<size_t>(k)].T_wc;
      if (!ransacPose(matches, &T_loop, false) || refinePose(matches, &T_loop) < o.loop_min_inliers)
        continue;
      // A correction larger than the drift the odometry can have made over the path between
      // them: a place that looks the same seen at a slant (the end of a turn on the spot).
      const double path = current.path_m - keyframes[static_cast<size_t>(k)].path_m;
      if ((T_loop.translation() - current.T_wc.translation()).norm() >
          std::max(o.loop_max_drift_floor_m, o.loop_max_drift * path)) {
        ++stats.loops_rejected;
        continue;
      }
      ++stats.loops_detected;
      *closed = correctLoop(k, T_loop);
      if (*closed) {
        ++stats.loops_closed;
        last_loop_keyframe = n;
      }
      return true;
    }
    return false;
  }

  // Pose graph over all keyframes: each to its two predecessors as they are now, the newest to
  // the loop keyframe and its neighbours as the loop's PnP found it; keyframe 0 fixed. The points
  // move with the keyframes that made them.
  bool correctLoop(int k, const Eigen::Isometry3d& T_loop) {
    const int n = static_cast<int>(keyframes.size()) - 1;
    std::vector<Eigen::Isometry3d> T;
    for (const Keyframe& kf : keyframes) T.push_back(kf.T_wc);
    std::vector<PoseGraphEdge> edges;
    for (int i = 1; i <= n; ++i)
      for (int j = std::max(0, i - 2); j < i; ++j)
        edges.push_back(
            {j, i, T[static_cast<size_t>(j)].inverse() * T[static_cast<size_t>(i)], 1.0});
    const size_t first_loop_edge = edges.size();
    for (int j = std::max(0, k - 1); j <= std::min(k + 1, n - o.loop_min_separation + 1); ++j)
      edges.push_back({j, n, T[static_cast<size_t>(j)].inverse() * T_loop, 1.0});
    double before = 0;
    for (size_t e = first_loop_edge; e < edges.size(); ++e)
      before = std::max(before, edgeResidual(T, edges[e]).norm());
    std::vector<char> fixed(T.size(), 0);
    fixed[0] = 1;
    optimizePoseGraph(T, edges, fixed, 20);
    double after = 0;
    for (size_t e = first_loop_edge; e < edges.size(); ++e)
      after = std::max(after, edgeResidual(T, edges[e]).norm());
    if (!(after < 0.2 * before || after < 0.01)) return false;
    stats.last_loop_correction_m = (T[static_cast<size_t>(n)].translation() -
                                    keyframes[static_cast<size_t>(n)].T_wc.translation())
                                       .norm();
    for (MapPoint& p : points) {
      if (p.keyframe < 0) continue;  // a free slot
      const Keyframe& kf = keyframes[static_cast<size_t>(p.keyframe)];
      p.position = T[static_cast<size_t>(p.keyframe)] * (kf.T_wc.inverse() * p.position);
    }
    for (int i = 0; i <= n; ++i) {
      keyframes[static_cast<size_t>(i)].T_wc = T[static_cast<size_t>(i)];
      // Places that drift kept apart may now coincide: look again.
      keyframes[static_cast<size_t>(i)].revisit_checked = false;
    }
    return true;
  }

  // Map points of the last keyframes projected with the predicted pose, each matched to the
  // best keypoint in its window (one map point per keypoint: the closer descriptor wins).
  std::vector<Match> matchByProjection(const Eigen::Isometry3d& T_wc) const {
    const Eigen::Isometry3d T_cw = T_wc.inverse();
    std::vector<int> seen(points.size(), 0);
    std::vector<int> best_point(keypoints.size(), -1), best_dist(keypoints.size(), 1 << 30);
    const int first = std::max(0, static_cast<int>(keyframes.size()) - o.local_keyframes);
    const double r = o.search_radius_px;
    for (int k = static_cast<int>(keyframes.size()) - 1; k >= first; --k) {
      for (int id : keyframes[static_cast<size_t>(k)].point_of) {
        if (id < 0 || seen[static_cast<size_t>(id)]) continue;
        seen[static_cast<size_t>(id)] = 1;
        cv::Point2d uv;
        if (!project(T_cw, points[static_cast<size_t>(id)].position, &uv)) continue;
        if (uv.x < -r || uv.y < -r || uv.x >= grid_cols * kCell + r ||
            uv.y >= grid_rows * kCell + r)
          continue;
        int best = 1 << 30, second = 1 << 30, best_kp = -1;
        const int x0 = std::max(0, static_cast<int>((uv.x - r) / kCell));
        const int x1 = std::min(grid_cols - 1, static_cast<int>((uv.x + r) / kCell));
        const int y0 = std::max(0, static_cast<int>((uv.y - r) / kCell));
        const int y1 = std::min(grid_rows - 1, static_cast<int>((uv.y + r) / kCell));
        for (int cy = y0; cy <= y1; ++cy)
          for (int cx = x0; cx <= x1; ++cx)
            for (int i : grid[static_cast<size_t>(cy * grid_cols + cx)]) {
              const cv::Point2f& pt = keypoints[static_cast<size_t>(i)].pt;
              const double dx = pt.x - uv.x, dy = pt.y - uv.y;
              if (dx * dx + dy * dy > r * r) continue;
              const int d = cv::hal::normHamming(points[static_cast<size_t>(id)].descriptor.data(),
                                                 descriptors.ptr<uint8_t>(i), kDescriptorBytes);
              if (d < best) {
                second = best;
                best = d;
                best_kp = i;
              } else if (d < second) {
                second = d;
              }
            }
        if (best_kp < 0 || best > o.max_descriptor_distance ||
            (second < (1 << 30) && best > o.ratio * second))
          continue;
        if (best < best_dist[static_cast<size_t>(best_kp)]) {
          best_dist[static_cast<size_t>(best_kp)] = best;
          best_point[static_cast<size_t>(best_kp)] = id;
        }
      }
    }
    std::vector<Match> matches;
    for (size_t i = 0; i < keypoints.size(); ++i)
      if (best_point[i] >= 0) matches.push_back({static_cast<int>(i), best_point[i]});
    return matches;
  }

  // Descriptor matching against one keyframe, with the ratio test: no pose needed.
  std::vector<Match> matchKeyframe(const Keyframe& kf) const {
    std::vector<Match> matches;
    if (descriptors.empty() || kf.descriptors.empty()) return matches;
    cv::BFMatcher matcher(cv::NORM_HAMMING);
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(descriptors, kf.descriptors, knn, 2);
    for (const auto& m : knn) {
      if (m.empty() || m[0].distance > o.max_descriptor_distance) continue;
      if (m.size() > 1 && m[0].distance > o.ratio * m[1].distance) continue;
      const int id = kf.point_of[static_cast<size_t>(m[0].trainIdx)];
      if (id >= 0) matches.push_back({m[0].queryIdx, id});
    }
    return matches;
  }

  // PnP + RANSAC from scratch (or from `guess`); keeps the RANSAC inliers in `matches`.
  bool ransacPose(std::vector<Match>& matches, Eigen::Isometry3d* T_wc, bool use_guess) const {
    if (static_cast<int>(matches.size()) < o.min_inliers) return false;
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const Match& m : matches) {
      const Eigen::Vector3d& X = points[static_cast<size_t>(m.point)].position;
      object.emplace_back(X.x(), X.y(), X.z());
      image.push_back(keypoints[static_cast<size_t>(m.keypoint)].pt);
    }
    const Eigen::Isometry3d T_cw = T_wc->inverse();
    cv::Mat R, rvec, tvec;
    cv::eigen2cv(Eigen::Matrix3d(T_cw.rotation()), R);
    cv::Rodrigues(R, rvec);
    cv::eigen2cv(Eigen::Vector3d(T_cw.translation()), tvec);
    std::vector<int> inliers;
    if (!cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, use_guess, 200,
                            static_cast<float>(o.inlier_px), 0.999, inliers,
                            cv::SOLVEPNP_ITERATIVE))
      return false;
    if (static_cast<int>(inliers.size()) < o.min_inliers) return false;
    std::vector<Match> kept;
    for (int i : inliers) kept.push_back(matches[static_cast<size_t>(i)]);
    matches.swap(kept);
    cv::Rodrigues(rvec, R);
    Eigen::Matrix3d Re;
    Eigen::Vector3d te;
    cv::cv2eigen(R, Re);
    cv::cv2eigen(tvec, te);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Re;
    T.translation() = te;
    *T_wc = T.inverse();
    return true;
  }

  // Motion-only pose refinement as ORB-SLAM2's: four rounds of Gauss-Newton on SE(3) with a
  // Huber kernel, each over the matches the previous round found consistent (all of them are
  // re-classified every round, so an early outlier can come back). Returns the inliers
  // (reprojection error below inlier_px) and keeps only them in `matches`.
  int refinePose(std::vector<Match>& matches, Eigen::Isometry3d* T_wc) const {
    Eigen::Isometry3d T_cw = T_wc->inverse();
    const double delta = o.inlier_px;
    const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
    auto error = [&](const Match& m, const Eigen::Isometry3d& T, Eigen::Vector3d* p_out) {
      const Eigen::Vector3d p = T * points[static_cast<size_t>(m.point)].position;
      if (p_out) *p_out = p;
      if (p.z() <= 1e-6) return Eigen::Vector2d(1e9, 1e9);
      const cv::Point2f& pt = keypoints[static_cast<size_t>(m.keypoint)].pt;
      return Eigen::Vector2d(fx * p.x() / p.z() + cx - pt.x, fy * p.y() / p.z() + cy - pt.y);
    };
    std::vector<char> active(matches.size(), 1);
    for (int round = 0; round < 4; ++round) {
      for (int iteration = 0; iteration < 10; ++iteration) {
        Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
        int used = 0;
        for (size_t i = 0; i < matches.size(); ++i) {
          if (!active[i]) continue;
          Eigen::Vector3d p;
          const Eigen::Vector2d e = error(matches[i], T_cw, &p);
          if (p.z() <= 1e-6) continue;
          const double norm = e.norm();
          const double w = norm <= delta ? 1.0 : delta / norm;
          Eigen::Matrix<double, 2, 3> Jp;
          Jp << fx / p.z(), 0, -fx * p.x() / (p.z() * p.z()), 0, fy / p.z(),
              -fy * p.y() / (p.z() * p.z());
          Eigen::Matrix<double, 3, 6> dp;
          dp << -skew(p), Eigen::Matrix3d::Identity();
          const Eigen::Matrix<double, 2, 6> J = Jp * dp;
          H += w * J.transpose() * J;
          b += w * J.transpose() * e;
          ++used;
        }
        if (used < 6) break;
        const Eigen::Matrix<double, 6, 1> xi = H.ldlt().solve(-b);
        if (!xi.allFinite()) break;
        Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
        const double angle = xi.head<3>().norm();
        if (angle > 1e-12) step.linear() = Eigen::AngleAxisd(angle, xi.head<3>() / angle).matrix();
        step.translation() = xi.tail<3>();
        T_cw = step * T_cw;
        if (xi.norm() < 1e-8) break;
      }
      for (size_t i = 0; i < matches.size(); ++i)
        active[i] = error(matches[i], T_cw, nullptr).norm() < o.inlier_px;
    }
    std::vector<Match> kept;
    for (size_t i = 0; i < matches.size(); ++i)
      if (active[i]) kept.push_back(matches[i]);
    matches.swap(kept);
    *T_wc = T_cw.inverse();
    return static_cast<int>(matches.size());
  }

  bool needKeyframe(const Eigen::Isometry3d& T_wc, int inliers) const {
    const Keyframe& last = keyframes.back();
    const Eigen::Isometry3d rel = last.T_wc.inverse() * T_wc;
    const double angle = Eigen::AngleAxisd(rel.rotation()).angle() * 180.0 / M_PI;
    return inliers < o.keyframe_inlier_share * last_keyframe_tracked ||
           rel.translation().norm() > o.keyframe_distance_m || angle > o.keyframe_angle_deg;
  }
};

RgbdTracker::RgbdTracker(const cv::Matx33d& camera_matrix, const TrackerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  const TrackerOptions& o = options;
  if (o.features < 50 || o.levels < 1 || !(o.scale_factor > 1.0f) || o.fast_threshold < 1 ||
      o.fast_min_threshold < 1 || !(o.min_depth_m > 0) || !(o.max_depth_m > o.min_depth_m) ||
      !(o.search_radius_px > 0) || o.min_inliers < 6 || !(o.inlier_px > 0) ||
      o.local_keyframes < 1 || o.local_ba_keyframes < 1 || o.local_ba_iterations < 1 ||
      !(o.depth_baseline_m >= 0) || o.loop_min_separation < 1 || !(o.loop_min_path_m >= 0) ||
      o.loop_min_inliers < 6 || o.loop_candidates < 1 || o.loop_cooldown < 0 ||
      !(o.loop_max_drift >= 0) || !(o.loop_max_drift_floor_m >= 0) ||
      (o.max_keyframes != 0 &&
       o.max_keyframes < o.local_ba_keyframes + 2 * o.local_keyframes + 2) ||
      !(camera_matrix(0, 0) > 0) || !(camera_matrix(1, 1) > 0))
    throw std::invalid_argument("tracker: options or camera matrix out of range");
  impl_->K = camera_matrix;
  impl_->o = options;
  impl_->orb = cv::ORB::create(o.features, o.scale_factor, o.levels, 31, 0, 2,
                               cv::ORB::HARRIS_SCORE, 31, o.fast_threshold);
  impl_->orb_low = cv::ORB::create(o.features, o.scale_factor, o.levels, 31, 0, 2,
                                   cv::ORB::HARRIS_SCORE, 31, o.fast_min_threshold);
}

RgbdTracker::~RgbdTracker() = default;

int RgbdTracker::keyframeCount() const {
  impl_->finishMapping();
  return static_cast<int>(impl_->keyframes.size());
}

TrackerStats RgbdTracker::stats() const {
  impl_->finishMapping();
  TrackerStats s = impl_->stats;
  s.keyframes = static_cast<int>(impl_->keyframes.size());
  s.map_points = static_cast<int>(impl_->points.size() - impl_->free_points.size());
  return s;
}

std::vector<Eigen::Isometry3d> RgbdTracker::trajectory() const {
  impl_->finishMapping();
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(impl_->frames.size());
  for (const FrameRecord& f : impl_->frames)
    poses.push_back(impl_->keyframes[static_cast<size_t>(f.keyframe)].T_wc * f.T_keyframe_camera);
  return poses;
}

TrackingResult RgbdTracker::track(const cv::Mat& image, const cv::Mat& depth, const cv::Mat& mask,
                                  double time_s) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("tracker: the image must be 8-bit gray or BGR");
  if (depth.type() != CV_32FC1 || depth.size() != image.size())
    throw std::invalid_argument("tracker: the depth must be CV_32FC1 of the image's size");
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != image.size()))
    throw std::invalid_argument("tracker: the mask must be CV_8UC1 of the image's size");
  const auto start = Clock::now();
  Impl& s = *impl_;
  TrackingResult r;
  s.finishMapping();  // the last keyframe's, before anything it works on changes
  s.reportMapping(r);
  r.mapping_wait_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  s.detect(image, depth, mask);
  r.features = static_cast<int>(s.keypoints.size());

  if (!s.started) {
    s.addKeyframe(Eigen::Isometry3d::Identity(), {});
    s.started = true;
    r.state = TrackingState::kTracking;
    r.new_keyframe = true;
  } else {
    const Eigen::Isometry3d predicted_motion = s.motion(time_s);
    Eigen::Isometry3d T = s.T_last * predicted_motion;
    std::vector<Match> matches;
    bool ok = false;
    if (!s.lost) {
      matches = s.matchByProjection(T);
      r.matches = static_cast<int>(matches.size());
      // RANSAC from the motion model's prediction, then the robust refinement: refining the
      // prediction alone drifted on the simulator's turns (0.13 m over a 1.6 m path instead of 0.01
      // m).
      if (static_cast<int>(matches.size()) >= s.o.min_inliers)
        ok = s.ransacPose(matches, &T, true) && s.refinePose(matches, &T) >= s.o.min_inliers;
      if (ok) r.state = TrackingState::kTracking;
      // The prediction was off (a jolt, a sudden stop) or the view changed: match the last
      // keyframe by descriptor, without a pose. A prediction one step off finds few of the map's
      // points in their windows, and those few can agree on a wrong pose (a stop: 200 of the
      // usual 1000 inliers, 7 cm off): so the fallback also runs where the projection found
      // less than half the last snapshot's inliers, and the pose with more inliers wins.
      if (!ok || static_cast<int>(matches.size()) < s.last_inliers / 2) {
        Eigen::Isometry3d T_kf = s.T_last;
        std::vector<Match> kf_matches = s.matchKeyframe(s.keyframes.back());
        if (s.ransacPose(kf_matches, &T_kf, false) &&
            s.refinePose(kf_matches, &T_kf) >= s.o.min_inliers) {
          // From that pose the local map's projections fall where they should.
          std::vector<Match> again = s.matchByProjection(T_kf);
          Eigen::Isometry3d T_again = T_kf;
          if (static_cast<int>(again.size()) > static_cast<int>(kf_matches.size()) &&
              s.ransacPose(again, &T_again, true) &&
              s.refinePose(again, &T_again) >= s.o.min_inliers &&
              again.size() > kf_matches.size()) {
            kf_matches.swap(again);
            T_kf = T_again;
          }
          if (!ok || kf_matches.size() > matches.size()) {
            T = T_kf;
            matches.swap(kf_matches);
            ok = true;
            r.state = TrackingState::kRecovered;
          }
        }
      }
    } else {
      // Relocalisation: every keyframe, the newest first.
      for (int k = static_cast<int>(s.keyframes.size()) - 1; k >= 0 && !ok; --k) {
        matches = s.matchKeyframe(s.keyframes[static_cast<size_t>(k)]);
        T = s.keyframes[static_cast<size_t>(k)].T_wc;
        ok = s.ransacPose(matches, &T, false) && s.refinePose(matches, &T) >= s.o.min_inliers;
      }
      if (ok) r.state = TrackingState::kRelocalized;
    }
    if (ok) {
      // Pose found: the motion model and, where the view has moved on, a keyframe.
      r.inliers = static_cast<int>(matches.size());
      s.last_inliers = r.inliers;
      s.velocity = s.lost ? Eigen::Isometry3d::Identity() : s.T_last.inverse() * T;
      s.velocity_dt = s.lost ? std::numeric_limits<double>::quiet_NaN() : time_s - s.last_time;
      s.T_last = T;
      s.lost = false;
      if (s.needKeyframe(T, r.inliers)) {
        s.addKeyframe(T, matches);
        r.new_keyframe = true;
      }
    } else {
      r.state = TrackingState::kLost;
      s.lost = true;
      s.T_last = T = s.T_last * predicted_motion;  // report the prediction
      s.velocity = Eigen::Isometry3d::Identity();
      s.velocity_dt = std::numeric_limits<double>::quiet_NaN();
    }
    r.T_world_camera = s.T_last;
  }
  const int ref = static_cast<int>(s.keyframes.size()) - 1;
  if (s.o.keep_trajectory) s.frames.push_back({ref, s.keyframes.back().T_wc.inverse() * s.T_last});
  s.last_time = time_s;
  r.map_points = static_cast<int>(s.points.size() - s.free_points.size());
  r.keyframes = static_cast<int>(s.keyframes.size());
  r.keyframes_culled = s.stats.keyframes_culled;
  // The new keyframe's mapping is the last thing this call does: in the background it touches
  // nothing the caller reads until the next call (or stats(), trajectory()) waits for it.
  if (r.new_keyframe && s.started && s.keyframes.size() > 1) {
    if (s.o.background_mapping) {
      s.startMapping();
    } else {
      s.mapping();
      s.finishMapping();
      s.reportMapping(r);
      r.T_world_camera = s.T_last;  // the keyframe as the local BA left it
    }
  }
  r.ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return r;
}

}  // namespace lfslam
