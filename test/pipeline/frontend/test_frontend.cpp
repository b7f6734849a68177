// SPDX-License-Identifier: GPL-3.0-or-later
// The light-field front-end end to end: on the simulator (people in front of a textured room)
// the see-through image recovers the background behind them and the static depth is right;
// OpenCL and CPU agree; degenerate snapshots give conditions, not crashes.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "drivers/sim/simulator.h"
#include "pipeline/depth/dense_matcher.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "test/support/opencl_test_env.h"

namespace lfslam {
namespace {

// A quarter-size array (360x270, same field of view) keeps the test quick.
sim::SimulatorOptions smallPreset(const std::string& preset) {
  sim::SimulatorOptions o = sim::presetOptions(preset);
  o.array.width = 360;
  o.array.height = 270;
  o.array.fx = o.array.fy = 445;
  o.room.texel = 0.008;
  return o;
}

FrontEndOptions smallOptions(ComputeBackend backend) {
  FrontEndOptions o;
  o.backend = backend;
  o.depth.disp_max = 80;  // S = 445 * 0.165 = 73 px m: 0.9 m and farther
  return o;
}

struct Scene {
  GroundTruthSnapshot truth;
  FrontEndInput input;
  cv::Mat background, background_depth, dynamic;  // reference, pinhole geometry
};

// Renders snapshot `index` and brings the reference's ground truth into the pinhole geometry.
Scene render(const sim::Simulator& simulator, const ArrayGeometry& geometry, int index) {
  Scene s;
  s.truth = simulator.render(index);
  for (const Frame& f : s.truth.snapshot.frames) s.input.images.push_back(f.image);
  s.input.dynamic_probability = s.truth.masks;
  cv::Mat mx, my;
  geometry.undistortMaps(geometry.referenceView(), mx, my);
  cv::remap(s.truth.background, s.background, mx, my, cv::INTER_LINEAR);
  cv::remap(s.truth.background_depth, s.background_depth, mx, my, cv::INTER_NEAREST);
  cv::remap(s.truth.masks[static_cast<size_t>(s.truth.reference)], s.dynamic, mx, my,
            cv::INTER_NEAREST);
  return s;
}

// PSNR of `a` against `b` over `mask`, all channels.
double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  diff.convertTo(diff, CV_32F);
  diff = diff.mul(diff);
  const cv::Scalar per_channel = cv::mean(diff, mask);
  double mse = 0;
  for (int c = 0; c < a.channels(); ++c) mse += per_channel[c] / a.channels();
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

int findCrowdedSnapshot(const sim::Simulator& simulator) {
  int best = 0;
  double best_cov = -1;
  for (int i = 0; i < simulator.snapshotCount(); i += 5) {
    const double c = simulator.coverage(i);
    if (c > best_cov) best_cov = c, best = i;
  }
  return best;
}

TEST(FrontEnd, PeopleDisappearAndTheirBackgroundGetsItsDepth) {
  const sim::Simulator simulator(smallPreset("C"));
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  const int index = findCrowdedSnapshot(simulator);
  const Scene scene = render(simulator, geometry, index);
  ASSERT_GT(cv::countNonZero(scene.dynamic), scene.dynamic.total() / 10) << "a crowded snapshot";

  LightFieldFrontEnd see_through(geometry, smallOptions(ComputeBackend::kCpu));
  const FrontEndOutput out = see_through.process(scene.input);
  EXPECT_FALSE(out.conditions & kReferenceMissing);
  EXPECT_GT(out.support.from_other_views, 0) << "support points behind the people";

  // Inside the people, over the pixels some view sees: the background comes back.
  cv::Mat seen = scene.dynamic & ~out.unseen;
  const double recovered = double(cv::countNonZero(seen)) / cv::countNonZero(scene.dynamic);
  const double psnr_see_through = psnr(out.refocused, scene.background, seen);

  FrontEndOptions plane_options = smallOptions(ComputeBackend::kCpu);
  plane_options.refocus = RefocusMode::kFocalPlane;
  plane_options.focal_depth_m = 4.0;
  LightFieldFrontEnd focal_plane(geometry, plane_options);
  const double psnr_plane =
      psnr(focal_plane.process(scene.input).refocused, scene.background, seen);
  const double psnr_person = psnr(out.reference, scene.background, seen);

  // Static depth inside the people's regions against the true static depth.
  int bad = 0, total = 0;
  for (int v = 0; v < seen.rows; ++v)
    for (int u = 0; u < seen.cols; ++u) {
      if (!seen.at<uchar>(v, u)) continue;
      const float z = scene.background_depth.at<float>(v, u);
      if (!(z > 0)) continue;
      ++total;
      const float est = out.depth.at<float>(v, u);
      if (!(est > 0) || std::abs(est - z) > 0.05f * z) ++bad;
    }
  const double bad_share = total ? double(bad) / total : 1.0;
  std::printf(
      "coverage %.1f %%, recovered %.1f %%, PSNR see-through %.1f dB, focal plane %.1f dB,"
      " people %.1f dB; depth error > 5 %%: %.1f %% of %d px\n",
      100.0 * cv::countNonZero(scene.dynamic) / scene.dynamic.total(), 100 * recovered,
      psnr_see_through, psnr_plane, psnr_person, 100 * bad_share, total);
  // Measured at this quarter size: recovered 70 %, 24.2 dB, depth error > 5 % on 34 % (without
  // the visibility test 82 %, 22.8 dB, 43 %: it makes the pixels whose only ray a static object
  // hides unseen; the full-size figures are in docs/benchmarks.md); the bounds leave room for
  // noise.
  EXPECT_GT(recovered, 0.65);
  EXPECT_GT(psnr_see_through, 22.0);
  EXPECT_GT(psnr_see_through, psnr_plane + 6.0);
  EXPECT_GT(psnr_see_through, psnr_person + 10.0);
  EXPECT_LT(bad_share, 0.45);
}

TEST(FrontEnd, OpenClAndCpuAgree) {
  SKIP_WITHOUT_OPENCL();
  const sim::Simulator simulator(smallPreset("B"));
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  const Scene scene = render(simulator, geometry, findCrowdedSnapshot(simulator));
  LightFieldFrontEnd cpu(geometry, smallOptions(ComputeBackend::kCpu));
  LightFieldFrontEnd gpu(geometry, smallOptions(ComputeBackend::kOpenCl));
  const FrontEndOutput a = cpu.process(scene.input), b = gpu.process(scene.input);
  cv::Mat diff;
  cv::absdiff(a.disparity, b.disparity, diff);
  const double same = double(cv::countNonZero(diff < 1e-3f)) / diff.total();
  cv::absdiff(a.refocused, b.refocused, diff);
  double max_diff = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
  std::printf("disparity identical on %.3f %% of pixels; refocused max diff %.0f\n", 100 * same,
              max_diff);
  EXPECT_GT(same, 0.999);
  EXPECT_LE(max_diff, 1.0);
  EXPECT_EQ(a.conditions, b.conditions);
}

// The pixels that one other view sees take a remembered disparity where it is given (here the
// truth, as a perfect memory would have it): they hold it exactly, the depth inside the people
// gets better, and a remembered disparity of another size is misuse.
TEST(FrontEnd, RememberedDisparityGoesToThePixelsThatOneOtherViewSees) {
  const sim::Simulator simulator(smallPreset("C"));
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  const Scene scene = render(simulator, geometry, findCrowdedSnapshot(simulator));
  LightFieldFrontEnd frontend(geometry, smallOptions(ComputeBackend::kCpu));
  const FrontEndOutput alone = frontend.process(scene.input);
  EXPECT_EQ(alone.remembered, 0);

  cv::Mat truth(scene.background_depth.size(), CV_32FC1,
                cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int i = 0; i < static_cast<int>(truth.total()); ++i) {
    const float z = scene.background_depth.at<float>(i);
    if (z > 0) truth.at<float>(i) = static_cast<float>(geometry.disparityOf(z));
  }
  FrontEndInput in = scene.input;
  in.remembered_disparity = truth;
  const FrontEndOutput out = frontend.process(in);
  ASSERT_GT(out.remembered, 1000) << "a crowded snapshot has pixels that one other view sees";
  const cv::Mat& reference_static = out.static_masks[static_cast<size_t>(geometry.referenceView())];
  int exact = 0;  // dynamic in the front-end's mask (the people, grown) and the remembered value
  for (int i = 0; i < static_cast<int>(truth.total()); ++i)
    exact += !reference_static.at<uchar>(i) && out.disparity.at<float>(i) == truth.at<float>(i);
  EXPECT_GE(exact, out.remembered);

  auto badShare = [&](const FrontEndOutput& o) {
    int bad = 0, total = 0;
    for (int i = 0; i < static_cast<int>(truth.total()); ++i) {
      const float z = scene.background_depth.at<float>(i), e = o.depth.at<float>(i);
      if (!scene.dynamic.at<uchar>(i) || o.unseen.at<uchar>(i) || !(z > 0)) continue;
      ++total;
      bad += !(e > 0) || std::abs(e - z) > 0.05f * z;
    }
    return total ? double(bad) / total : 1.0;
  };
  std::printf("%d pixels took the remembered disparity; depth error > 5 %%: %.1f -> %.1f %%\n",
              out.remembered, 100 * badShare(alone), 100 * badShare(out));
  EXPECT_LT(badShare(out), badShare(alone));

  in.remembered_disparity = cv::Mat(10, 10, CV_32FC1, cv::Scalar(5));
  EXPECT_THROW(frontend.process(in), std::invalid_argument);
}

// The pixels no view sees are filled, never black: with a remembered image (here the truth, a
// perfect memory) they take it exactly; without one they are painted from the background
// beside them. They stay marked unseen, and a remembered image that does not fit is misuse.
TEST(FrontEnd, UnseenPixelsAreFilledFromTheMemoryOrTheirSurroundings) {
  const sim::Simulator simulator(smallPreset("C"));
  const ArrayGeometry geometry(simulator.calibration(), simulator.referenceCamera());
  const Scene scene = render(simulator, geometry, findCrowdedSnapshot(simulator));
  LightFieldFrontEnd frontend(geometry, smallOptions(ComputeBackend::kCpu));
  const FrontEndOutput painted = frontend.process(scene.input);
  const int unseen = cv::countNonZero(painted.unseen);
  ASSERT_GT(unseen, 100) << "a crowded snapshot has pixels no view sees";
  EXPECT_TRUE(painted.conditions & kUnseenBackground);
  EXPECT_EQ(painted.filled.painted, unseen);
  cv::Mat black;
  cv::inRange(painted.refocused, cv::Scalar::all(0), cv::Scalar::all(0), black);
  EXPECT_EQ(cv::countNonZero(black & painted.unseen), 0);

  FrontEndInput in = scene.input;
  in.remembered_image = scene.background;
  in.remembered_known = cv::Mat(scene.background.size(), CV_8UC1, cv::Scalar(255));
  const FrontEndOutput remembered = frontend.process(in);
  EXPECT_EQ(cv::norm(remembered.unseen, painted.unseen, cv::NORM_INF), 0) << "still unseen";
  EXPECT_EQ(remembered.filled.remembered, unseen);
  EXPECT_EQ(remembered.filled.painted, 0);
  cv::Mat diff;
  cv::absdiff(remembered.refocused, scene.background, diff);
  int exact = 0;
  for (int v = 0; v < diff.rows; ++v)
    for (int u = 0; u < diff.cols; ++u)
      exact += remembered.unseen.at<uchar>(v, u) && diff.at<cv::Vec3b>(v, u) == cv::Vec3b();
  EXPECT_EQ(exact, unseen);
  const double psnr_painted = psnr(painted.refocused, scene.background, painted.unseen);
  const double psnr_black = psnr(cv::Mat::zeros(scene.background.size(), scene.background.type()),
                                 scene.background, painted.unseen);
  std::printf("unseen %d px: painted %.1f dB against the truth, black %.1f dB\n", unseen,
              psnr_painted, psnr_black);
  EXPECT_GT(psnr_painted, psnr_black + 6);

  // What lfslamd publishes as depth: unknown (0) where no view sees, the rest as measured.
  const cv::Mat seen_depth = seenDepth(painted);
  EXPECT_EQ(cv::countNonZero((seen_depth != 0) & painted.unseen), 0);
  const cv::Mat seen = painted.unseen == 0;
  EXPECT_EQ(cv::norm(seen_depth, painted.depth, cv::NORM_INF, seen), 0);
  EXPECT_GT(cv::countNonZero((painted.depth != 0) & painted.unseen), 0) << "the guess had one";

  in.remembered_known.release();
  EXPECT_THROW(frontend.process(in), std::invalid_argument);
  in.remembered_known = cv::Mat(scene.background.size(), CV_8UC1, cv::Scalar(255));
  cv::cvtColor(scene.background, in.remembered_image, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(frontend.process(in), std::invalid_argument) << "another pixel type";
}

class FrontEndDegenerate : public ::testing::Test {
 protected:
  FrontEndDegenerate()
      : simulator(smallPreset("B")),
        geometry(simulator.calibration(), simulator.referenceCamera()),
        scene(render(simulator, geometry, findCrowdedSnapshot(simulator))),
        frontend(geometry, smallOptions(ComputeBackend::kCpu)) {}
  sim::Simulator simulator;
  ArrayGeometry geometry;
  Scene scene;
  LightFieldFrontEnd frontend;
};

TEST_F(FrontEndDegenerate, EverythingDynamic) {
  FrontEndInput in = scene.input;
  for (cv::Mat& m : in.dynamic_probability) m = cv::Mat(m.size(), CV_8UC1, cv::Scalar(255));
  const FrontEndOutput out = frontend.process(in);
  EXPECT_TRUE(out.conditions & kReferenceAllDynamic);
  EXPECT_TRUE(out.conditions & kFewSupportPoints);
  EXPECT_TRUE(out.conditions & kUnseenBackground);
  EXPECT_EQ(cv::countNonZero(out.unseen), static_cast<int>(out.unseen.total()));
  EXPECT_EQ(cv::norm(out.refocused, out.reference, cv::NORM_INF), 0)
      << "nothing seen, nothing to paint from: the reference, not black";
}

TEST_F(FrontEndDegenerate, NoTexture) {
  FrontEndInput in = scene.input;
  for (cv::Mat& m : in.images) m = cv::Mat(m.size(), m.type(), cv::Scalar::all(128));
  const FrontEndOutput out = frontend.process(in);
  EXPECT_TRUE(out.conditions & kFewSupportPoints) << conditionNames(out.conditions);
  EXPECT_EQ(out.refocused.size(), out.reference.size());
}

TEST_F(FrontEndDegenerate, MissingViewsAndMissingReference) {
  FrontEndInput in = scene.input;
  in.images[0] = cv::Mat();
  in.images[4] = cv::Mat();
  FrontEndOutput out = frontend.process(in);
  EXPECT_TRUE(out.conditions & kViewsMissing);
  EXPECT_FALSE(out.conditions & kReferenceMissing);
  EXPECT_FALSE(out.conditions & kNoValidDepth);
  for (int k = 0; k < 5; ++k)
    if (k != geometry.referenceView()) in.images[static_cast<size_t>(k)] = cv::Mat();
  out = frontend.process(in);
  EXPECT_TRUE(out.conditions & kTooFewViews) << conditionNames(out.conditions);
  in.images[static_cast<size_t>(geometry.referenceView())] = cv::Mat();
  out = frontend.process(in);
  EXPECT_TRUE(out.conditions & kReferenceMissing);
  EXPECT_TRUE(out.refocused.empty());
}

TEST_F(FrontEndDegenerate, TwoViews) {
  const int ref = simulator.referenceCamera();
  const ArrayGeometry pair(simulator.calibration(), std::vector<int>{ref, ref + 1}, ref);
  LightFieldFrontEnd two(pair, smallOptions(ComputeBackend::kCpu));
  FrontEndInput in;
  in.images = {scene.input.images[static_cast<size_t>(ref)],
               scene.input.images[static_cast<size_t>(ref + 1)]};
  in.dynamic_probability = {scene.input.dynamic_probability[static_cast<size_t>(ref)],
                            scene.input.dynamic_probability[static_cast<size_t>(ref + 1)]};
  const FrontEndOutput out = two.process(in);
  EXPECT_FALSE(out.conditions & kNoValidDepth) << conditionNames(out.conditions);
  EXPECT_GT(cv::countNonZero(out.depth > 0), static_cast<int>(out.depth.total() / 2));
}

TEST_F(FrontEndDegenerate, MisuseThrows) {
  FrontEndInput in = scene.input;
  in.images.pop_back();
  EXPECT_THROW(frontend.process(in), std::invalid_argument);
  in = scene.input;
  cv::resize(in.images[1], in.images[1], {100, 100});
  EXPECT_THROW(frontend.process(in), std::invalid_argument);
  FrontEndOptions bad = smallOptions(ComputeBackend::kCpu);
  bad.depth.disp_max = -1;
  EXPECT_THROW(LightFieldFrontEnd(geometry, bad), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
