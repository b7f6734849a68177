// SPDX-License-Identifier: GPL-3.0-or-later
// Dataset folders: what the simulator writes must read back as it was, byte for byte where the
// format is lossless, and bad folders must be rejected with the file and the reason.
#include "pipeline/dataset/dataset.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>
#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/dataset/contact_sheet.h"
#include "test/support/small_preset.h"

namespace lfslam {
namespace {

namespace fs = std::filesystem;

// A small, quick simulation: a quarter of the pixels, coarse textures, preset C's people.
sim::SimulatorOptions smallOptions() { return test_env::smallPreset("C", 360, 270, 445, 0.01); }

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() / ("lfslam-" + name + "-" + std::to_string(getpid()))) {
    fs::remove_all(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeDataset(const sim::Simulator& sim, const fs::path& dir, const std::vector<int>& frames) {
  DatasetWriter writer(dir, sim.calibration(), sim.referenceCamera(), "test");
  for (int i : frames) writer.write(sim.render(i));
  writer.finish();
}

template <typename F>
void expectDatasetError(F f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no DatasetError";
  } catch (const DatasetError& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(Dataset, ReadsBackWhatWasWritten) {
  const sim::Simulator sim(smallOptions());
  TempDir dir("roundtrip");
  const std::vector<int> frames{60, 70, 80};
  writeDataset(sim, dir.path(), frames);
  const DatasetReader reader(dir.path());
  ASSERT_EQ(reader.size(), 3);
  EXPECT_EQ(reader.reference(), sim.referenceCamera());
  EXPECT_EQ(reader.calibration().toKalibrYaml(), sim.calibration().toKalibrYaml());
  ASSERT_TRUE(reader.hasPoses());
  for (int n = 0; n < 3; ++n) {
    const GroundTruthSnapshot want = sim.render(frames[static_cast<size_t>(n)]);
    const GroundTruthSnapshot got = reader.read(n);
    EXPECT_EQ(got.snapshot.trigger_time_ns, want.snapshot.trigger_time_ns);
    for (size_t k = 0; k < want.depth.size(); ++k) {
      EXPECT_EQ(cv::norm(got.snapshot.frames[k].image, want.snapshot.frames[k].image, cv::NORM_INF),
                0);
      EXPECT_EQ(cv::norm(got.masks[k], want.masks[k], cv::NORM_INF), 0);
      // 16-bit depth in 1/5000 m: half a step of rounding, for depths the format can hold.
      const cv::Mat holdable = want.depth[k] < 65535 / kDepthScale;
      cv::Mat err;
      cv::absdiff(got.depth[k], want.depth[k], err);
      double worst = 0;
      cv::minMaxLoc(err, nullptr, &worst, nullptr, nullptr, holdable);
      EXPECT_LE(worst, 0.5 / kDepthScale + 1e-6);
    }
    EXPECT_EQ(cv::norm(got.background, want.background, cv::NORM_INF), 0);
    EXPECT_LT((got.T_world_ref.translation() - want.T_world_ref.translation()).norm(), 1e-8);
    EXPECT_LT(
        Eigen::AngleAxisd(got.T_world_ref.linear().transpose() * want.T_world_ref.linear()).angle(),
        1e-8);
    EXPECT_NEAR(got.coverage, want.coverage, 1e-12);
  }
}

TEST(Dataset, UsesTheLightFieldAuthorsLayout) {
  const sim::Simulator sim(smallOptions());
  TempDir dir("layout");
  writeDataset(sim, dir.path(), {5});
  const int64_t ns = sim.timestampNs(5);
  EXPECT_EQ(nanosecondStem(ns).size(), 19u);
  for (int k = 0; k < sim.calibration().size(); ++k) {
    const std::string cam = "cam" + std::to_string(k);
    EXPECT_TRUE(fs::exists(dir.path() / cam / (nanosecondStem(ns) + ".png"))) << cam;
    EXPECT_TRUE(fs::exists(dir.path() / "segmasks" / cam / (secondsString(ns) + ".bmp"))) << cam;
    EXPECT_TRUE(fs::exists(dir.path() / "depth" / cam / (nanosecondStem(ns) + ".png"))) << cam;
  }
  std::ifstream gt(dir.path() / "groundtruth.txt");
  std::string line;
  std::getline(gt, line);
  EXPECT_EQ(line[0], '#');
  std::getline(gt, line);
  std::istringstream fields(line);
  std::vector<std::string> parts;
  for (std::string f; fields >> f;) parts.push_back(f);
  ASSERT_EQ(parts.size(), 8u) << line;
  EXPECT_EQ(parseSeconds(parts[0]), ns);
}

TEST(Dataset, SameSimulationWritesIdenticalBytes) {
  const sim::Simulator a(smallOptions()), b(smallOptions());
  TempDir da("bytes-a"), db("bytes-b");
  writeDataset(a, da.path(), {40, 41});
  writeDataset(b, db.path(), {40, 41});
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(da.path())) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), da.path());
    ASSERT_TRUE(fs::exists(db.path() / rel)) << rel;
    EXPECT_EQ(fileBytes(e.path()), fileBytes(db.path() / rel)) << rel;
    ++files;
  }
  // 5 cameras x (image, mask, depth) x 2 snapshots + 2 x 2 backgrounds + 4 text files.
  EXPECT_EQ(files, 5 * 3 * 2 + 4 + 4);
}

TEST(Dataset, RejectsBrokenFoldersNamingTheFile) {
  const sim::Simulator sim(smallOptions());
  TempDir dir("broken");
  expectDatasetError([&] { DatasetReader r(dir.path()); }, {dir.path().string(), "not a folder"});
  writeDataset(sim, dir.path(), {1, 2});
  // A missing image of one camera.
  const fs::path missing = dir.path() / "cam3" / (nanosecondStem(sim.timestampNs(2)) + ".png");
  fs::remove(missing);
  const DatasetReader reader(dir.path());
  EXPECT_NO_THROW(reader.read(0));
  expectDatasetError([&] { reader.read(1); }, {missing.string(), "missing"});
  expectDatasetError([&] { reader.read(5); }, {"snapshot 5"});
  // A corrupt image.
  const fs::path corrupt = dir.path() / "cam1" / (nanosecondStem(sim.timestampNs(1)) + ".png");
  std::ofstream(corrupt) << "not a png";
  expectDatasetError([&] { reader.read(0); }, {corrupt.string(), "cannot decode"});
  // A malformed ground-truth line.
  std::ofstream(dir.path() / "groundtruth.txt", std::ios::app) << "1.5 0 0\n";
  expectDatasetError([&] { DatasetReader r(dir.path()); }, {"groundtruth.txt", "line 4"});
  // No calibration.
  fs::remove(dir.path() / "camchain.yaml");
  expectDatasetError([&] { DatasetReader r(dir.path()); }, {"camchain.yaml"});
}

TEST(Dataset, TimeStrings) {
  EXPECT_EQ(secondsString(1700000000123456789), "1700000000.123456789");
  EXPECT_EQ(secondsString(5), "0.000000005");
  EXPECT_EQ(parseSeconds("1700000000.123456789"), 1700000000123456789);
  EXPECT_EQ(parseSeconds("12.5"), 12500000000);
  EXPECT_EQ(parseSeconds("7"), 7000000000);
  EXPECT_THROW(parseSeconds("1.2.3"), std::invalid_argument);
  EXPECT_THROW(parseSeconds("abc"), std::invalid_argument);
  EXPECT_THROW(parseSeconds("1.1234567891"), std::invalid_argument);
  EXPECT_EQ(nanosecondStem(42), "0000000000000000042");
}

TEST(ContactSheet, ShowsEveryViewMaskDepthAndTheBackground) {
  const sim::Simulator sim(smallOptions());
  const GroundTruthSnapshot gt = sim.render(70);
  ContactSheetOptions opt;
  opt.scale = 0.5;
  const cv::Mat sheet = contactSheet(gt, "test", opt);
  const cv::Size tile(180, 135);
  ASSERT_EQ(sheet.cols, 5 * tile.width);
  ASSERT_EQ(sheet.rows, 36 + 4 * tile.height);
  // The view tiles hold the views (below the label strip of each tile).
  for (int k = 0; k < 5; ++k) {
    cv::Mat small;
    cv::resize(gt.snapshot.frames[static_cast<size_t>(k)].image, small, tile, 0, 0, cv::INTER_AREA);
    const cv::Rect below_label(0, 30, tile.width, tile.height - 30);
    const cv::Mat shown = sheet(cv::Rect(k * tile.width, 36, tile.width, tile.height))(below_label);
    EXPECT_LT(cv::norm(shown, small(below_label), cv::NORM_L1) / shown.total(), 1.0) << "cam" << k;
  }
  // The mask row tints people red: more red where the reference view has people.
  const cv::Mat mask_tile =
      sheet(cv::Rect(2 * tile.width, 36 + tile.height, tile.width, tile.height));
  cv::Mat small_mask;
  cv::resize(gt.masks[2], small_mask, tile, 0, 0, cv::INTER_NEAREST);
  std::vector<cv::Mat> ch;
  cv::split(mask_tile, ch);
  const cv::Mat redness = ch[2] - ch[1];
  EXPECT_GT(cv::mean(redness, small_mask)[0], cv::mean(redness, small_mask == 0)[0] + 40);
}

}  // namespace
}  // namespace lfslam
