// SPDX-License-Identifier: GPL-3.0-or-later
// The simulator's ground truth must be exact and self-consistent: everything later stages are
// measured against comes from here.
#include "drivers/sim/simulator.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

namespace lfslam::sim {
namespace {

// Noise-free, equal exposures: colours of one surface point agree across views.
SimulatorOptions cleanOptions(const std::string& preset) {
  SimulatorOptions o = presetOptions(preset);
  o.array.noise_sigma = 0;
  o.array.exposure_spread = 0;
  return o;
}

float bilinear(const cv::Mat& img, double x, double y, int ch = 0) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  auto at = [&](int yy, int xx) -> double {
    if (img.type() == CV_32F) return img.at<float>(yy, xx);
    return img.at<cv::Vec3b>(yy, xx)[ch];
  };
  return static_cast<float>((1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) +
                            fy * ((1 - fx) * at(y0 + 1, x0) + fx * at(y0 + 1, x0 + 1)));
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

TEST(Simulator, SameSeedGivesIdenticalOutputAndAnotherSeedDoesNot) {
  SimulatorOptions o = presetOptions("B");
  const Simulator a(o), b(o);
  o.seed = 2;
  const Simulator c(o);
  const int index = 40;
  const GroundTruthSnapshot ga = a.render(index), gb = b.render(index), gc = c.render(index);
  for (int k = 0; k < a.calibration().size(); ++k) {
    const auto K = static_cast<size_t>(k);
    EXPECT_EQ(cv::norm(ga.snapshot.frames[K].image, gb.snapshot.frames[K].image, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(ga.depth[K], gb.depth[K], cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(ga.masks[K], gb.masks[K], cv::NORM_INF), 0);
    EXPECT_GT(cv::norm(ga.snapshot.frames[K].image, gc.snapshot.frames[K].image, cv::NORM_L1), 0);
  }
  EXPECT_EQ(cv::norm(ga.background, gb.background, cv::NORM_INF), 0);
  EXPECT_EQ(a.calibration().toKalibrYaml(), b.calibration().toKalibrYaml());
}

TEST(Simulator, RenderingDoesNotDependOnTheThreadCount) {
  const Simulator sim(presetOptions("C"));
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const GroundTruthSnapshot one = sim.render(70);
  cv::setNumThreads(std::max(2, threads));
  const GroundTruthSnapshot many = sim.render(70);
  cv::setNumThreads(threads);
  for (size_t k = 0; k < one.depth.size(); ++k) {
    EXPECT_EQ(cv::norm(one.snapshot.frames[k].image, many.snapshot.frames[k].image, cv::NORM_INF),
              0);
    EXPECT_EQ(cv::norm(one.depth[k], many.depth[k], cv::NORM_INF), 0);
  }
}

// A pixel of view i with its true depth lands, in view j, on a pixel of the same colour and
// depth, unless something nearer hides it there.
void checkReprojection(const Simulator& sim, int index, int i, int j) {
  const ViewRender vi = sim.renderView(index, i), vj = sim.renderView(index, j);
  const CameraModel& ci = sim.calibration().camera(i);
  const CameraModel& cj = sim.calibration().camera(j);
  const Eigen::Isometry3d T_j_i = sim.calibration().transform(j, i);
  std::vector<cv::Point2d> pixels;
  for (int y = 2; y < vi.depth.rows - 2; y += 5)
    for (int x = 2; x < vi.depth.cols - 2; x += 5) pixels.emplace_back(x, y);
  const std::vector<cv::Point2d> rays = ci.unproject(pixels);
  std::vector<cv::Point3d> points_j;
  for (size_t n = 0; n < pixels.size(); ++n) {
    const double z = vi.depth.at<float>(cvRound(pixels[n].y), cvRound(pixels[n].x));
    const Eigen::Vector3d p = T_j_i * Eigen::Vector3d(rays[n].x * z, rays[n].y * z, z);
    points_j.emplace_back(p.x(), p.y(), p.z());
  }
  const std::vector<cv::Point2d> proj = cj.project(points_j);
  std::vector<double> depth_err, colour_err;
  int occluded = 0;
  for (size_t n = 0; n < pixels.size(); ++n) {
    const cv::Point2d q = proj[n];
    if (!(q.x >= 1 && q.y >= 1 && q.x < vj.depth.cols - 2 && q.y < vj.depth.rows - 2)) continue;
    const double z_expected = points_j[n].z;
    const double z_seen = bilinear(vj.depth, q.x, q.y);
    if (z_seen < z_expected * 0.97) {
      ++occluded;  // something nearer hides the point in view j
      continue;
    }
    depth_err.push_back(std::abs(z_seen - z_expected) / z_expected);
    double c = 0;
    for (int ch = 0; ch < 3; ++ch) {
      c += std::abs(bilinear(vj.image, q.x, q.y, ch) -
                    vi.image.at<cv::Vec3b>(cvRound(pixels[n].y), cvRound(pixels[n].x))[ch]);
    }
    colour_err.push_back(c / 3);
  }
  ASSERT_GT(depth_err.size(), pixels.size() / 2) << "too few samples land in view " << j;
  // Depth edges blur under bilinear interpolation: judge the bulk, allow a thin edge tail.
  EXPECT_LT(percentile(depth_err, 0.5), 1e-4) << "views " << i << " -> " << j;
  EXPECT_LT(percentile(depth_err, 0.97), 0.01) << "views " << i << " -> " << j;
  EXPECT_LT(percentile(colour_err, 0.5), 3.0) << "views " << i << " -> " << j;
  EXPECT_LT(percentile(colour_err, 0.9), 12.0) << "views " << i << " -> " << j;
  // A camera that forgot its extrinsics would still pass on a far wall; the furniture and
  // people make sure that parallax matters here: some points are hidden in view j.
  EXPECT_GT(occluded, 0);
}

TEST(Simulator, GroundTruthIsConsistentAcrossViews) {
  const Simulator sim(cleanOptions("C"));
  const int ref = sim.referenceCamera();
  for (int index : {25, 70}) {
    checkReprojection(sim, index, ref, 0);
    checkReprojection(sim, index, ref, sim.calibration().size() - 1);
    checkReprojection(sim, index, 1, 3);
  }
}

TEST(Simulator, ReprojectionCheckCatchesAWrongCalibration) {
  // The check above must be able to fail: with a camera moved by 2 cm it does.
  SimulatorOptions o = cleanOptions("C");
  const Simulator sim(o);
  const int ref = sim.referenceCamera();
  const ViewRender vi = sim.renderView(70, ref), vj = sim.renderView(70, 0);
  Eigen::Isometry3d T_j_i = sim.calibration().transform(0, ref);
  T_j_i.translation().x() += 0.02;
  const CameraModel& ci = sim.calibration().camera(ref);
  int bad = 0, total = 0;
  for (int y = 10; y < vi.depth.rows - 10; y += 9) {
    for (int x = 10; x < vi.depth.cols - 10; x += 9) {
      const double z = vi.depth.at<float>(y, x);
      const cv::Point2d r = ci.unproject({cv::Point2d(x, y)})[0];
      const Eigen::Vector3d p = T_j_i * Eigen::Vector3d(r.x * z, r.y * z, z);
      const cv::Point2d q =
          sim.calibration().camera(0).project({cv::Point3d(p.x(), p.y(), p.z())})[0];
      if (!(q.x >= 1 && q.y >= 1 && q.x < vj.depth.cols - 2 && q.y < vj.depth.rows - 2)) continue;
      ++total;
      double c = 0;
      for (int ch = 0; ch < 3; ++ch)
        c += std::abs(bilinear(vj.image, q.x, q.y, ch) - vi.image.at<cv::Vec3b>(y, x)[ch]);
      bad += c / 3 > 12.0;
    }
  }
  EXPECT_GT(bad, total / 5);
}

TEST(Simulator, MasksArePixelsWherePeopleAreNearerThanTheStaticScene) {
  const Simulator sim(presetOptions("C"));
  int masked_total = 0;
  for (int index : {30, 80}) {
    for (int k = 0; k < sim.calibration().size(); ++k) {
      const ViewRender with = sim.renderView(index, k, true);
      const ViewRender without = sim.renderView(index, k, false);
      EXPECT_EQ(cv::countNonZero(without.mask), 0);
      EXPECT_EQ(cv::norm(with.static_depth, without.depth, cv::NORM_INF), 0);
      const cv::Mat nearer = with.depth < without.depth;
      EXPECT_EQ(cv::countNonZero(nearer != with.mask), 0) << "snapshot " << index << " cam" << k;
      // Outside the mask, the view is exactly the view of an empty room (same noise too).
      const cv::Mat unmasked = with.mask == 0;
      cv::Mat diff;
      cv::absdiff(with.image, without.image, diff);
      cv::Mat diff_max;
      cv::reduce(diff.reshape(1, static_cast<int>(diff.total())), diff_max, 1, cv::REDUCE_MAX);
      EXPECT_EQ(cv::countNonZero(diff_max.reshape(1, diff.rows) & unmasked), 0);
      EXPECT_EQ(cv::countNonZero((with.depth != without.depth) & unmasked), 0);
      masked_total += cv::countNonZero(with.mask);
    }
  }
  EXPECT_GT(masked_total, 0);
}

TEST(Simulator, BackgroundIsTheReferenceViewWithoutPeople) {
  const Simulator sim(presetOptions("C"));
  const GroundTruthSnapshot gt = sim.render(70);
  const int ref = gt.reference;
  ASSERT_EQ(ref, 2);
  const cv::Mat unmasked = gt.masks[2] == 0;
  ASSERT_GT(cv::countNonZero(gt.masks[2]), 1000);
  // Where nobody stands, the background is the image without its sensor noise.
  cv::Mat diff, diff_max;
  cv::absdiff(gt.background, gt.snapshot.frames[2].image, diff);
  cv::reduce(diff.reshape(1, static_cast<int>(diff.total())), diff_max, 1, cv::REDUCE_MAX);
  double worst = 0;
  cv::minMaxLoc(diff_max.reshape(1, diff.rows), nullptr, &worst, nullptr, nullptr, unmasked);
  EXPECT_LE(worst, 6 * sim.options().array.noise_sigma + 1);
  EXPECT_EQ(cv::countNonZero((gt.background_depth != gt.depth[2]) & unmasked), 0);
  // Behind the people it shows the room: farther than the people.
  EXPECT_EQ(cv::countNonZero((gt.background_depth <= gt.depth[2]) & gt.masks[2]), 0);
  // And it is what the simulator renders without people.
  const ViewRender empty = sim.renderView(70, ref, false);
  EXPECT_EQ(cv::norm(empty.static_image, gt.background, cv::NORM_INF), 0);
  EXPECT_NEAR(gt.coverage, cv::countNonZero(gt.masks[2]) / double(gt.masks[2].total()), 1e-12);
}

struct CoverageStats {
  double peak = 0, first_tenth_max = 0, last_fifth_max = 0, nearest_person = 1e9;
};

CoverageStats coverageOf(const std::string& preset) {
  const Simulator sim(presetOptions(preset));
  CoverageStats s;
  const int n = sim.snapshotCount();
  for (int i = 0; i < n; i += 2) {
    const ViewRender v = sim.renderView(i, sim.referenceCamera(), true, false);
    const double c = cv::countNonZero(v.mask) / static_cast<double>(v.mask.total());
    s.peak = std::max(s.peak, c);
    if (i < n / 10) s.first_tenth_max = std::max(s.first_tenth_max, c);
    if (i >= n - n / 5) s.last_fifth_max = std::max(s.last_fifth_max, c);
    if (c > 0) {
      double lo;
      cv::minMaxLoc(v.depth, &lo, nullptr, nullptr, nullptr, v.mask);
      s.nearest_person = std::min(s.nearest_person, lo);
    }
  }
  return s;
}

TEST(SimulatorPresets, ReachTheirCoverageLevels) {
  const CoverageStats a = coverageOf("A"), b = coverageOf("B"), c = coverageOf("C");
  RecordProperty("peak_A", std::to_string(a.peak));
  RecordProperty("peak_B", std::to_string(b.peak));
  RecordProperty("peak_C", std::to_string(c.peak));
  EXPECT_GT(a.peak, 0.08);
  EXPECT_LT(a.peak, 0.20);
  EXPECT_GT(b.peak, 0.22);
  EXPECT_LT(b.peak, 0.42);
  EXPECT_GE(c.peak, 0.50);
  // People come as close as ~0.7 m in C, and stay metres away in A.
  EXPECT_LT(c.nearest_person, 1.0);
  EXPECT_GT(c.nearest_person, 0.5);
  EXPECT_GT(a.nearest_person, 2.0);
}

// CROWD (issue 18): people cover more than 60 % of the reference view for 10 s and more on end,
// and they walk with the robot: someone stays 0.8-2.6 m ahead while it drives on by metres.
TEST(SimulatorPresets, CrowdCoversMostOfTheViewForTenSecondsWalkingWithTheRobot) {
  const Simulator sim(presetOptions("CROWD"));
  EXPECT_GE(sim.snapshotCount(), 600);
  const int ref = sim.referenceCamera();
  int run = 0, longest = 0, longest_end = 0;
  for (int i = 0; i < sim.snapshotCount() / 2; ++i) {
    run = sim.coverage(i) > 0.6 ? run + 1 : 0;
    if (run > longest) {
      longest = run;
      longest_end = i;
    }
  }
  RecordProperty("longest_over_60_percent_s", std::to_string(longest / sim.options().path.rate_hz));
  EXPECT_GE(longest / sim.options().path.rate_hz, 10.0);
  const int first = longest_end - longest + 1;
  const double driven =
      (sim.cameraPose(longest_end, ref).translation() - sim.cameraPose(first, ref).translation())
          .norm();
  EXPECT_GT(driven, 3.0);
  for (int i = first; i <= longest_end; i += 5) {
    const Eigen::Vector3d c = sim.cameraPose(i, ref).translation();
    double nearest = 1e9;
    for (const Person& p : sim.people())
      if (const auto body = p.bodyAt(sim.timeSeconds(i)))
        nearest = std::min(nearest, std::hypot(body->centre.x() - c.x(), body->centre.y() - c.y()));
    EXPECT_GT(nearest, 0.8) << "snapshot " << i;
    EXPECT_LT(nearest, 2.6) << "snapshot " << i;
  }
}

// C_STOP: C's people, and two who stand in the robot's way while it drives towards them.
TEST(SimulatorPresets, CStopHasCsPeopleAndTwoWhoStopInTheWay) {
  const SimulatorOptions c = presetOptions("C"), stop = presetOptions("C_STOP");
  ASSERT_EQ(stop.people.size(), c.people.size() + 2);
  for (size_t i = c.people.size(); i < stop.people.size(); ++i) {
    EXPECT_EQ(stop.people[i].kind, "stand");
    EXPECT_LT(std::abs(stop.people[i].lateral), 0.2) << "in the robot's way";
  }
  const CoverageStats s = coverageOf("C_STOP");
  EXPECT_GE(s.peak, 0.5);
  EXPECT_GT(s.nearest_person, 0.5);
}

TEST(SimulatorPresets, LoopStartsWithPeopleAndClosesWithoutThem) {
  const CoverageStats loop = coverageOf("LOOP");
  EXPECT_GT(loop.first_tenth_max, 0.05);
  EXPECT_EQ(loop.last_fifth_max, 0.0);
  const Simulator sim(presetOptions("LOOP"));
  ASSERT_TRUE(sim.trajectory().closed());
  const Eigen::Isometry3d first = sim.cameraPose(0, 2);
  const double lap_s = sim.trajectory().length() / sim.options().path.speed;
  const int lap = static_cast<int>(std::lround(lap_s * sim.options().path.rate_hz));
  const Eigen::Isometry3d closing = sim.cameraPose(lap, 2);
  EXPECT_LT((first.translation() - closing.translation()).norm(), 0.05);
  EXPECT_LT(Eigen::AngleAxisd(first.linear().transpose() * closing.linear()).angle(), 0.05);
  const CoverageStats still = coverageOf("STATIC");
  EXPECT_EQ(still.peak, 0.0);
}

TEST(SimulatorPath, IsSmoothAndTurns) {
  const Simulator sim(presetOptions("A"));
  double total_turn = 0, max_step_turn = 0, max_step_move = 0;
  for (int i = 1; i < sim.snapshotCount(); ++i) {
    const Eigen::Isometry3d a = sim.cameraPose(i - 1, 2), b = sim.cameraPose(i, 2);
    const double turn = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
    total_turn += turn;
    max_step_turn = std::max(max_step_turn, turn);
    max_step_move = std::max(max_step_move, (a.translation() - b.translation()).norm());
  }
  const double step = sim.options().path.speed / sim.options().path.rate_hz;
  EXPECT_LT(max_step_move, step * 1.05);
  EXPECT_LT(max_step_turn, 3.0 * CV_PI / 180);
  EXPECT_GT(total_turn, 30.0 * CV_PI / 180);
}

TEST(SimulatorPath, ShuttleGoesThereAndBackWithThePeopleAgain) {
  const Simulator there_and_back(presetOptions("A"));
  SimulatorOptions open = presetOptions("A");
  open.path.shuttle = false;
  const Simulator one_way(open);
  const Drive& drive = there_and_back.drive();
  const double rate = open.path.rate_hz, leg_s = one_way.drive().duration();
  // 60 s and more at 10 Hz, as the tracking evaluation needs; the open path alone is 23.7 s.
  EXPECT_GE(there_and_back.snapshotCount(), 600);
  EXPECT_EQ(one_way.snapshotCount(), static_cast<int>(leg_s * rate) + 1);
  // The first leg is the open path's drive, people and pixels alike.
  for (int i = 0; i < one_way.snapshotCount(); i += 7) {
    EXPECT_TRUE(there_and_back.cameraPose(i, 0).isApprox(one_way.cameraPose(i, 0), 1e-12)) << i;
  }
  const int crowded = 130;  // 13 s: someone stands 4.6 m ahead
  ASSERT_GT(one_way.coverage(crowded), 0.01);
  const ViewRender a = there_and_back.renderView(crowded, 2), b = one_way.renderView(crowded, 2);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(there_and_back.people().size(), 2 * one_way.people().size());
  // Turning on the spot at the end, then the path backwards, heading reversed.
  const Trajectory& path = there_and_back.trajectory();
  const double turn_s = CV_PI / (open.path.turn_rate_deg * CV_PI / 180);
  const FloorPose end = path.at(path.length());
  const FloorPose mid_turn = drive.at(leg_s + turn_s / 2), after_turn = drive.at(leg_s + turn_s);
  EXPECT_LT(cv::norm(mid_turn.position - end.position), 1e-9);
  EXPECT_NEAR(mid_turn.heading - end.heading, CV_PI / 2, 1e-9);
  const double back = 5.0;  // s into the way back
  const FloorPose on_way_back = drive.at(leg_s + turn_s + back);
  const FloorPose same_place = path.at(path.length() - open.path.speed * back);
  EXPECT_LT(cv::norm(on_way_back.position - same_place.position), 1e-9);
  EXPECT_NEAR(on_way_back.heading - same_place.heading, CV_PI, 1e-9);
  EXPECT_NEAR(after_turn.heading - end.heading, CV_PI, 1e-9);
  // A person 2 m ahead on the way back is 2 m further back along the path.
  EXPECT_LT(cv::norm(drive.ahead(leg_s + turn_s + back, 2.0) -
                     path.at(path.length() - open.path.speed * back - 2.0).position),
            1e-9);
  // Home again, facing the way it started.
  const FloorPose home = drive.at(drive.duration()), start = path.at(0);
  EXPECT_LT(cv::norm(home.position - start.position), 1e-9);
  EXPECT_NEAR(std::remainder(home.heading - start.heading, 2 * CV_PI), 0.0, 1e-9);
}

TEST(SimulatorPeople, StopEnterAndLeave) {
  TimedPath path;
  path.points = {{0, 0, 1.0}, {1.2, 0, 2.0}, {1.2, 0, 5.0}, {3.6, 0, 7.0}};
  const Person p(path, 1.75, 7);
  EXPECT_FALSE(p.bodyAt(0.5).has_value());
  EXPECT_FALSE(p.bodyAt(7.5).has_value());
  const auto walking = p.bodyAt(1.5), standing_a = p.bodyAt(3.0), standing_b = p.bodyAt(4.5);
  ASSERT_TRUE(walking && standing_a && standing_b);
  EXPECT_NEAR(walking->centre.x(), 0.6, 1e-9);
  EXPECT_NEAR(standing_a->centre.x(), 1.2, 1e-9);
  // Standing still: the same body at two times.
  for (size_t i = 0; i < standing_a->parts.size(); ++i) {
    EXPECT_LT((standing_a->parts[i].b - standing_b->parts[i].b).norm(), 1e-12);
  }
  EXPECT_NEAR(walking->height, 1.75, 1e-12);
}

TEST(SimulatorOptions, ConfigOverridesThePresetAndRejectsBadValues) {
  ConfigReader good = ConfigReader::parse(
      "preset: C\nseed: 9\narray: {cameras: 3, baseline: 0.2}\npath: {snapshots: 12}\n",
      "sim.yaml");
  const SimulatorOptions o = readSimulatorOptions(good);
  EXPECT_EQ(o.preset, "C");
  EXPECT_EQ(o.seed, 9u);
  EXPECT_EQ(o.array.cameras, 3);
  EXPECT_EQ(o.array.baseline, 0.2);
  EXPECT_EQ(o.path.snapshots, 12);
  EXPECT_FALSE(o.people.empty());
  auto rejects = [](const std::string& yaml, const std::string& what) {
    ConfigReader cfg = ConfigReader::parse(yaml, "sim.yaml");
    try {
      readSimulatorOptions(cfg);
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("sim.yaml"), std::string::npos) << e.what();
    }
  };
  rejects("preset: D\n", "preset");
  rejects("array: {camras: 5}\n", "array.camras: unknown key");
  rejects("array: {cameras: 1}\n", "array.cameras");
  rejects("array: {cameras: 3, reference: 3}\n", "array.reference");
  rejects("array: {distortion: [0.1, 0.2]}\n", "array.distortion");
  rejects("path: {waypoints: [[1, 1], [99, 1]]}\n", "path.waypoints[1]");
  rejects("path: {closed: true}\n", "path.shuttle: needs an open path");
  rejects("path: {turn_rate_deg: 0}\n", "path.turn_rate_deg");
  rejects("people: [{kind: fly}]\n", "people[0].kind");
  rejects("people: [{kind: path, waypoints: [[1, 1, 0]]}]\n", "people[0].waypoints");
}

}  // namespace
}  // namespace lfslam::sim

namespace lfslam::sim {
namespace {

// The documented example config lists every key with its default: it must parse, and it must
// say the truth about the defaults (preset B).
TEST(SimulatorOptions, ExampleConfigIsCompleteAndTrue) {
  ConfigReader cfg = ConfigReader::loadFile(LFSLAM_SOURCE_DIR "/drivers/sim/example.yaml");
  const SimulatorOptions read = readSimulatorOptions(cfg);
  const SimulatorOptions preset = presetOptions("B");
  EXPECT_EQ(read.seed, preset.seed);
  EXPECT_EQ(read.room.width, preset.room.width);
  EXPECT_EQ(read.room.furniture, preset.room.furniture);
  EXPECT_EQ(read.room.texel, preset.room.texel);
  EXPECT_EQ(read.room.ambient, preset.room.ambient);
  EXPECT_EQ(read.array.cameras, preset.array.cameras);
  EXPECT_EQ(read.array.fx, preset.array.fx);
  EXPECT_EQ(read.array.baseline, preset.array.baseline);
  EXPECT_EQ(read.array.distortion, preset.array.distortion);
  EXPECT_EQ(read.array.noise_sigma, preset.array.noise_sigma);
  EXPECT_EQ(read.array.exposure_spread, preset.array.exposure_spread);
  EXPECT_EQ(read.array.intrinsics_jitter, preset.array.intrinsics_jitter);
  EXPECT_EQ(read.array.rotation_jitter_deg, preset.array.rotation_jitter_deg);
  EXPECT_EQ(read.array.position_jitter, preset.array.position_jitter);
  EXPECT_EQ(read.array.mount_height, preset.array.mount_height);
  EXPECT_EQ(read.path.waypoints, preset.path.waypoints);
  EXPECT_EQ(read.path.speed, preset.path.speed);
  EXPECT_EQ(read.path.shuttle, preset.path.shuttle);
  EXPECT_EQ(read.path.turn_rate_deg, preset.path.turn_rate_deg);
  EXPECT_EQ(read.path.rate_hz, preset.path.rate_hz);
  EXPECT_EQ(read.path.sway_deg, preset.path.sway_deg);
  EXPECT_EQ(read.path.start_time_ns, preset.path.start_time_ns);
  ASSERT_EQ(read.people.size(), preset.people.size());
  for (size_t i = 0; i < read.people.size(); ++i) {
    EXPECT_EQ(read.people[i].kind, preset.people[i].kind);
    EXPECT_EQ(read.people[i].time, preset.people[i].time);
    EXPECT_EQ(read.people[i].distance, preset.people[i].distance);
    EXPECT_EQ(read.people[i].pause, preset.people[i].pause);
    EXPECT_EQ(read.people[i].lateral, preset.people[i].lateral);
  }
}

}  // namespace
}  // namespace lfslam::sim
