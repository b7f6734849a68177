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

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/command_line.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/evaluation/trajectory.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/frontend/static_depth_memory.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/snapshot/snapshot_pipeline.h"
#include "pipeline/tracking/rgbd_odometry_peer.h"
#include "pipeline/tracking/rgbd_tracker.h"
#include "tools/bench/bench_util.h"

namespace lfslam {
namespace {

namespace fs = std::filesystem;

constexpr const char* kDescription =
    "Runs the RGB-D tracker over a dataset folder (docs/dataset.md) and writes the reference "
    "camera's poses (camera to world, the world being the first snapshot's camera) in TUM "
    "format: t tx ty tz qx qy qz qw. Prints the tracking states and the time per snapshot; "
    "compare with the dataset's ground truth: lfslam-eval --gt DIR/groundtruth.txt --est "
    "TRAJECTORY.txt";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  2  a bad command line, dataset, cache or output file (the message names it)\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The choices, parsed once (addChoice); their names for what the run prints.
enum class Input { kLfslam, kRaw, kMasked };
enum class People { kFiles, kDnn, kFused };
enum class TrackerKind { kFeatures, kRgbdOdometry };
const std::map<std::string, Input> kInputs = {
    {"lfslam", Input::kLfslam}, {"raw", Input::kRaw}, {"masked", Input::kMasked}};
const std::map<std::string, People> kPeople = {
    {"files", People::kFiles}, {"dnn", People::kDnn}, {"fused", People::kFused}};
const std::map<std::string, TrackerKind> kTrackers = {
    {"features", TrackerKind::kFeatures}, {"rgbd-odometry", TrackerKind::kRgbdOdometry}};
const std::map<std::string, ComputeBackend> kBackends = {{"cpu", ComputeBackend::kCpu},
                                                         {"opencl", ComputeBackend::kOpenCl}};
const std::map<std::string, bool> kOnOff = {{"on", true}, {"off", false}};

struct Options {
  std::string dataset, out, cache, map_out, summary;
  Input input = Input::kLfslam;
  People segmentation = People::kFiles;
  ComputeBackend backend = ComputeBackend::kCpu;
  TrackerKind tracker = TrackerKind::kFeatures;
  bool memory = true;
  int limit = -1, seed = -1;
  std::string inputName() const { return choiceName(kInputs, input); }
  std::string segmentationName() const { return choiceName(kPeople, segmentation); }
  std::string trackerName() const { return choiceName(kTrackers, tracker); }
};

void addOptions(CLI::App& app, Options& o) {
  app.add_option("--dataset", o.dataset, "the dataset folder")->required();
  app.add_option("--out", o.out, "the trajectory, TUM")->required();
  addChoice(app, "--input", o.input, kInputs,
            "lfslam: the see-through image of the static background and its depth "
            "(default); raw: the reference image and a multi-view depth that ignores the "
            "people; masked: raw, with no features on the people (masks grown by 31 x 31, "
            "as DynaSLAM)");
  addChoice(app, "--segmentation", o.segmentation, kPeople,
            "where the people come from: the dataset's segmasks/ (files, default), the "
            "person network (dnn), or the fused segmenter (fused: the network with the "
            "remembered background and the tracker's poses, exactly as lfslamd runs it, "
            "through its SnapshotPipeline; --input lfslam, --tracker features, no --cache)");
  addChoice(app, "--backend", o.backend, kBackends, "the front-end's backend");
  app.add_option("--snapshots", o.limit, "the first N snapshots only")->check(nonNegativeInteger());
  addChoice(app, "--tracker", o.tracker, kTrackers,
            "features: our RGB-D feature tracker (default); rgbd-odometry: OpenCV "
            "contrib's dense RgbdOdometry, frame to frame (an outside peer; a failed "
            "compute() is a loss and keeps the last pose)");
  app.add_option("--cache", o.cache,
                 "keep the front-end's outputs (image, depth, mask per snapshot) in DIR and read "
                 "them back on a later run: the tracker is what is run again (one folder per "
                 "dataset). lfslam's outputs depend on the poses of the run that made them (the "
                 "static depth memory, as in lfslamd); a run resumed from a partial cache starts "
                 "the memory afresh");
  app.add_option("--seed", o.seed, "cv::setRNGSeed(N) before tracking, for RANSAC")
      ->check(nonNegativeInteger());
  app.add_option("--map-out", o.map_out,
                 "also write the features tracker's final map trajectory (local BA and loop "
                 "closures applied to every snapshot after the fact); --out has the poses as "
                 "track() returned them");
  app.add_option("--summary", o.summary,
                 "a JSON summary: snapshots, losses, states, loops, keyframes, ms, and the "
                 "snapshots that reported a closed loop or were not tracked from the map");
  addChoice(app, "--memory", o.memory, kOnOff,
            "lfslam: the static depth memory at the tracked poses, as lfslamd (on, "
            "default), or every snapshot alone (off; cached in a folder of its own)");
}

// The options that do not go together.
void checkCombination(const Options& o) {
  if (o.segmentation == People::kFused &&
      (o.input != Input::kLfslam || o.tracker != TrackerKind::kFeatures))
    throw UsageError(
        "--segmentation fused needs --input lfslam and --tracker features (it segments with "
        "the tracker's poses)");
  if (o.segmentation == People::kFused && !o.cache.empty())
    throw UsageError(
        "--segmentation fused has no --cache: its masks depend on the run's own poses");
  if (!o.map_out.empty() && o.tracker != TrackerKind::kFeatures)
    throw UsageError("--map-out needs --tracker features (the peer has no map)");
}

// What the run counts, for the printed and the JSON summary.
struct Tally {
  std::map<std::string, int> states;
  std::vector<double> frontend_ms, tracker_ms, stamps;
  int cached = 0, losses = 0;
  // Snapshots whose result reported a closed loop (with the mapping thread: the snapshot after
  // the keyframe that found it), and those not tracked from the local map, with their state.
  std::vector<int> loop_snapshots;
  std::vector<std::pair<int, std::string>> off_tracking;
};

// The trajectory file: every tracked snapshot's pose, counted in the tally.
class TrajectoryWriter {
 public:
  TrajectoryWriter(const Options& o, Tally& tally) : path_(o.out), tally_(tally), file_(o.out) {
    if (!file_) throw std::runtime_error(o.out + ": cannot write");
    file_ << "# lfslam-track " << o.dataset << " --input " << o.inputName() << " --segmentation "
          << o.segmentationName() << " --tracker " << o.trackerName()
          << "\n# t tx ty tz qx qy qz qw\n"
          << std::fixed << std::setprecision(9);
  }
  void record(int i, double t_s, const Eigen::Isometry3d& T_world_camera, const std::string& state,
              bool lost, bool loop_closed) {
    ++tally_.states[state];
    if (lost) ++tally_.losses;
    if (loop_closed) tally_.loop_snapshots.push_back(i);
    if (state != "tracking") tally_.off_tracking.emplace_back(i, state);
    tally_.stamps.push_back(t_s);
    const Eigen::Quaterniond q(T_world_camera.rotation());
    const Eigen::Vector3d p = T_world_camera.translation();
    file_ << t_s << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' ' << q.y()
          << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  void close() {
    file_.close();
    if (!file_) throw std::runtime_error(path_ + ": write failed");
  }

 private:
  std::string path_;
  Tally& tally_;
  std::ofstream file_;
};

// What the tracker is given for one snapshot.
struct TrackerInput {
  cv::Mat image, depth, mask;
  bool missing = false;                   // no reference view
  std::unique_ptr<FrontEndOutput> fresh;  // computed now (not from the cache): for the memory
};

// The front-ends other than fused: lfslam, raw or masked over the files' or the network's people,
// each snapshot's output optionally kept in a cache folder.
class OfflineFrontEnd {
 public:
  OfflineFrontEnd(const Options& o, const DatasetReader& reader)
      : o_(o),
        reader_(reader),
        geometry_(reader.calibration(), reader.reference()),
        memory_(geometry_, memoryOptions(o)),
        grow_(cv::getStructuringElement(cv::MORPH_RECT, {31, 31})) {
    fo_.backend = o.backend;
    fo_.completion.enabled = o.segmentation == People::kDnn;
    if (o.segmentation == People::kDnn)
      dnn_ = std::make_unique<DnnSegmenter>(DnnSegmenterOptions{});
    const CameraModel& model = reader.calibration().camera(reader.reference());
    model.undistortMaps(model.cameraMatrix(), model.resolution, mx_, my_);
    if (!o.cache.empty()) {
      // raw and masked share one front-end pass (no people given to it); lfslam without the
      // memory gives other outputs: a folder of its own.
      const std::string kind = o.input != Input::kLfslam ? "raw-"
                               : !o.memory               ? "lfslam-nomemory-"
                                                         : "lfslam-";
      cache_dir_ = fs::path(o.cache) /
                   (kind + o.segmentationName() + "-" + choiceName(kBackends, o.backend));
      fs::create_directories(cache_dir_);
    }
  }

  static StaticDepthMemoryOptions memoryOptions(const Options& o) {
    StaticDepthMemoryOptions m;
    m.enabled = o.memory;
    return m;
  }

  TrackerInput next(int i, double t_s, Tally& tally) {
    const Files f = files(i);
    const bool masked_cached = o_.input == Input::kMasked && fs::exists(f.dynamic);
    // The people are needed by the front-end (lfslam) and by the masked input only.
    const bool need_people = (o_.input == Input::kMasked && !masked_cached) || cache_dir_.empty() ||
                             !(fs::exists(f.image) || fs::exists(f.missing));
    GroundTruthSnapshot s;
    std::vector<cv::Mat> people;
    if (need_people) {
      s = reader_.read(i);
      people = dnn_ ? dnn_->dynamicProbability(s.snapshot) : s.masks;  // files: empty w/o segmasks/
    }
    TrackerInput in;
    cv::Mat unseen;
    if (!cache_dir_.empty() && fs::exists(f.missing)) {
      in.missing = true;
      ++tally.cached;
    } else if (!cache_dir_.empty() && fs::exists(f.image)) {
      readCache(f, in, unseen);
      ++tally.cached;
    } else {
      compute(i, t_s, s, people, in, unseen, tally);
      if (!cache_dir_.empty()) writeCache(f, in, unseen);
    }
    if (in.missing) return in;
    if (o_.input == Input::kLfslam && !unseen.empty()) in.mask = ~unseen;
    if (masked_cached) {
      const cv::Mat dynamic = cv::imread(f.dynamic.string(), cv::IMREAD_UNCHANGED);
      if (dynamic.size() != in.image.size() || dynamic.type() != CV_8UC1)
        throw std::runtime_error(f.dynamic.string() +
                                 ": unreadable cache entry (delete the cache folder)");
      in.mask = ~dynamic;
    } else if (o_.input == Input::kMasked) {
      in.mask = ~maskedPeople(people, in.image.size(), f);
    }
    return in;
  }

  // lfslam: the memory learns the snapshot at its tracked pose.
  void remember(const TrackerInput& in, const Eigen::Isometry3d& T_world_camera, double t_s,
                bool lost) {
    if (in.fresh && o_.input == Input::kLfslam)
      memory_.update(*in.fresh, T_world_camera, t_s, lost);
  }

 private:
  struct Files {
    fs::path image, depth, unseen, missing, dynamic;
  };

  Files files(int i) const {
    char name[32];
    std::snprintf(name, sizeof name, "%06d", i);
    const std::string n = name;
    // masked: the reference view's people, undistorted and grown (0: none), kept too, as
    // reading a snapshot's files for them costs as much as tracking it.
    return {cache_dir_ / (n + ".png"), cache_dir_ / (n + "_depth.tiff"),
            cache_dir_ / (n + "_unseen.png"), cache_dir_ / (n + ".missing"),
            cache_dir_ / (n + "_dynamic.png")};
  }

  void readCache(const Files& f, TrackerInput& in, cv::Mat& unseen) {
    memory_.clear();  // a resumed cache: what came before was not remembered
    in.image = cv::imread(f.image.string(), cv::IMREAD_UNCHANGED);
    in.depth = cv::imread(f.depth.string(), cv::IMREAD_UNCHANGED);
    if (fs::exists(f.unseen)) unseen = cv::imread(f.unseen.string(), cv::IMREAD_UNCHANGED);
    if (in.image.empty() || in.depth.type() != CV_32FC1 || in.depth.size() != in.image.size())
      throw std::runtime_error(f.depth.string() +
                               ": unreadable cache entry (delete the cache folder)");
  }

  void compute(int i, double t_s, GroundTruthSnapshot& s, const std::vector<cv::Mat>& people,
               TrackerInput& in, cv::Mat& unseen, Tally& tally) {
    if (s.snapshot.frames.empty()) s = reader_.read(i);
    if (!frontend_) frontend_ = std::make_unique<LightFieldFrontEnd>(geometry_, fo_);
    FrontEndInput fi;
    for (const Frame& f : s.snapshot.frames) fi.images.push_back(f.image);
    if (o_.input == Input::kLfslam) {
      fi.dynamic_probability = people;
      memory_.predictInputAt(t_s, fi);
    }
    in.fresh = std::make_unique<FrontEndOutput>(frontend_->process(fi));
    const FrontEndOutput& out = *in.fresh;
    tally.frontend_ms.push_back(out.timings.total());
    in.missing = out.conditions & kReferenceMissing;
    if (in.missing) return;
    in.image = o_.input == Input::kLfslam ? out.refocused : out.reference;
    in.depth = out.depth;
    if (o_.input == Input::kLfslam) unseen = out.unseen;
  }

  void writeCache(const Files& f, const TrackerInput& in, const cv::Mat& unseen) {
    if (in.missing) {
      std::ofstream(f.missing) << "reference missing\n";
      return;
    }
    // The image last, written under another name and renamed: its presence means the entry is
    // whole, so an interrupted run is resumed, not misread.
    if (!cv::imwrite(f.depth.string(), in.depth) ||
        (!unseen.empty() && !cv::imwrite(f.unseen.string(), unseen)))
      throw std::runtime_error(f.depth.string() + ": cannot write the cache");
    fs::path partial = f.image;
    partial.replace_extension(".part.png");
    if (!cv::imwrite(partial.string(), in.image))
      throw std::runtime_error(partial.string() + ": cannot write the cache");
    fs::rename(partial, f.image);
  }

  // masked: the reference's people, undistorted and grown; cached when there is a cache.
  cv::Mat maskedPeople(const std::vector<cv::Mat>& people, cv::Size size, const Files& f) {
    const size_t ref = static_cast<size_t>(geometry_.referenceView());
    cv::Mat dynamic = cv::Mat::zeros(size, CV_8UC1);
    if (ref < people.size() && !people[ref].empty()) {
      dynamic = people[ref].type() == CV_8UC1 ? people[ref] > 127 : people[ref] >= 0.7;
      cv::remap(dynamic, dynamic, mx_, my_, cv::INTER_NEAREST);
      cv::dilate(dynamic, dynamic, grow_);
    }
    if (!cache_dir_.empty()) {
      fs::path partial = f.dynamic;
      partial.replace_extension(".part_dyn.png");
      if (!cv::imwrite(partial.string(), dynamic))
        throw std::runtime_error(partial.string() + ": cannot write the cache");
      fs::rename(partial, f.dynamic);
    }
    return dynamic;
  }

  const Options& o_;
  const DatasetReader& reader_;
  ArrayGeometry geometry_;
  FrontEndOptions fo_;
  std::unique_ptr<LightFieldFrontEnd> frontend_;  // made on the first cache miss only
  // lfslam: as in lfslamd, the front-end remembers the static depth at the tracked poses.
  StaticDepthMemory memory_;
  std::unique_ptr<DnnSegmenter> dnn_;  // dnn; fused has its own inside the pipeline
  cv::Mat mx_, my_;
  const cv::Mat grow_;
  fs::path cache_dir_;
};

// fused: segmenter, front-end, tracker and memory as lfslamd holds them (its masks need the
// tracker's poses, so the tracker is the pipeline's).
void trackWithPipeline(const DatasetReader& reader, int n, Tally& tally,
                       TrajectoryWriter& trajectory, SnapshotPipeline& pipeline) {
  for (int i = 0; i < n; ++i) {
    const SnapshotResult r = pipeline.process(reader.read(i).snapshot);
    tally.frontend_ms.push_back(r.frontend.timings.total());
    if (!r.tracked) {
      ++tally.states["no reference"];
      continue;
    }
    tally.tracker_ms.push_back(r.tracking.ms);
    trajectory.record(i, reader.timestampNs(i) * 1e-9, r.tracking.T_world_camera,
                      toString(r.tracking.state), r.tracking.state == TrackingState::kLost,
                      r.tracking.loop_closed);
  }
}

// The other front-ends, into our tracker or the peer.
void trackOffline(const Options& o, const DatasetReader& reader, int n, Tally& tally,
                  TrajectoryWriter& trajectory, RgbdTracker* tracker, RgbdOdometryPeer* peer) {
  OfflineFrontEnd frontend(o, reader);
  for (int i = 0; i < n; ++i) {
    const double t_s = reader.timestampNs(i) * 1e-9;
    const TrackerInput in = frontend.next(i, t_s, tally);
    if (in.missing) {
      ++tally.states["no reference"];
      continue;
    }
    Eigen::Isometry3d T_world_camera;
    bool lost = false;
    if (tracker) {
      const TrackingResult t = tracker->track(in.image, in.depth, in.mask, t_s);
      tally.tracker_ms.push_back(t.ms);
      lost = t.state == TrackingState::kLost;
      T_world_camera = t.T_world_camera;
      trajectory.record(i, t_s, T_world_camera, toString(t.state), lost, t.loop_closed);
    } else {
      const RgbdOdometryPeerResult r = peer->track(in.image, in.depth, in.mask);
      tally.tracker_ms.push_back(r.ms);
      lost = r.lost;
      T_world_camera = r.T_world_camera;
      trajectory.record(i, t_s, T_world_camera, r.lost ? "lost" : "tracking", lost, false);
    }
    frontend.remember(in, T_world_camera, t_s, lost);
  }
}

void writeMapTrajectory(const std::string& path, const RgbdTracker& tracker,
                        const std::vector<double>& stamps) {
  const std::vector<Eigen::Isometry3d> poses = tracker.trajectory();
  if (poses.size() != stamps.size())
    throw std::runtime_error("the map trajectory has " + std::to_string(poses.size()) +
                             " poses for " + std::to_string(stamps.size()) + " snapshots");
  evaluation::Trajectory map_trajectory(poses.size());
  for (size_t k = 0; k < poses.size(); ++k)
    map_trajectory[k] = {stamps[k], poses[k].translation(),
                         Eigen::Quaterniond(poses[k].rotation())};
  evaluation::writeTum(path, map_trajectory);  // names the file where it fails
}

double medianOrZero(const std::vector<double>& v) { return v.empty() ? 0.0 : bench::median(v); }

void printSummary(const Options& o, int n, const Tally& tally, const RgbdTracker* tracker) {
  std::printf("lfslam-track: %d snapshots of %s, input %s, segmentation %s, tracker %s -> %s\n", n,
              o.dataset.c_str(), o.inputName().c_str(), o.segmentationName().c_str(),
              o.trackerName().c_str(), o.out.c_str());
  for (const auto& [state, count] : tally.states) std::printf("  %-12s %d\n", state.c_str(), count);
  std::printf("  ms median: front-end %.1f (%d snapshots from the cache), tracker %.1f\n",
              medianOrZero(tally.frontend_ms), tally.cached, medianOrZero(tally.tracker_ms));
  if (!tracker) return;
  const TrackerStats st = tracker->stats();
  std::printf("  %d keyframes; local BA: %d runs, %.1f ms each; loops: %d detected, %d closed\n",
              tracker->keyframeCount(), st.local_ba_runs,
              st.local_ba_runs ? st.local_ba_ms / st.local_ba_runs : 0.0, st.loops_detected,
              st.loops_closed);
}

void writeJsonSummary(const Options& o, int n, const Tally& tally, const RgbdTracker* tracker) {
  const TrackerStats st = tracker ? tracker->stats() : TrackerStats{};
  nlohmann::ordered_json j = {{"dataset", o.dataset},
                              {"input", o.inputName()},
                              {"tracker", o.trackerName()},
                              {"seed", o.seed},
                              {"snapshots", n},
                              {"tracked", tally.stamps.size()},
                              {"losses", tally.losses},
                              {"cached", tally.cached},
                              {"keyframes", tracker ? st.keyframes : 0},
                              {"loops_detected", st.loops_detected},
                              {"loops_closed", st.loops_closed},
                              {"frontend_ms_median", medianOrZero(tally.frontend_ms)},
                              {"tracker_ms_median", medianOrZero(tally.tracker_ms)},
                              {"states", tally.states},
                              {"loops_closed_at", tally.loop_snapshots},
                              {"not_tracking", nlohmann::ordered_json::array()}};
  for (const auto& [snapshot, state] : tally.off_tracking)
    j["not_tracking"].push_back({snapshot, state});
  std::ofstream file(o.summary);
  file << j.dump() << "\n";
  file.close();
  if (!file) throw std::runtime_error(o.summary + ": cannot write");
}

int run(const Options& o) {
  if (!fs::is_directory(o.dataset))
    throw std::runtime_error(o.dataset + ": no such dataset folder");
  const DatasetReader reader(o.dataset);
  const CameraModel& model = reader.calibration().camera(reader.reference());
  if (o.seed >= 0) cv::setRNGSeed(o.seed);
  std::unique_ptr<SnapshotPipeline> pipeline;
  std::unique_ptr<RgbdTracker> own_tracker;
  std::unique_ptr<RgbdOdometryPeer> peer;
  if (o.segmentation == People::kFused) {
    SnapshotPipelineOptions po;
    po.frontend.backend = o.backend;
    po.segmentation.kind = "fused";
    po.memory_options = OfflineFrontEnd::memoryOptions(o);
    pipeline = std::make_unique<SnapshotPipeline>(reader.calibration(), reader.reference(), po);
  } else if (o.tracker == TrackerKind::kFeatures) {
    own_tracker = std::make_unique<RgbdTracker>(model.cameraMatrix());
  } else {
    peer = std::make_unique<RgbdOdometryPeer>(model.cameraMatrix());
  }
  RgbdTracker* tracker = pipeline ? pipeline->tracker() : own_tracker.get();
  Tally tally;
  TrajectoryWriter trajectory(o, tally);
  const int n = o.limit > 0 ? std::min(o.limit, reader.size()) : reader.size();
  if (pipeline)
    trackWithPipeline(reader, n, tally, trajectory, *pipeline);
  else
    trackOffline(o, reader, n, tally, trajectory, tracker, peer.get());
  trajectory.close();
  if (!o.map_out.empty()) writeMapTrajectory(o.map_out, *tracker, tally.stamps);
  printSummary(o, n, tally, tracker);
  if (!o.summary.empty()) writeJsonSummary(o, n, tally, tracker);
  return 0;
}

}  // namespace
}  // namespace lfslam

int main(int argc, char** argv) {
  using namespace lfslam;
  auto app = makeCommandLine("lfslam-track", kDescription, kExitCodes);
  Options options;
  addOptions(*app, options);
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  try {
    checkCombination(options);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "lfslam-track: %s\n", e.what());
    return kExitUsage;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-track: %s\n", e.what());
    return 2;
  }
}
