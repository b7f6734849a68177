// SPDX-License-Identifier: GPL-3.0-or-later
// The DNN person segmenter: the converted model against MediaPipe's own masks on real photos,
// the simulator's people, batching, thresholds and dilation, and bad model files.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"
#include "pipeline/segmentation/segmenter_factory.h"

namespace lfslam {
namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(LFSLAM_TEST_DATA) + "/segmentation";

double iou(const cv::Mat& a, const cv::Mat& b) {
  const int uni = cv::countNonZero(a | b);
  return uni == 0 ? 1.0 : static_cast<double>(cv::countNonZero(a & b)) / uni;
}

// The setup step writes the model; without it nothing here can run, and that is a failure:
// tools/run-tests always runs tools/setup first.
void requireModel() {
  ASSERT_TRUE(fs::is_regular_file(defaultPersonModelPath()))
      << defaultPersonModelPath() << " is missing: run tools/setup (tools/model/fetch-model)";
}

// Mean mask IoU (threshold 0.5 on both) of `model` against MediaPipe's masks in `mask_dir` for
// the committed photos.
double fidelity(const std::string& model, cv::Size input, const fs::path& mask_dir) {
  const fs::path image_dir = fs::path(kData) / "fidelity";
  PersonNetwork network(model, input);
  double sum = 0;
  int count = 0;
  for (const auto& entry : fs::directory_iterator(image_dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".png" || name.find(".mask.") != std::string::npos) continue;
    const fs::path mask_file = mask_dir / (entry.path().stem().string() + ".mask.png");
    EXPECT_TRUE(fs::exists(mask_file)) << mask_file;
    const cv::Mat image = cv::imread(entry.path().string(), cv::IMREAD_COLOR);
    const cv::Mat reference = cv::imread(mask_file.string(), cv::IMREAD_GRAYSCALE);
    if (image.empty() || reference.size() != image.size()) {
      ADD_FAILURE() << "unreadable or misfit: " << entry.path() << ", " << mask_file;
      continue;
    }
    const cv::Mat ours = network.probability(image);
    const double score = iou(ours >= 0.5, reference >= 128);
    std::printf("  %-24s IoU %.4f (person share: ours %.3f, MediaPipe %.3f)\n", name.c_str(), score,
                cv::countNonZero(ours >= 0.5) / double(image.total()),
                cv::countNonZero(reference >= 128) / double(image.total()));
    sum += score;
    ++count;
  }
  EXPECT_GE(count, 3) << "too few reference images in " << image_dir;
  std::printf("  mean IoU %.4f over %d images\n", sum / std::max(count, 1), count);
  return count ? sum / count : 0.0;
}

// Reference masks from MediaPipe's runtime: the committed set, or fresh ones when the fidelity
// script (test_segmentation_fidelity.sh) regenerates them with the Python packages. The issue
// asks for 0.9; with MediaPipe's own resampling the conversion gives ~0.999.
fs::path referenceDir(const char* sub) {
  const char* env = std::getenv("LFSLAM_FIDELITY_DIR");
  fs::path dir = env ? fs::path(env) : fs::path(kData) / "fidelity";
  return sub ? dir / sub : dir;
}

TEST(DnnSegmenterFidelity, ConvertedModelMatchesMediapipeOnRealPhotos) {
  requireModel();
  EXPECT_GE(
      fidelity(personModelDir() + "/selfie_segmentation.onnx", {256, 256}, referenceDir(nullptr)),
      0.95);
}

TEST(DnnSegmenterFidelity, ConvertedLandscapeModelMatchesMediapipeOnRealPhotos) {
  requireModel();
  EXPECT_GE(fidelity(defaultPersonModelPath(), {256, 144}, referenceDir("landscape")), 0.95);
}

class DnnSegmenterOnTheSimulator : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Preset A's most crowded snapshot: one person, whole, a few metres from the array.
    const sim::Simulator simulator(sim::presetOptions("A"));
    int best = 0;
    for (int i = 0; i < simulator.snapshotCount(); i += 4)
      if (simulator.coverage(i) > simulator.coverage(best)) best = i;
    truth_ = new GroundTruthSnapshot(simulator.render(best));
  }
  static void TearDownTestSuite() {
    delete truth_;
    truth_ = nullptr;
  }
  static GroundTruthSnapshot* truth_;
};
GroundTruthSnapshot* DnnSegmenterOnTheSimulator::truth_ = nullptr;

TEST_F(DnnSegmenterOnTheSimulator, FindsTheSimulatedPeople) {
  requireModel();
  DnnSegmenterOptions o;
  DnnSegmenter segmenter(o);
  const std::vector<cv::Mat> p = segmenter.dynamicProbability(truth_->snapshot);
  ASSERT_EQ(p.size(), truth_->masks.size());
  long inter = 0, uni = 0;
  for (size_t k = 0; k < p.size(); ++k) {
    ASSERT_EQ(p[k].type(), CV_32FC1);
    ASSERT_EQ(p[k].size(), truth_->masks[k].size());
    const cv::Mat found = p[k] >= 0.7, person = truth_->masks[k] > 127;
    std::printf("  view %zu: IoU %.3f\n", k, iou(found, person));
    inter += cv::countNonZero(found & person);
    uni += cv::countNonZero(found | person);
  }
  // bench_segmentation measures 0.87 on this preset's crowded snapshots.
  EXPECT_GT(static_cast<double>(inter) / uni, 0.7) << "IoU against the simulator's masks";
}

TEST_F(DnnSegmenterOnTheSimulator, BatchGivesTheSameAsOneByOne) {
  requireModel();
  DnnSegmenterOptions o;
  o.batch = true;
  DnnSegmenter batched(o);
  o.batch = false;
  DnnSegmenter single(o);
  const std::vector<cv::Mat> a = batched.dynamicProbability(truth_->snapshot);
  const std::vector<cv::Mat> b = single.dynamicProbability(truth_->snapshot);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(batched.lastStats().network_inputs, single.lastStats().network_inputs);
  int dynamic = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    dynamic += cv::countNonZero(a[k] >= 0.7);
    EXPECT_LT(cv::norm(a[k], b[k], cv::NORM_INF), 1e-4) << "view " << k;
  }
  EXPECT_GT(dynamic, 1000) << "the person is there: the comparison means something";
}

TEST_F(DnnSegmenterOnTheSimulator, ThresholdAndDilationMakeTheStaticMasks) {
  requireModel();
  SegmentationOptions o;
  o.kind = "dnn";
  std::unique_ptr<Segmenter> segmenter = makeSegmenter(o);
  EXPECT_EQ(segmenter->name().rfind("dnn (", 0), 0u) << segmenter->name();
  EXPECT_NE(segmenter->name().find(".onnx)"), std::string::npos) << "names its model";
  const std::vector<cv::Mat> p = segmenter->dynamicProbability(truth_->snapshot);
  const size_t k = static_cast<size_t>(truth_->snapshot.frames.size() / 2);
  const cv::Size size = p[k].size();
  o.threshold = 0.7;
  o.dilation_px = 0;
  const cv::Mat plain = staticMask(p[k], size, o);
  EXPECT_EQ(cv::countNonZero(~plain), cv::countNonZero(p[k] >= 0.7));
  o.threshold = 0.2;
  const cv::Mat low = staticMask(p[k], size, o);
  EXPECT_GE(cv::countNonZero(~low), cv::countNonZero(~plain)) << "a lower threshold: more dynamic";
  o.threshold = 0.7;
  o.dilation_px = 5;
  const cv::Mat grown = staticMask(p[k], size, o);
  EXPECT_GT(cv::countNonZero(~grown), cv::countNonZero(~plain));
  // What dilation adds lies within dilation_px of the network's own dynamic pixels.
  cv::Mat near_plain;
  cv::dilate(~plain, near_plain,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * 5 + 3, 2 * 5 + 3)));
  EXPECT_EQ(cv::countNonZero(~grown & ~near_plain), 0) << "dilation grows only around people";
  EXPECT_EQ(cv::countNonZero(~plain & grown), 0) << "no dynamic pixel becomes static";
}

TEST(DnnSegmenter, MissingFramesAndMonoImages) {
  requireModel();
  DnnSegmenterOptions o;
  DnnSegmenter segmenter(o);
  const cv::Mat photo = cv::imread(kData + "/fidelity/messi5.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(photo.empty());
  cv::Mat mono;
  cv::cvtColor(photo, mono, cv::COLOR_BGR2GRAY);
  const std::vector<cv::Mat> p = segmenter.probabilities({photo, cv::Mat(), mono});
  ASSERT_EQ(p.size(), 3u);
  EXPECT_TRUE(p[1].empty()) << "a missing frame has no map";
  ASSERT_EQ(p[0].size(), photo.size());
  ASSERT_EQ(p[2].size(), photo.size());
  // The network was trained on colour: mono costs some accuracy (0.79 IoU here), not the person.
  EXPECT_GT(iou(p[0] >= 0.5, p[2] >= 0.5), 0.6) << "the person is found in the mono image too";
  EXPECT_TRUE(segmenter.probabilities({}).empty());
}

TEST(DnnSegmenter, DetectorFindsPedestriansAndCropsAddThem) {
  requireModel();
  // A frame of OpenCV's vtest.avi: pedestrians far from the camera.
  const cv::Mat frame = cv::imread(kData + "/fidelity/vtest_f000.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty());
  DnnSegmenterOptions o;
  o.detector = "hog";
  o.detector_scale = 1.0;
  DnnSegmenter with_detector(o);
  const std::vector<cv::Rect> people = with_detector.detectPeople(frame);
  EXPECT_GE(people.size(), 1u);
  const cv::Mat both = with_detector.probabilities({frame})[0];
  o.detector = "none";
  DnnSegmenter full_frame_only(o);
  const cv::Mat whole = full_frame_only.probabilities({frame})[0];
  EXPECT_GE(with_detector.lastStats().network_inputs, 2);
  cv::Mat more;
  cv::compare(both, whole, more, cv::CMP_GE);
  EXPECT_EQ(cv::countNonZero(more), static_cast<int>(frame.total()))
      << "crops are merged by maximum";
  EXPECT_GT(cv::countNonZero(both >= 0.7), cv::countNonZero(whole >= 0.7));
}

TEST(DnnSegmenter, BadModelFilesFailAtStartWithTheirName) {
  auto message = [](const std::string& model) -> std::string {
    DnnSegmenterOptions o;
    o.model = model;
    try {
      DnnSegmenter s(o);
    } catch (const SegmentationError& e) {
      return e.what();
    }
    return "no error";
  };
  const std::string missing = message("/nonexistent/model.onnx");
  EXPECT_NE(missing.find("/nonexistent/model.onnx"), std::string::npos) << missing;
  EXPECT_NE(missing.find("no such file"), std::string::npos) << missing;

  const fs::path garbage = fs::temp_directory_path() / "lfslam_garbage_model.onnx";
  std::ofstream(garbage) << "this is not a protobuf";
  const std::string not_onnx = message(garbage.string());
  EXPECT_NE(not_onnx.find(garbage.string()), std::string::npos) << not_onnx;
  EXPECT_NE(not_onnx.find("not an ONNX model"), std::string::npos) << not_onnx;
  fs::remove(garbage);

  const std::string three = message(kData + "/identity_3ch.onnx");
  EXPECT_NE(three.find("identity_3ch.onnx"), std::string::npos) << three;
  EXPECT_NE(three.find("N x 1 x H x W"), std::string::npos) << three;

  const std::string logits = message(kData + "/logits_out_of_range.onnx");
  EXPECT_NE(logits.find("not probabilities"), std::string::npos) << logits;

  {
    DnnSegmenterOptions o;
    o.network_height = 256;  // the landscape model with the square model's size
    try {
      DnnSegmenter s(o);
      ADD_FAILURE() << "a wrong input size must fail at start";
    } catch (const SegmentationError& e) {
      EXPECT_NE(std::string(e.what()).find("network_width/network_height"), std::string::npos)
          << e.what();
    }
  }

  const std::string folder = message(kData);
  EXPECT_NE(folder.find("no such file"), std::string::npos) << folder;
}

TEST(DnnSegmenter, RejectsOptionsOutOfRange) {
  requireModel();
  DnnSegmenterOptions o;
  o.detector = "yolo";
  EXPECT_THROW(DnnSegmenter{o}, std::invalid_argument);
  o = {};
  o.full_frame = false;
  o.detector = "none";
  EXPECT_THROW(DnnSegmenter{o}, std::invalid_argument);
  o = {};
  o.network_width = 100;
  EXPECT_THROW(DnnSegmenter{o}, SegmentationError) << "not a multiple of 16";
}

}  // namespace
}  // namespace lfslam
