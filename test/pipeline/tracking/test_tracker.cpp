// SPDX-License-Identifier: GPL-3.0-or-later
// The RGB-D tracker on the simulator's static scene: drift over a short path, loss and recovery.
#include "pipeline/tracking/rgbd_tracker.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "test/support/simulated_reference_view.h"

namespace lfslam {
namespace {

// The reference view of a simulated run without people, undistorted, with its true depth.
class TrackerOnTheSimulator : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
#if defined(__SANITIZE_THREAD__)
    // TSan cannot see the synchronisation of OpenCV's TBB pool: run OpenCV serially, so that
    // what it checks is the tracker's own mapping thread.
    cv::setNumThreads(0);
#endif
    views_ = new SimulatedReferenceView("STATIC");
    K_ = views_->cameraMatrix();
  }
  static void TearDownTestSuite() {
    delete views_;
    views_ = nullptr;
  }
  using View = SimulatedReferenceView::View;
  static View view(int index) { return views_->view(index); }
  static SimulatedReferenceView* views_;
  static cv::Matx33d K_;
};
SimulatedReferenceView* TrackerOnTheSimulator::views_ = nullptr;
cv::Matx33d TrackerOnTheSimulator::K_;

TEST_F(TrackerOnTheSimulator, StaticSceneDriftsLittle) {
  RgbdTracker tracker(K_);
  const View first = view(0);
  const Eigen::Isometry3d T_w0 = first.T_world_camera;
  tracker.track(first.image, first.depth);
  double worst = 0, path = 0;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int i = 1; i <= 40; ++i) {
    const View v = view(i);
    const TrackingResult r = tracker.track(v.image, v.depth);
    ASSERT_NE(r.state, TrackingState::kLost) << "snapshot " << i;
    const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
    worst = std::max(worst, (r.T_world_camera.translation() - truth.translation()).norm());
    path += (truth.translation() - previous).norm();
    previous = truth.translation();
  }
  std::printf("  path %.3f m, worst position error %.4f m, %d keyframes\n", path, worst,
              tracker.keyframeCount());
  EXPECT_GT(path, 0.3) << "the robot moved";
  EXPECT_LT(worst, 0.02) << "near-zero drift on a static scene with exact depth";
}

// Snapshots dropped upstream (the daemon's ring buffer): uneven steps. With their times the motion
// model scales its prediction, so more of the local map is found by projection.
TEST_F(TrackerOnTheSimulator, UnevenStepsWithTimesAreTracked) {
  RgbdTracker timed(K_), untimed(K_);
  const Eigen::Isometry3d T_w0 = view(0).T_world_camera;
  double worst = 0;
  long matched_timed = 0, matched_untimed = 0;
  for (int i : {0, 1, 2, 6, 7, 13, 14, 15, 22, 23, 30}) {
    const View v = view(i);
    const TrackingResult r = timed.track(v.image, v.depth, {}, i * 0.1);
    const TrackingResult u = untimed.track(v.image, v.depth);
    ASSERT_NE(r.state, TrackingState::kLost) << "snapshot " << i;
    matched_timed += r.matches;
    matched_untimed += u.matches;
    const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
    worst = std::max(worst, (r.T_world_camera.translation() - truth.translation()).norm());
  }
  std::printf(
      "  worst position error %.4f m; map points matched by projection: %ld with times, "
      "%ld without\n",
      worst, matched_timed, matched_untimed);
  EXPECT_LT(worst, 0.03) << "steps of up to 0.7 s (28 cm)";
  EXPECT_GT(matched_timed, matched_untimed);
}

TEST_F(TrackerOnTheSimulator, LossIsReportedAndRelocalisationRecovers) {
  RgbdTracker tracker(K_);
  for (int i = 0; i <= 10; ++i) {
    const View v = view(i);
    ASSERT_NE(tracker.track(v.image, v.depth).state, TrackingState::kLost) << i;
  }
  // The cameras go dark (a lens cap, a failed exposure): nothing to track.
  const View dark_ref = view(11);
  const cv::Mat dark = cv::Mat::zeros(dark_ref.image.size(), dark_ref.image.type());
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(tracker.track(dark, dark_ref.depth).state, TrackingState::kLost);
  // Back near a keyframe's view: found again, at the right place.
  const View back = view(12);
  const TrackingResult r = tracker.track(back.image, back.depth);
  EXPECT_EQ(r.state, TrackingState::kRelocalized);
  const Eigen::Isometry3d truth = view(0).T_world_camera.inverse() * back.T_world_camera;
  EXPECT_LT((r.T_world_camera.translation() - truth.translation()).norm(), 0.03);
}

// Out along the path and back over the same ground (the views replayed in reverse): on the way
// back the tracker must recognise the keyframes of the way out, outside its local window, and
// close the loop; with loop closure off it must not report one, and with no drift allowed it
// must reject every loop it finds.
TEST_F(TrackerOnTheSimulator, RevisitIsDetectedAndClosed) {
  std::vector<View> views;
  for (int i = 0; i <= 48; i += 2) views.push_back(view(i));
  std::vector<int> order;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) order.push_back(i);
  for (int i = static_cast<int>(views.size()) - 2; i >= 0; --i) order.push_back(i);
  const Eigen::Isometry3d T_w0 = views[0].T_world_camera;
  for (const bool closure : {true, false}) {
    TrackerOptions o;
    o.loop_closure = closure;
    o.loop_min_separation = 6;
    o.loop_min_path_m = 1.0;  // the way out is 1.9 m
    o.loop_cooldown = 1;
    RgbdTracker tracker(K_, o);
    int first_loop = -1, closed_on_the_way_back = 0;
    double last_error = 0;
    for (size_t step = 0; step < order.size(); ++step) {
      const View& v = views[static_cast<size_t>(order[step])];
      const TrackingResult r = tracker.track(v.image, v.depth);
      ASSERT_NE(r.state, TrackingState::kLost) << "step " << step;
      if (r.loop_closed && first_loop < 0) first_loop = static_cast<int>(step);
      if (r.loop_closed && step >= views.size()) ++closed_on_the_way_back;
      const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
      last_error = (r.T_world_camera.translation() - truth.translation()).norm();
    }
    const TrackerStats st = tracker.stats();
    std::printf(
        "  loop closure %s: %d keyframes, %d checks, %d loops detected, %d closed (first at "
        "step %d of %zu, %d on the way back), final error %.4f m\n",
        closure ? "on" : "off", st.keyframes, st.loop_checks, st.loops_detected, st.loops_closed,
        first_loop, order.size(), closed_on_the_way_back, last_error);
    EXPECT_LT(last_error, 0.03);
    if (closure) {
      EXPECT_GE(st.loops_detected, 1);
      EXPECT_GE(st.loops_closed, 1);
      // On the way out a keyframe 6 back can still see the scene ahead (the same place, no loop
      // in the graph's sense; ORB-SLAM2 excludes it by covisibility, this tracker only by
      // separation): the way back must close too.
      EXPECT_GE(closed_on_the_way_back, 1);
    } else {
      EXPECT_EQ(st.loops_detected, 0);
      EXPECT_EQ(st.loop_checks, 0);
    }
  }
  // With no drift allowed, every loop's correction is too large: found, rejected, never closed.
  TrackerOptions strict;
  strict.loop_min_separation = 6;
  strict.loop_min_path_m = 1.0;
  strict.loop_cooldown = 1;
  strict.loop_max_drift = 0;
  strict.loop_max_drift_floor_m = 0;
  RgbdTracker tracker(K_, strict);
  for (const int i : order)
    tracker.track(views[static_cast<size_t>(i)].image, views[static_cast<size_t>(i)].depth);
  const TrackerStats st = tracker.stats();
  EXPECT_GE(st.loops_rejected, 1);
  EXPECT_EQ(st.loops_detected, 0);
  EXPECT_EQ(st.loops_closed, 0);
}

// A robot that goes up and down the same corridor must not grow its map without end: keyframes
// made where older ones are go once they leave the local window, and a cap thins the map where it
// is densest. Either way tracking goes on and every recorded pose stays where it was.
TEST_F(TrackerOnTheSimulator, LongRunKeepsTheMapBounded) {
  std::vector<View> views;
  for (int i = 0; i <= 48; i += 2) views.push_back(view(i));
  const int n = static_cast<int>(views.size());
  // Out, back, out, back; the robot stops at each end (one view twice): reversing within one
  // snapshot's time is not a motion the constant-velocity model can predict.
  std::vector<int> order;
  for (int leg = 0; leg < 4; ++leg)
    for (int i = 0; i < n; ++i) order.push_back(leg % 2 ? n - 1 - i : i);
  const Eigen::Isometry3d T_w0 = views[0].T_world_camera;
  struct Run {
    const char* name;
    bool cull_revisits;
    int max_keyframes;
  };
  TrackerOptions base;
  base.local_keyframes = 2;     // a small protected window (3 + 2 x 2 keyframes), so the short path
  base.local_ba_keyframes = 3;  // has keyframes outside it
  base.loop_closure = false;    // culling alone
  const int protected_keyframes = base.local_ba_keyframes + 2 * base.local_keyframes;
  int unbounded_keyframes = 0;
  for (const Run& run : {Run{"no culling", false, 0}, Run{"revisits culled", true, 0},
                         Run{"cap", false, protected_keyframes + 2}}) {
    TrackerOptions o = base;
    o.cull_revisits = run.cull_revisits;
    o.max_keyframes = run.max_keyframes;
    RgbdTracker tracker(K_, o);
    int most_keyframes = 0, first_leg_keyframes = 0;
    double worst = 0;
    for (size_t step = 0; step < order.size(); ++step) {
      const View& v = views[static_cast<size_t>(order[step])];
      const TrackingResult r = tracker.track(v.image, v.depth);
      ASSERT_NE(r.state, TrackingState::kLost) << run.name << ", step " << step;
      most_keyframes = std::max(most_keyframes, tracker.keyframeCount());
      if (static_cast<int>(step) == n - 1) first_leg_keyframes = tracker.keyframeCount();
      const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
      worst = std::max(worst, (r.T_world_camera.translation() - truth.translation()).norm());
    }
    // The poses as the map has them now: re-anchored where their keyframe went.
    const std::vector<Eigen::Isometry3d> poses = tracker.trajectory();
    ASSERT_EQ(poses.size(), order.size());
    double worst_map = 0;
    for (size_t step = 0; step < order.size(); ++step) {
      const Eigen::Isometry3d truth =
          T_w0.inverse() * views[static_cast<size_t>(order[step])].T_world_camera;
      worst_map = std::max(worst_map, (poses[step].translation() - truth.translation()).norm());
    }
    const TrackerStats st = tracker.stats();
    std::printf(
        "  %s: %zu snapshots, keyframes %d after the first leg, %d at the end (most %d, %d "
        "culled), %d map points; worst error %.4f m as tracked, %.4f m in the map\n",
        run.name, order.size(), first_leg_keyframes, st.keyframes, most_keyframes,
        st.keyframes_culled, st.map_points, worst, worst_map);
    EXPECT_LT(worst, 0.03) << run.name;
    EXPECT_LT(worst_map, 0.03) << run.name;
    if (!run.cull_revisits && run.max_keyframes == 0) {
      unbounded_keyframes = st.keyframes;
      EXPECT_EQ(st.keyframes_culled, 0);
    } else if (run.cull_revisits) {
      EXPECT_GT(st.keyframes_culled, 0);
      // Three legs over the first: only the protected window's keyframes may be new.
      EXPECT_LE(st.keyframes, first_leg_keyframes + protected_keyframes + 1) << run.name;
      EXPECT_LT(st.keyframes, unbounded_keyframes) << run.name;
    } else {
      EXPECT_LE(most_keyframes, run.max_keyframes) << run.name;
      EXPECT_GT(st.keyframes_culled, 0);
    }
  }
}

// The keyframes' mapping on its own thread takes effect where the inline one does (the start of
// the next call), so both give the same map and poses; only the keyframe snapshots' returned
// pose (before their BA) and when the loop figures are reported differ.
TEST_F(TrackerOnTheSimulator, BackgroundMappingGivesTheSamePoses) {
  std::vector<View> views;
  for (int i = 0; i <= 40; i += 2) views.push_back(view(i));
  std::vector<int> order;  // out and back, with loop closures on the way back
  for (int i = 0; i < static_cast<int>(views.size()); ++i) order.push_back(i);
  for (int i = static_cast<int>(views.size()) - 1; i >= 0; --i) order.push_back(i);
  TrackerOptions o;
  o.loop_min_separation = 6;
  o.loop_min_path_m = 1.0;
  o.loop_cooldown = 1;
  o.background_mapping = false;
  RgbdTracker inline_mapping(K_, o);
  o.background_mapping = true;
  RgbdTracker background(K_, o);
  int keyframes = 0, loops_inline = 0, loops_background = 0;
  double waited_ms = 0;
  for (size_t step = 0; step < order.size(); ++step) {
    const View& v = views[static_cast<size_t>(order[step])];
    const TrackingResult a = inline_mapping.track(v.image, v.depth);
    const TrackingResult b = background.track(v.image, v.depth);
    ASSERT_EQ(a.state, b.state) << "step " << step;
    ASSERT_EQ(a.inliers, b.inliers) << "step " << step;
    ASSERT_EQ(a.new_keyframe, b.new_keyframe) << "step " << step;
    if (!a.new_keyframe) {
      EXPECT_TRUE(a.T_world_camera.isApprox(b.T_world_camera, 1e-12)) << "step " << step;
    }
    keyframes += a.new_keyframe;
    loops_inline += a.loop_closed;
    loops_background += b.loop_closed;
    waited_ms += b.mapping_wait_ms;
  }
  const std::vector<Eigen::Isometry3d> pa = inline_mapping.trajectory();
  const std::vector<Eigen::Isometry3d> pb = background.trajectory();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i)
    EXPECT_TRUE(pa[i].isApprox(pb[i], 1e-12)) << "snapshot " << i;
  const TrackerStats sa = inline_mapping.stats(), sb = background.stats();
  std::printf(
      "  %zu snapshots, %d keyframes, loops closed %d inline / %d in the background, %.1f ms "
      "waited for the background mapping in all\n",
      order.size(), keyframes, loops_inline, loops_background, waited_ms);
  EXPECT_GE(sa.loops_closed, 1) << "the loop closure ran";
  EXPECT_EQ(sa.loops_closed, sb.loops_closed);
  EXPECT_EQ(sa.local_ba_runs, sb.local_ba_runs);
  EXPECT_GT(sa.local_ba_runs, 0);
  EXPECT_EQ(sa.keyframes, sb.keyframes);
  EXPECT_EQ(sa.map_points, sb.map_points);
  // Every result is reported, one call later; the last keyframe's by no call (stats() has it).
  EXPECT_LE(loops_inline - loops_background, 1);
  EXPECT_GE(loops_inline - loops_background, 0);
}

TEST_F(TrackerOnTheSimulator, KeepTrajectoryOffRecordsNothing) {
  TrackerOptions o;
  o.keep_trajectory = false;
  RgbdTracker tracker(K_, o);
  for (int i = 0; i < 3; ++i) {
    const View v = view(i);
    tracker.track(v.image, v.depth);
  }
  EXPECT_TRUE(tracker.trajectory().empty());
}

// The front-end's unseen pixels (no view saw the background) carry no real texture: the pipeline
// masks them out of the tracker. Here a checkerboard stays at one place in every image, as a
// hole that moves with the camera would: masked, it yields no feature and the pose stays right.
TEST_F(TrackerOnTheSimulator, MaskedPixelsGiveNoFeaturesAndCannotPullThePose) {
  auto withBoard = [](const View& v, cv::Mat& image, cv::Mat& mask) {
    image = v.image.clone();
    mask = cv::Mat(image.size(), CV_8UC1, cv::Scalar(255));
    const cv::Rect board(image.cols / 8, image.rows / 4, image.cols * 3 / 8, image.rows / 2);
    cv::Mat patch = image(board);
    for (int y = 0; y < patch.rows; ++y)
      for (int x = 0; x < patch.cols; ++x) {
        const bool white = ((x / 6) + (y / 6)) % 2 == 0;
        if (patch.channels() == 3) {
          patch.at<cv::Vec3b>(y, x) = cv::Vec3b::all(white ? 255 : 0);
        } else {
          patch.at<uchar>(y, x) = white ? 255 : 0;
        }
      }
    mask(board).setTo(0);
  };
  RgbdTracker tracker(K_);
  const View first = view(0);
  const Eigen::Isometry3d T_w0 = first.T_world_camera;
  cv::Mat image, mask;
  withBoard(first, image, mask);
  RgbdTracker unmasked(K_);
  const int features_unmasked = unmasked.track(image, first.depth).features;
  const int features_masked = tracker.track(image, first.depth, mask).features;
  // Without the board the scene gives about as many features as with it masked; the board's
  // corners alone would add many.
  std::printf("  features: unmasked %d, board masked out %d\n", features_unmasked, features_masked);
  EXPECT_LT(features_masked, features_unmasked);
  double worst = 0;
  for (int i = 1; i <= 30; ++i) {
    const View v = view(i);
    withBoard(v, image, mask);
    const TrackingResult r = tracker.track(image, v.depth, mask);
    ASSERT_NE(r.state, TrackingState::kLost) << "snapshot " << i;
    const Eigen::Isometry3d truth = T_w0.inverse() * v.T_world_camera;
    worst = std::max(worst, (r.T_world_camera.translation() - truth.translation()).norm());
  }
  std::printf("  worst position error with the board masked %.4f m\n", worst);
  EXPECT_LT(worst, 0.02);
  // An empty mask: nothing may be detected.
  RgbdTracker blind(K_);
  EXPECT_EQ(blind.track(first.image, first.depth, cv::Mat::zeros(image.size(), CV_8UC1)).features,
            0);
}

TEST(Tracker, RejectsBadInput) {
  RgbdTracker tracker(cv::Matx33d(300, 0, 160, 0, 300, 120, 0, 0, 1));
  EXPECT_THROW(tracker.track(cv::Mat(), cv::Mat()), std::invalid_argument);
  EXPECT_THROW(tracker.track(cv::Mat::zeros(240, 320, CV_8UC1), cv::Mat::zeros(240, 320, CV_16UC1)),
               std::invalid_argument);
  EXPECT_THROW(tracker.track(cv::Mat::zeros(240, 320, CV_8UC1), cv::Mat::zeros(10, 10, CV_32FC1)),
               std::invalid_argument);
  TrackerOptions o;
  o.min_inliers = 2;
  EXPECT_THROW(RgbdTracker(cv::Matx33d::eye(), o), std::invalid_argument);
  o = {};
  o.max_keyframes = 10;  // below the protected window (6 + 2 x 6) and two more
  EXPECT_THROW(RgbdTracker(cv::Matx33d::eye(), o), std::invalid_argument);
  o = {};
  o.loop_max_drift = -0.1;
  EXPECT_THROW(RgbdTracker(cv::Matx33d::eye(), o), std::invalid_argument);
  o = {};
  o.loop_max_drift_floor_m = -1;
  EXPECT_THROW(RgbdTracker(cv::Matx33d::eye(), o), std::invalid_argument);
  EXPECT_STREQ(toString(TrackingState::kRelocalized), "relocalized");
}

}  // namespace
}  // namespace lfslam
