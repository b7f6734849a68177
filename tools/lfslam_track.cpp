// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam-track: the tracker on a dataset folder (docs/dataset.md), offline, under one of three
// front-ends, writing the trajectory as a TUM file for lfslam-eval.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/version.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/evaluation/trajectory.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/snapshot/snapshot_pipeline.h"
#include "pipeline/tracking/rgbd_odometry_peer.h"
#include "pipeline/tracking/rgbd_tracker.h"
#include "tools/bench/bench_util.h"

namespace {

constexpr const char* kUsage = R"(usage:
  lfslam-track --dataset DIR --out TRAJECTORY.txt [--input lfslam|raw|masked]
               [--segmentation files|dnn|fused] [--backend cpu|opencl] [--snapshots N]
               [--tracker features|rgbd-odometry] [--cache DIR] [--seed N]
               [--map-out TRAJECTORY.txt] [--summary SUMMARY.json] [--memory on|off]

Runs the RGB-D tracker over a dataset folder and writes the reference camera's poses (camera to
world, the world being the first snapshot's camera) in TUM format: t tx ty tz qx qy qz qw.
  --input lfslam  the see-through image of the static background and its depth (default)
          raw     the reference image and a multi-view depth that ignores the people
          masked  raw, with no features on the people (masks grown by 31 x 31, as DynaSLAM)
  --segmentation  where the people come from: the dataset's segmasks/ (files, default), the
                  person network (dnn), or the fused segmenter (fused: the network with the
                  remembered background and the tracker's poses, exactly as lfslamd runs it,
                  through its SnapshotPipeline; --input lfslam, --tracker features, no --cache)
  --tracker features       our RGB-D feature tracker (default)
            rgbd-odometry  OpenCV contrib's dense RgbdOdometry, frame to frame (an outside peer;
                           a failed compute() is a loss and keeps the last pose)
  --cache DIR     keep the front-end's outputs (image, depth, mask per snapshot) in DIR and read
                  them back on a later run: the tracker is what is run again (one folder per
                  dataset; lfslam and raw/masked have their own). lfslam's outputs depend on the
                  poses of the run that made them (the static depth memory, as in lfslamd); a
                  run resumed from a partial cache starts the memory afresh
  --seed N        cv::setRNGSeed(N) before tracking, for RANSAC that draws from cv::theRNG()
  --map-out FILE  also write the features tracker's final map trajectory (local BA and loop
                  closures applied to every snapshot after the fact); --out has the poses as
                  track() returned them
  --summary FILE  a JSON summary: snapshots, losses, states, loops, keyframes, ms, and the
                  snapshots that reported a closed loop or were not tracked from the map
  --memory on|off lfslam: the static depth memory at the tracked poses, as lfslamd (on, default)
                  or every snapshot alone (off; cached in a folder of its own)
Prints the tracking states and the time per snapshot; compare with the dataset's ground truth:
  lfslam-eval --gt DIR/groundtruth.txt --est TRAJECTORY.txt
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--version") {
    std::cout << lfslam::versionLine("lfslam-track") << "\n";
    return 0;
  }
  using namespace lfslam;
  std::string dataset, out, input = "lfslam", segmentation = "files", backend = "cpu";
  std::string tracker_kind = "features", cache, map_out, summary, memory_mode = "on";
  int limit = -1, seed = -1;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "-h" || a == "--help") {
        std::printf("%s", kUsage);
        return 0;
      }
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      const std::string v = argv[++i];
      // A whole non-negative number, or a message that names the option.
      auto count = [&]() {
        size_t used = 0;
        int n = -1;
        try {
          n = std::stoi(v, &used);
        } catch (const std::exception&) {
        }
        if (n < 0 || used != v.size()) throw UsageError(a + " " + v + ": not a whole number >= 0");
        return n;
      };
      if (a == "--dataset")
        dataset = v;
      else if (a == "--out")
        out = v;
      else if (a == "--input")
        input = v;
      else if (a == "--segmentation")
        segmentation = v;
      else if (a == "--backend")
        backend = v;
      else if (a == "--snapshots")
        limit = count();
      else if (a == "--tracker")
        tracker_kind = v;
      else if (a == "--cache")
        cache = v;
      else if (a == "--seed")
        seed = count();
      else if (a == "--map-out")
        map_out = v;
      else if (a == "--summary")
        summary = v;
      else if (a == "--memory")
        memory_mode = v;
      else
        throw UsageError("unknown option " + a);
    }
    if (dataset.empty() || out.empty()) throw UsageError("--dataset and --out are required");
    if (input != "lfslam" && input != "raw" && input != "masked")
      throw UsageError("--input must be lfslam, raw or masked");
    if (segmentation != "files" && segmentation != "dnn" && segmentation != "fused")
      throw UsageError("--segmentation must be files, dnn or fused");
    if (segmentation == "fused" && (input != "lfslam" || tracker_kind != "features"))
      throw UsageError(
          "--segmentation fused needs --input lfslam and --tracker features (it segments "
          "with the tracker's poses)");
    if (segmentation == "fused" && !cache.empty())
      throw UsageError(
          "--segmentation fused has no --cache: its masks depend on the run's own poses");
    if (backend != "cpu" && backend != "opencl")
      throw UsageError("--backend must be cpu or opencl");
    if (memory_mode != "on" && memory_mode != "off") throw UsageError("--memory must be on or off");
    if (tracker_kind != "features" && tracker_kind != "rgbd-odometry")
      throw UsageError("--tracker must be features or rgbd-odometry");
    if (!map_out.empty() && tracker_kind != "features")
      throw UsageError("--map-out needs --tracker features (the peer has no map)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-track: %s\n%s", e.what(), kUsage);
    return 2;
  }
  try {
    if (!std::filesystem::is_directory(dataset))
      throw std::runtime_error(dataset + ": no such dataset folder");
    const DatasetReader reader(dataset);

    const ArrayGeometry geometry(reader.calibration(), reader.reference());
    FrontEndOptions fo;
    fo.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
    fo.completion.enabled = segmentation == "dnn";
    std::unique_ptr<LightFieldFrontEnd> frontend;  // made on the first cache miss only
    // lfslam: as in lfslamd, the front-end remembers the static depth at the tracked poses.
    StaticDepthMemoryOptions memory_options;
    memory_options.enabled = memory_mode == "on";
    StaticDepthMemory memory(geometry, memory_options);
    std::unique_ptr<DnnSegmenter> dnn;  // dnn; fused has its own inside the pipeline
    if (segmentation == "dnn") dnn = std::make_unique<DnnSegmenter>(DnnSegmenterOptions{});
    const CameraModel& model = reader.calibration().camera(reader.reference());
    // fused: segmenter, front-end, tracker and memory as lfslamd holds them (its masks need the
    // tracker's poses, so the tracker is the pipeline's).
    std::unique_ptr<SnapshotPipeline> pipeline;
    std::unique_ptr<RgbdTracker> own_tracker;
    std::unique_ptr<RgbdOdometryPeer> peer;
    if (seed >= 0) cv::setRNGSeed(seed);
    if (segmentation == "fused") {
      SnapshotPipelineOptions po;
      po.frontend.backend = fo.backend;
      po.segmentation.kind = "fused";
      po.memory_options = memory_options;
      pipeline = std::make_unique<SnapshotPipeline>(reader.calibration(), reader.reference(), po);
    } else if (tracker_kind == "features") {
      own_tracker = std::make_unique<RgbdTracker>(model.cameraMatrix());
    } else {
      peer = std::make_unique<RgbdOdometryPeer>(model.cameraMatrix());
    }
    RgbdTracker* tracker = pipeline ? pipeline->tracker() : own_tracker.get();
    cv::Mat mx, my;
    model.undistortMaps(model.cameraMatrix(), model.resolution, mx, my);
    const cv::Mat grow = cv::getStructuringElement(cv::MORPH_RECT, {31, 31});
    // raw and masked share one front-end pass (no people given to it); lfslam has its own.
    std::filesystem::path cache_dir;
    if (!cache.empty()) {
      // lfslam without the memory gives other outputs: a folder of its own.
      const std::string kind = input != "lfslam"      ? "raw-"
                               : memory_mode == "off" ? "lfslam-nomemory-"
                                                      : "lfslam-";
      cache_dir = std::filesystem::path(cache) / (kind + segmentation + "-" + backend);
      std::filesystem::create_directories(cache_dir);
    }
    std::ofstream trajectory(out);
    if (!trajectory) throw std::runtime_error(out + ": cannot write");
    trajectory << "# lfslam-track " << dataset << " --input " << input << " --segmentation "
               << segmentation << " --tracker " << tracker_kind << "\n# t tx ty tz qx qy qz qw\n"
               << std::fixed << std::setprecision(9);
    const int n = limit > 0 ? std::min(limit, reader.size()) : reader.size();
    std::map<std::string, int> states;
    std::vector<double> frontend_ms, tracker_ms, stamps;
    int cached = 0, losses = 0;
    // Snapshots whose result reported a closed loop (with the mapping thread: the snapshot after
    // the keyframe that found it), and those not tracked from the local map, with their state.
    std::vector<int> loop_snapshots;
    std::vector<std::pair<int, std::string>> off_tracking;
    // A tracked snapshot's pose and state into the trajectory and the counts.
    auto record = [&](int i, double t_s, const Eigen::Isometry3d& T_world_camera,
                      const std::string& state, bool lost, bool loop_closed) {
      ++states[state];
      if (lost) ++losses;
      if (loop_closed) loop_snapshots.push_back(i);
      if (state != "tracking") off_tracking.emplace_back(i, state);
      stamps.push_back(t_s);
      const Eigen::Quaterniond q(T_world_camera.rotation());
      const Eigen::Vector3d p = T_world_camera.translation();
      trajectory << t_s << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' '
                 << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
    };
    for (int i = 0; i < n; ++i) {
      if (pipeline) {
        const SnapshotResult r = pipeline->process(reader.read(i).snapshot);
        frontend_ms.push_back(r.frontend.timings.total());
        if (!r.tracked) {
          ++states["no reference"];
          continue;
        }
        tracker_ms.push_back(r.tracking.ms);
        record(i, reader.timestampNs(i) * 1e-9, r.tracking.T_world_camera,
               toString(r.tracking.state), r.tracking.state == TrackingState::kLost,
               r.tracking.loop_closed);
        continue;
      }
      char name[32];
      std::snprintf(name, sizeof name, "%06d", i);
      const std::filesystem::path image_file = cache_dir / (std::string(name) + ".png");
      const std::filesystem::path depth_file = cache_dir / (std::string(name) + "_depth.tiff");
      const std::filesystem::path unseen_file = cache_dir / (std::string(name) + "_unseen.png");
      const std::filesystem::path missing_file = cache_dir / (std::string(name) + ".missing");
      // masked: the reference view's people, undistorted and grown (0: none), kept too, as
      // reading a snapshot's files for them costs as much as tracking it.
      const std::filesystem::path dynamic_file = cache_dir / (std::string(name) + "_dynamic.png");
      const bool masked_cached = input == "masked" && std::filesystem::exists(dynamic_file);
      // The people are needed by the front-end (lfslam) and by the masked input only.
      const bool need_people =
          (input == "masked" && !masked_cached) || cache_dir.empty() ||
          !(std::filesystem::exists(image_file) || std::filesystem::exists(missing_file));
      GroundTruthSnapshot s;
      std::vector<cv::Mat> people;
      if (need_people) {
        s = reader.read(i);
        people = dnn ? dnn->dynamicProbability(s.snapshot) : s.masks;  // files: empty w/o segmasks/
      }
      cv::Mat image, depth, unseen;
      bool missing = false;
      const double t_s = reader.timestampNs(i) * 1e-9;
      std::unique_ptr<FrontEndOutput> fresh;  // this snapshot's front-end output, for the memory
      if (!cache_dir.empty() && std::filesystem::exists(missing_file)) {
        missing = true;
        ++cached;
      } else if (!cache_dir.empty() && std::filesystem::exists(image_file)) {
        memory.clear();  // a resumed cache: what came before was not remembered
        image = cv::imread(image_file.string(), cv::IMREAD_UNCHANGED);
        depth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);
        if (std::filesystem::exists(unseen_file))
          unseen = cv::imread(unseen_file.string(), cv::IMREAD_UNCHANGED);
        if (image.empty() || depth.type() != CV_32FC1 || depth.size() != image.size())
          throw std::runtime_error(depth_file.string() +
                                   ": unreadable cache entry (delete the cache folder)");
        ++cached;
      } else {
        if (s.snapshot.frames.empty()) s = reader.read(i);
        if (!frontend) frontend = std::make_unique<LightFieldFrontEnd>(geometry, fo);
        FrontEndInput in;
        for (const Frame& f : s.snapshot.frames) in.images.push_back(f.image);
        if (input == "lfslam") in.dynamic_probability = people;
        if (input == "lfslam") in.remembered_disparity = memory.predictAt(t_s);
        fresh = std::make_unique<FrontEndOutput>(frontend->process(in));
        const FrontEndOutput& o = *fresh;
        frontend_ms.push_back(o.timings.total());
        missing = o.conditions & kReferenceMissing;
        if (!missing) {
          image = input == "lfslam" ? o.refocused : o.reference;
          depth = o.depth;
          if (input == "lfslam") unseen = o.unseen;
        }
        if (!cache_dir.empty()) {
          if (missing) {
            std::ofstream(missing_file) << "reference missing\n";
          } else {
            // The image last, written under another name and renamed: its presence means the
            // entry is whole, so an interrupted run is resumed, not misread.
            if (!cv::imwrite(depth_file.string(), depth) ||
                (!unseen.empty() && !cv::imwrite(unseen_file.string(), unseen)))
              throw std::runtime_error(depth_file.string() + ": cannot write the cache");
            const std::filesystem::path partial = cache_dir / (std::string(name) + ".part.png");
            if (!cv::imwrite(partial.string(), image))
              throw std::runtime_error(partial.string() + ": cannot write the cache");
            std::filesystem::rename(partial, image_file);
          }
        }
      }
      if (missing) {
        ++states["no reference"];
        continue;
      }
      cv::Mat mask;
      if (input == "lfslam" && !unseen.empty()) mask = ~unseen;
      const size_t ref = static_cast<size_t>(geometry.referenceView());
      if (masked_cached) {
        const cv::Mat dynamic = cv::imread(dynamic_file.string(), cv::IMREAD_UNCHANGED);
        if (dynamic.size() != image.size() || dynamic.type() != CV_8UC1)
          throw std::runtime_error(dynamic_file.string() +
                                   ": unreadable cache entry (delete the cache folder)");
        mask = ~dynamic;
      } else if (input == "masked") {
        cv::Mat dynamic = cv::Mat::zeros(image.size(), CV_8UC1);
        if (ref < people.size() && !people[ref].empty()) {
          dynamic = people[ref].type() == CV_8UC1 ? people[ref] > 127 : people[ref] >= 0.7;
          cv::remap(dynamic, dynamic, mx, my, cv::INTER_NEAREST);
          cv::dilate(dynamic, dynamic, grow);
        }
        mask = ~dynamic;
        if (!cache_dir.empty()) {
          const std::filesystem::path partial = cache_dir / (std::string(name) + ".part_dyn.png");
          if (!cv::imwrite(partial.string(), dynamic))
            throw std::runtime_error(partial.string() + ": cannot write the cache");
          std::filesystem::rename(partial, dynamic_file);
        }
      }
      Eigen::Isometry3d T_world_camera;
      bool lost = false;
      if (tracker) {
        const TrackingResult t = tracker->track(image, depth, mask, t_s);
        tracker_ms.push_back(t.ms);
        lost = t.state == TrackingState::kLost;
        T_world_camera = t.T_world_camera;
        record(i, t_s, T_world_camera, toString(t.state), lost, t.loop_closed);
      } else {
        const RgbdOdometryPeerResult r = peer->track(image, depth, mask);
        tracker_ms.push_back(r.ms);
        lost = r.lost;
        T_world_camera = r.T_world_camera;
        record(i, t_s, T_world_camera, r.lost ? "lost" : "tracking", lost, false);
      }
      if (fresh && input == "lfslam") memory.update(*fresh, T_world_camera, t_s, lost);
    }
    trajectory.close();
    if (!trajectory) throw std::runtime_error(out + ": write failed");
    if (!map_out.empty()) {
      const std::vector<Eigen::Isometry3d> poses = tracker->trajectory();
      if (poses.size() != stamps.size())
        throw std::runtime_error("the map trajectory has " + std::to_string(poses.size()) +
                                 " poses for " + std::to_string(stamps.size()) + " snapshots");
      evaluation::Trajectory map_trajectory(poses.size());
      for (size_t k = 0; k < poses.size(); ++k)
        map_trajectory[k] = {stamps[k], poses[k].translation(),
                             Eigen::Quaterniond(poses[k].rotation())};
      evaluation::writeTum(map_out, map_trajectory);  // names the file where it fails
    }
    std::printf("lfslam-track: %d snapshots of %s, input %s, segmentation %s, tracker %s -> %s\n",
                n, dataset.c_str(), input.c_str(), segmentation.c_str(), tracker_kind.c_str(),
                out.c_str());
    for (const auto& [state, count] : states) std::printf("  %-12s %d\n", state.c_str(), count);
    std::printf("  ms median: front-end %.1f (%d snapshots from the cache), tracker %.1f\n",
                frontend_ms.empty() ? 0.0 : bench::median(frontend_ms), cached,
                tracker_ms.empty() ? 0.0 : bench::median(tracker_ms));
    TrackerStats st;
    if (tracker) {
      st = tracker->stats();
      std::printf(
          "  %d keyframes; local BA: %d runs, %.1f ms each; loops: %d detected, %d closed\n",
          tracker->keyframeCount(), st.local_ba_runs,
          st.local_ba_runs ? st.local_ba_ms / st.local_ba_runs : 0.0, st.loops_detected,
          st.loops_closed);
    }
    if (!summary.empty()) {
      std::ofstream j(summary);
      j << "{\"dataset\": \"" << dataset << "\", \"input\": \"" << input << "\", \"tracker\": \""
        << tracker_kind << "\", \"seed\": " << seed << ", \"snapshots\": " << n
        << ", \"tracked\": " << stamps.size() << ", \"losses\": " << losses
        << ", \"cached\": " << cached << ", \"keyframes\": " << (tracker ? st.keyframes : 0)
        << ", \"loops_detected\": " << st.loops_detected
        << ", \"loops_closed\": " << st.loops_closed
        << ", \"frontend_ms_median\": " << (frontend_ms.empty() ? 0.0 : bench::median(frontend_ms))
        << ", \"tracker_ms_median\": " << (tracker_ms.empty() ? 0.0 : bench::median(tracker_ms))
        << ", \"states\": {";
      bool first = true;
      for (const auto& [state, count] : states) {
        j << (first ? "" : ", ") << '"' << state << "\": " << count;
        first = false;
      }
      j << "}, \"loops_closed_at\": [";
      for (size_t k = 0; k < loop_snapshots.size(); ++k) j << (k ? ", " : "") << loop_snapshots[k];
      j << "], \"not_tracking\": [";
      for (size_t k = 0; k < off_tracking.size(); ++k) {
        j << (k ? ", " : "") << "[" << off_tracking[k].first << ", \"" << off_tracking[k].second
          << "\"]";
      }
      j << "]}\n";
      if (!j) throw std::runtime_error(summary + ": cannot write");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-track: %s\n", e.what());
    return 2;
  }
  return 0;
}
