// SPDX-License-Identifier: GPL-3.0-or-later
// The RGB-D tracker under different inputs on a simulated sequence: the speed per snapshot and
// the position error against the ground truth (reference camera, relative to the first
// snapshot, no alignment), so that the front-ends can be compared on the same path.
//   truth   the static scene without people and its exact depth (the ceiling)
//   raw     the reference view with the people and the depth of the nearest surface (people
//           included): what a tracker that sees everything gets
//   masked  raw, with no features on the people (the true masks grown by 31 x 31, as DynaSLAM)
//   lfslam  the light-field front-end: see-through image and static depth (true masks)
// Each mode runs once per back-end variant (--variants):
//   vo       no local bundle adjustment, no loop closure (the tracker before issue 6)
//   ba       local bundle adjustment at each keyframe
//   loop     loop closure only
//   full     both (the tracker's defaults)
// rmse_m is over the poses as track() returned them; rmse_map_m over RgbdTracker::trajectory()
// at the end (every snapshot moved with its keyframe by the later BAs and loop closures).
// ms_* are wall-clock per track() call (they move with the machine's load), cpu_ms the mean
// CPU time of all threads per call (the keyframes' BA included); kf the keyframes in the map at
// the end, culled those the map bound removed.
//
// usage: bench_tracker [--preset A] [--snapshots N] [--modes truth,raw,masked,lfslam]
//                      [--variants vo,ba,loop,full] [--ba-depth-baseline M]
//                      [--ba-keyframes N] [--mapping background|inline] [--verbose 1]
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/core/command_line.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/tracking/rgbd_tracker.h"
#include "tools/bench/bench_util.h"

int main(int argc, char** argv) {
  using namespace lfslam;
  std::string preset = "A";
  int snapshots = 100;
  std::vector<std::string> modes = {"truth", "raw", "masked", "lfslam"};
  std::vector<std::string> variants = {"full"};
  bool verbose = false;
  TrackerOptions defaults;
  double depth_baseline = defaults.depth_baseline_m;
  int ba_keyframes = defaults.local_ba_keyframes;
  bool background_mapping = defaults.background_mapping;
  auto app = makeCommandLine("bench_tracker",
                             "The RGB-D tracker under different inputs on a simulated sequence.",
                             "  0  done\n  1  a failure\n  2  a bad command line\n");
  app->add_option("--preset", preset, "the preset (default A)")->check(oneOf(sim::presetNames()));
  app->add_option_function<int>(
         "--snapshots", [&](int n) { snapshots = std::max(2, n); }, "snapshots (default 100)")
      ->check(nonNegativeInteger());
  app->add_option_function<std::string>(
      "--modes", [&](const std::string& v) { modes = bench::split(v); },
      "comma-separated: truth, raw, masked, lfslam");
  app->add_option_function<std::string>(
      "--variants", [&](const std::string& v) { variants = bench::split(v); },
      "comma-separated: vo, ba, loop, full");
  app->add_option("--ba-depth-baseline", depth_baseline, "TrackerOptions::depth_baseline_m")
      ->check(positiveNumber());
  app->add_option("--ba-keyframes", ba_keyframes, "TrackerOptions::local_ba_keyframes")
      ->check(nonNegativeInteger());
  app->add_option_function<std::string>(
         "--mapping", [&](const std::string& v) { background_mapping = v == "background"; },
         "the mapping thread (background) or inline")
      ->check(oneOf({"background", "inline"}));
  app->add_option_function<std::string>(
         "--verbose", [&](const std::string& v) { verbose = v == "1"; }, "1: every snapshot")
      ->check(oneOf({"0", "1"}));
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  const sim::Simulator simulator(sim::presetOptions(preset));
  const int ref = simulator.referenceCamera();
  const ArrayGeometry geometry(simulator.calibration(), ref);
  const int ref_view = geometry.referenceView();
  const CameraModel& model = simulator.calibration().camera(ref);
  const cv::Matx33d K = model.cameraMatrix();
  cv::Mat mx, my;
  model.undistortMaps(K, model.resolution, mx, my);
  snapshots = std::min(snapshots, simulator.snapshotCount());
  std::printf("# bench_tracker: preset %s, %d snapshots at 10 Hz, 720x540, tracker defaults\n",
              preset.c_str(), snapshots);
  for (const std::string& v : variants)
    if (v != "vo" && v != "ba" && v != "loop" && v != "full") {
      std::fprintf(stderr, "unknown variant %s (vo, ba, loop, full)\n", v.c_str());
      return 2;
    }
  std::printf("%-8s %-5s %8s %10s %8s %7s %5s %9s %7s %6s %7s %5s %9s %6s %6s\n", "mode", "var",
              "rmse_m", "rmse_map_m", "final_m", "path_m", "lost", "ms_median", "ms_mean", "ms_p90",
              "cpu_ms", "kf", "ba_ms/kf", "loops", "culled");
  std::unique_ptr<LightFieldFrontEnd> frontend;
  const cv::Mat grow = cv::getStructuringElement(cv::MORPH_RECT, {31, 31});
  for (const std::string& mode : modes)
    for (const std::string& variant : variants) {
      if (mode == "lfslam" && !frontend) {
        FrontEndOptions fo;
        fo.backend = ComputeBackend::kCpu;
        frontend = std::make_unique<LightFieldFrontEnd>(geometry, fo);
      }
      TrackerOptions to;
      to.depth_baseline_m = depth_baseline;
      to.local_ba_keyframes = ba_keyframes;
      to.background_mapping = background_mapping;
      to.local_ba = variant == "ba" || variant == "full";
      to.loop_closure = variant == "loop" || variant == "full";
      RgbdTracker tracker(K, to);
      std::vector<Eigen::Isometry3d> truths;
      const Eigen::Isometry3d T_w0 = simulator.cameraPose(0, ref);
      double sse = 0, path = 0, final_error = 0;
      int lost = 0;
      std::vector<double> ms, cpu_ms;
      Eigen::Vector3d previous = Eigen::Vector3d::Zero();
      for (int i = 0; i < snapshots; ++i) {
        cv::Mat image, depth, mask;
        if (mode == "lfslam") {
          const GroundTruthSnapshot truth = simulator.render(i);
          FrontEndInput in;
          for (const Frame& f : truth.snapshot.frames) in.images.push_back(f.image);
          in.dynamic_probability = truth.masks;
          const FrontEndOutput out = frontend->process(in);
          image = out.refocused;
          depth = out.depth;
          mask = out.unseen.empty() ? cv::Mat() : ~out.unseen;  // no features where nobody saw
          (void)ref_view;
        } else {
          const sim::ViewRender r = simulator.renderView(i, ref, mode != "truth", true);
          cv::remap(r.image, image, mx, my, cv::INTER_LINEAR);
          cv::remap(r.depth, depth, mx, my, cv::INTER_NEAREST);
          if (mode == "masked") {
            cv::Mat people;
            cv::remap(r.mask, people, mx, my, cv::INTER_NEAREST);
            cv::dilate(people, people, grow);
            mask = ~people;
          }
        }
        const double cpu_before = bench::processCpuMs();
        const TrackingResult t = tracker.track(image, depth, mask);
        // CPU time of all threads during the call: what the tracker costs whatever the
        // machine's load (the wall time on a shared machine is not).
        cpu_ms.push_back(bench::processCpuMs() - cpu_before);
        ms.push_back(t.ms);
        lost += t.state == TrackingState::kLost;
        const Eigen::Isometry3d truth = T_w0.inverse() * simulator.cameraPose(i, ref);
        truths.push_back(truth);
        const double e = (t.T_world_camera.translation() - truth.translation()).norm();
        sse += e * e;
        if (verbose)
          std::printf(
              "  %s %3d %-11s features %4d matches %4d inliers %4d kf %d ba %.1f ms loop %d/%d "
              "error %.4f m\n",
              mode.c_str(), i, toString(t.state), t.features, t.matches, t.inliers, t.new_keyframe,
              t.local_ba_ms, t.loop_detected, t.loop_closed, e);
        final_error = e;
        path += (truth.translation() - previous).norm();
        previous = truth.translation();
      }
      const std::vector<Eigen::Isometry3d> map_poses = tracker.trajectory();
      double sse_map = 0;
      for (size_t i = 0; i < map_poses.size() && i < truths.size(); ++i)
        sse_map += (map_poses[i].translation() - truths[i].translation()).squaredNorm();
      const TrackerStats st = tracker.stats();
      char loops[32];
      std::snprintf(loops, sizeof loops, "%d/%d", st.loops_closed, st.loops_detected);
      std::printf(
          "%-8s %-5s %8.4f %10.4f %8.4f %7.2f %5d %9.1f %7.1f %6.1f %7.1f %5d %9.1f %6s %6d\n",
          mode.c_str(), variant.c_str(), std::sqrt(sse / snapshots), std::sqrt(sse_map / snapshots),
          final_error, path, lost, bench::median(ms), bench::mean(ms), bench::percentile(ms, 0.9),
          bench::mean(cpu_ms), tracker.keyframeCount(),
          st.local_ba_runs ? st.local_ba_ms / st.local_ba_runs : 0.0, loops, st.keyframes_culled);
      std::fflush(stdout);
    }
  return 0;
}
