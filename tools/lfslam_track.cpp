// lfslam-track: the tracker on a dataset folder (docs/dataset.md), offline, under one of three
// front-ends, writing the trajectory as a TUM file for lfslam-eval.
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "drivers/dataset/dataset.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/tracking/rgbd_tracker.h"
#include "tools/bench/bench_util.h"

namespace {

constexpr const char* kUsage = R"(usage:
  lfslam-track --dataset DIR --out TRAJECTORY.txt [--input lfslam|raw|masked]
               [--segmentation files|dnn] [--backend cpu|opencl] [--snapshots N]

Runs the RGB-D tracker over a dataset folder and writes the reference camera's poses (camera to
world, the world being the first snapshot's camera) in TUM format: t tx ty tz qx qy qz qw.
  --input lfslam  the see-through image of the static background and its depth (default)
          raw     the reference image and a multi-view depth that ignores the people
          masked  raw, with no features on the people (masks grown by 31 x 31, as DynaSLAM)
  --segmentation  where the people come from: the dataset's segmasks/ (files, default) or the
                  person network (dnn)
Prints the tracking states and the time per snapshot; compare with the dataset's ground truth:
  lfslam-eval --gt DIR/groundtruth.txt --est TRAJECTORY.txt
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace lfslam;
  std::string dataset, out, input = "lfslam", segmentation = "files", backend = "cpu";
  int limit = -1;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "-h" || a == "--help") {
        std::printf("%s", kUsage);
        return 0;
      }
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      const std::string v = argv[++i];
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
        limit = std::stoi(v);
      else
        throw UsageError("unknown option " + a);
    }
    if (dataset.empty() || out.empty()) throw UsageError("--dataset and --out are required");
    if (input != "lfslam" && input != "raw" && input != "masked")
      throw UsageError("--input must be lfslam, raw or masked");
    if (segmentation != "files" && segmentation != "dnn")
      throw UsageError("--segmentation must be files or dnn");
    if (backend != "cpu" && backend != "opencl")
      throw UsageError("--backend must be cpu or opencl");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-track: %s\n%s", e.what(), kUsage);
    return 2;
  }
  try {
    const DatasetReader reader(dataset);
    const ArrayGeometry geometry(reader.calibration(), reader.reference());
    FrontEndOptions fo;
    fo.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
    fo.completion.enabled = segmentation == "dnn";
    LightFieldFrontEnd frontend(geometry, fo);
    std::unique_ptr<DnnSegmenter> dnn;
    if (segmentation == "dnn") dnn = std::make_unique<DnnSegmenter>(DnnSegmenterOptions{});
    const CameraModel& model = reader.calibration().camera(reader.reference());
    RgbdTracker tracker(model.cameraMatrix());
    cv::Mat mx, my;
    model.undistortMaps(model.cameraMatrix(), model.resolution, mx, my);
    const cv::Mat grow = cv::getStructuringElement(cv::MORPH_RECT, {31, 31});
    std::ofstream trajectory(out);
    if (!trajectory) throw std::runtime_error(out + ": cannot write");
    trajectory << "# lfslam-track " << dataset << " --input " << input << " --segmentation "
               << segmentation << "\n# t tx ty tz qx qy qz qw\n"
               << std::fixed << std::setprecision(9);
    const int n = limit > 0 ? std::min(limit, reader.size()) : reader.size();
    std::map<std::string, int> states;
    std::vector<double> frontend_ms, tracker_ms;
    for (int i = 0; i < n; ++i) {
      const GroundTruthSnapshot s = reader.read(i);
      FrontEndInput in;
      for (const Frame& f : s.snapshot.frames) in.images.push_back(f.image);
      const std::vector<cv::Mat> people =
          dnn ? dnn->dynamicProbability(s.snapshot) : s.masks;  // files: empty without segmasks/
      if (input == "lfslam") in.dynamic_probability = people;
      const FrontEndOutput o = frontend.process(in);
      frontend_ms.push_back(o.timings.total());
      if (o.conditions & kReferenceMissing) {
        ++states["no reference"];
        continue;
      }
      cv::Mat image = input == "lfslam" ? o.refocused : o.reference, mask;
      if (input == "lfslam" && !o.unseen.empty()) mask = ~o.unseen;
      const size_t ref = static_cast<size_t>(geometry.referenceView());
      if (input == "masked" && ref < people.size() && !people[ref].empty()) {
        cv::Mat dynamic = people[ref].type() == CV_8UC1 ? people[ref] > 127 : people[ref] >= 0.7;
        cv::remap(dynamic, dynamic, mx, my, cv::INTER_NEAREST);
        cv::dilate(dynamic, dynamic, grow);
        mask = ~dynamic;
      }
      const TrackingResult t = tracker.track(image, o.depth, mask, reader.timestampNs(i) * 1e-9);
      tracker_ms.push_back(t.ms);
      ++states[toString(t.state)];
      const Eigen::Quaterniond q(t.T_world_camera.rotation());
      const Eigen::Vector3d p = t.T_world_camera.translation();
      trajectory << reader.timestampNs(i) * 1e-9 << ' ' << p.x() << ' ' << p.y() << ' ' << p.z()
                 << ' ' << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
    }
    std::printf("lfslam-track: %d snapshots of %s, input %s, segmentation %s -> %s\n", n,
                dataset.c_str(), input.c_str(), segmentation.c_str(), out.c_str());
    for (const auto& [state, count] : states) std::printf("  %-12s %d\n", state.c_str(), count);
    std::printf("  ms median: front-end %.1f, tracker %.1f; %d keyframes\n",
                bench::median(frontend_ms), bench::median(tracker_ms), tracker.keyframeCount());
    const TrackerStats st = tracker.stats();
    std::printf("  local BA: %d runs, %.1f ms each; loops: %d detected, %d closed\n",
                st.local_ba_runs, st.local_ba_runs ? st.local_ba_ms / st.local_ba_runs : 0.0,
                st.loops_detected, st.loops_closed);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfslam-track: %s\n", e.what());
    return 2;
  }
  return 0;
}
