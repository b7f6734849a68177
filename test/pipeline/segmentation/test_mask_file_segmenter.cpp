// SPDX-License-Identifier: GPL-3.0-or-later
// The mask-file segmenter on a simulated dataset: it must serve exactly the segmasks/ files by
// time stamp, and refuse (never guess "all static") times, cameras and files it cannot serve.
#include "pipeline/segmentation/mask_files/mask_file_segmenter.h"

#include <fstream>

#include <gtest/gtest.h>
#include <unistd.h>
#include <opencv2/imgcodecs.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/dataset/dataset.h"
#include "test/support/small_preset.h"

namespace lfslam {
namespace {

namespace fs = std::filesystem;

// Frames 60 and 70 of preset C have people in the views; a quarter of the pixels for speed.
const std::vector<int> kFrames{60, 70};

sim::SimulatorOptions smallOptions() { return test_env::smallPreset("C", 360, 270, 445, 0.01); }

template <typename E, typename F>
void expectError(F f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "nothing thrown";
  } catch (const E& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << "\nlacks: " << p;
  }
}

fs::path maskFile(const fs::path& dir, int camera, int64_t ns) {
  return dir / "segmasks" / ("cam" + std::to_string(camera)) / (secondsString(ns) + ".bmp");
}

// One simulated dataset for all tests; tests that break it work on a copy.
class MaskFileSegmenterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ =
        new fs::path(fs::temp_directory_path() / ("lfslam-maskseg-" + std::to_string(getpid())));
    fs::remove_all(*root_);
    const sim::Simulator sim(smallOptions());
    DatasetWriter writer(*root_ / "dataset", sim.calibration(), sim.referenceCamera(), "test");
    for (int i : kFrames) writer.write(sim.render(i));
    writer.finish();
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path dataset() { return *root_ / "dataset"; }
  static fs::path copyOfDataset(const std::string& name) {
    const fs::path to = *root_ / name;
    fs::copy(dataset(), to, fs::copy_options::recursive);
    return to;
  }

  static fs::path* root_;
};
fs::path* MaskFileSegmenterTest::root_ = nullptr;

TEST_F(MaskFileSegmenterTest, ServesTheMaskFilesOfTheSnapshotsTime) {
  const DatasetReader reader(dataset());
  MaskFileSegmenter seg(dataset());
  EXPECT_EQ(seg.name(), "mask_files");
  ASSERT_EQ(seg.cameras(), reader.calibration().size());
  ASSERT_EQ(seg.timestampsNs(),
            (std::vector<int64_t>{reader.timestampNs(0), reader.timestampNs(1)}));
  SegmentationOptions opt;  // threshold 0.7, no dilation: the static mask is the inverse
  opt.dilation_px = 0;
  int with_people = 0;
  // Newest first: the lookup is by time, not by call order.
  for (int n : {1, 0}) {
    const GroundTruthSnapshot gt = reader.read(n);
    const std::vector<cv::Mat> p = seg.dynamicProbability(gt.snapshot);
    ASSERT_EQ(p.size(), gt.snapshot.frames.size());
    for (int k = 0; k < seg.cameras(); ++k) {
      const cv::Mat& got = p[static_cast<size_t>(k)];
      const cv::Mat file =
          cv::imread(maskFile(dataset(), k, reader.timestampNs(n)).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_EQ(got.type(), CV_8UC1);
      ASSERT_EQ(got.size(), file.size());
      EXPECT_EQ(cv::norm(got, file, cv::NORM_INF), 0) << "snapshot " << n << " cam" << k;
      if (cv::countNonZero(got) > 0) ++with_people;
      cv::Mat inverse;
      cv::bitwise_not(file, inverse);
      const cv::Mat s =
          staticMask(got, gt.snapshot.frames[static_cast<size_t>(k)].image.size(), opt);
      EXPECT_EQ(cv::norm(s, inverse, cv::NORM_INF), 0) << "snapshot " << n << " cam" << k;
    }
  }
  EXPECT_GT(with_people, 0) << "the test dataset must have people, or equality proves little";
}

TEST_F(MaskFileSegmenterTest, ATimeWithoutMasksThrowsNamingTheTime) {
  const DatasetReader reader(dataset());
  MaskFileSegmenter seg(dataset());
  Snapshot s = reader.read(0).snapshot;
  s.trigger_time_ns += 1;  // exact ns: the nearest mask is not good enough
  expectError<SegmentationError>(
      [&] { seg.dynamicProbability(s); },
      {(dataset() / "segmasks").string(), secondsString(s.trigger_time_ns), "camera 0"});
  // A camera beyond the folder's.
  Snapshot extra = reader.read(0).snapshot;
  extra.frames.push_back(extra.frames[0]);
  extra.frames.back().camera = seg.cameras();
  expectError<SegmentationError>([&] { seg.dynamicProbability(extra); },
                                 {"camera " + std::to_string(seg.cameras())});
}

TEST_F(MaskFileSegmenterTest, AFolderWithoutMasksThrowsAtConstruction) {
  const fs::path dir = copyOfDataset("no-segmasks");
  fs::remove_all(dir / "segmasks");
  expectError<DatasetError>([&] { MaskFileSegmenter s(dir); },
                            {dir.string(), "segmasks", "missing"});
  expectError<DatasetError>([&] { MaskFileSegmenter s(dir / "nothing"); },
                            {(dir / "nothing").string(), "not a folder"});
}

TEST_F(MaskFileSegmenterTest, IncompleteMaskFoldersThrowAtConstruction) {
  const fs::path dir = copyOfDataset("incomplete");
  const int64_t t1 = DatasetReader(dir).timestampNs(1);
  // One mask of one camera missing: found while indexing, not when that snapshot comes.
  fs::remove(maskFile(dir, 3, t1));
  expectError<DatasetError>([&] { MaskFileSegmenter s(dir); },
                            {(dir / "segmasks" / "cam3").string(), secondsString(t1)});
  // A whole camera missing.
  fs::remove_all(dir / "segmasks" / "cam3");
  expectError<DatasetError>([&] { MaskFileSegmenter s(dir); },
                            {(dir / "segmasks" / "cam3").string(), "missing"});
  // A file name that is not a time.
  fs::copy(dataset() / "segmasks" / "cam3", dir / "segmasks" / "cam3");
  const fs::path bad = dir / "segmasks" / "cam1" / "mask.bmp";
  fs::copy_file(maskFile(dir, 1, t1), bad);
  expectError<DatasetError>([&] { MaskFileSegmenter s(dir); }, {bad.string(), "time stamps"});
  fs::remove(bad);
  EXPECT_NO_THROW(MaskFileSegmenter s(dir));
}

TEST_F(MaskFileSegmenterTest, AWrongSizeMaskThrowsNamingTheFileAndBothSizes) {
  const fs::path dir = copyOfDataset("wrong-size");
  const DatasetReader reader(dir);
  MaskFileSegmenter seg(dir);
  // DatasetReader decodes masks too: take the snapshots before breaking the file.
  const Snapshot s0 = reader.read(0).snapshot, s1 = reader.read(1).snapshot;
  // Replaced after construction: files are read when asked for, and checked then.
  const fs::path file = maskFile(dir, 2, reader.timestampNs(1));
  ASSERT_TRUE(cv::imwrite(file.string(), cv::Mat(10, 12, CV_8UC1, cv::Scalar(255))));
  EXPECT_NO_THROW(seg.dynamicProbability(s0));
  expectError<SegmentationError>([&] { seg.dynamicProbability(s1); },
                                 {file.string(), "12x10", "360x270"});
  std::ofstream(file) << "not a bmp";
  expectError<SegmentationError>([&] { seg.dynamicProbability(s1); }, {file.string(), "decode"});
}

TEST_F(MaskFileSegmenterTest, AMissingFrameGivesAnEmptyMap) {
  const DatasetReader reader(dataset());
  MaskFileSegmenter seg(dataset());
  Snapshot s = reader.read(1).snapshot;
  s.frames[1].image = cv::Mat();
  s.frames[1].problem = FrameProblem::kMissing;
  const std::vector<cv::Mat> p = seg.dynamicProbability(s);
  ASSERT_EQ(p.size(), s.frames.size());
  for (size_t k = 0; k < p.size(); ++k) EXPECT_EQ(p[k].empty(), k == 1) << "cam" << k;
  // A snapshot whose frames are all missing needs no masks, even at a time without them.
  for (Frame& f : s.frames) f.image = cv::Mat();
  s.trigger_time_ns += 1;
  const std::vector<cv::Mat> none = seg.dynamicProbability(s);
  ASSERT_EQ(none.size(), s.frames.size());
  for (const cv::Mat& m : none) EXPECT_TRUE(m.empty());
}

}  // namespace
}  // namespace lfslam
