// SPDX-License-Identifier: GPL-3.0-or-later
// Trajectory evaluation (pipeline/evaluation): TUM reading, association, alignment and the error
// figures on cases whose answers are known exactly. test_evaluation_evo.py checks the same
// figures against evo on realistic trajectories.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/evaluation/trajectory.h"

namespace {

namespace fs = std::filesystem;
using namespace lfslam::evaluation;

Eigen::Quaterniond yawPitchRoll(double yaw, double pitch, double roll) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

// A 3-D curve that turns and climbs (not degenerate for alignment), 10 Hz, about 0.3 m a step.
Trajectory curve(int n = 300) {
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double s = 0.05 * i;
    t.push_back({100.0 + 0.1 * i, Eigen::Vector3d(6 * std::cos(s), 4 * std::sin(1.3 * s), 0.5 * s),
                 yawPitchRoll(s, 0.2 * std::sin(s), 0.1 * std::cos(2 * s))});
  }
  return t;
}

// A straight line along x, 0.1 m a step, constant orientation.
Trajectory line(int n) {
  Trajectory t;
  for (int i = 0; i < n; ++i)
    t.push_back({0.1 * i, Eigen::Vector3d(0.1 * i, 0, 1), yawPitchRoll(0.3, 0, 0)});
  return t;
}

Similarity someRigidTransform() {
  Similarity s;
  s.rotation = yawPitchRoll(0.7, -0.3, 0.2).toRotationMatrix();
  s.translation = Eigen::Vector3d(3, -2, 0.5);
  return s;
}

EvaluationOptions withAlignment(Alignment a) {
  EvaluationOptions o;
  o.alignment = a;
  return o;
}

void expectAllZero(const Evaluation& e) {
  EXPECT_LT(e.ate_m.max, 1e-9);
  EXPECT_LT(e.rpe.translation_m.max, 1e-9);
  EXPECT_LT(e.rpe.rotation_deg.max, 1e-6);
  EXPECT_GT(e.rpe.translation_m.count, 5u);
  ASSERT_EQ(e.relative.per_length.size(), 5u);
  for (const SegmentErrors& s : e.relative.per_length) {
    EXPECT_GT(s.rte_percent.size(), 10u);
    EXPECT_LT(s.rte_percent_stats.max, 1e-7);
    EXPECT_LT(s.rre_deg_per_m_stats.max, 1e-7);
  }
}

std::string parseError(const std::string& text) {
  try {
    parseTum(text, "traj.txt");
  } catch (const TrajectoryError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Evaluation, TumRoundTripIsExactAndSkipsComments) {
  const Trajectory t = curve(50);
  const Trajectory back = parseTum(formatTum(t), "mem");
  ASSERT_EQ(back.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(back[i].stamp, t[i].stamp);
    EXPECT_EQ(back[i].position, t[i].position);
    EXPECT_NEAR(back[i].orientation.angularDistance(t[i].orientation), 0, 1e-15);
  }
  const Trajectory parsed =
      parseTum("# header\n\n1.5 1 2 3 0 0 0 2  # unnormalised\r\n\t2.5 4 5 6 0 0 1 0\n", "mem");
  ASSERT_EQ(parsed.size(), 2u);
  EXPECT_EQ(parsed[0].stamp, 1.5);
  EXPECT_EQ(parsed[0].position, Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(parsed[0].orientation.w(), 1.0);  // normalised
  EXPECT_DOUBLE_EQ(parsed[1].orientation.z(), 1.0);  // TUM order: qx qy qz qw

  const fs::path file = fs::path(testing::TempDir()) / "lfslam_eval_roundtrip.txt";
  writeTum(file, t);
  EXPECT_EQ(readTum(file).size(), t.size());
  fs::remove(file);
}

TEST(Evaluation, MalformedFilesNameFileLineAndReason) {
  EXPECT_EQ(parseError("# c\n1 2 3 4 5 6 7 8\n1 2 3\n"),
            "traj.txt:3: expected 8 fields (t tx ty tz qx qy qz qw), found 3");
  EXPECT_EQ(parseError("1 2 3 4 5 6 7 8 9\n"),
            "traj.txt:1: expected 8 fields (t tx ty tz qx qy qz qw), found 9");
  EXPECT_EQ(parseError("1 2 3 4 5 6 7 8\n\n2 2 x3 4 5 6 7 8\n"),
            "traj.txt:3: field 3 'x3' is not a finite number");
  EXPECT_EQ(parseError("1 2 3 nan 0 0 0 1\n"), "traj.txt:1: field 4 'nan' is not a finite number");
  EXPECT_EQ(parseError("1 2 3 4 0 0 0 0\n"), "traj.txt:1: the quaternion (qx qy qz qw) is zero");
  EXPECT_EQ(parseError("# only a comment\n"), "traj.txt: no poses (an empty TUM trajectory)");
  try {
    readTum("/nonexistent/lfslam/gt.txt");
    FAIL() << "no error";
  } catch (const TrajectoryError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/lfslam/gt.txt: cannot open for reading");
  }
}

TEST(Evaluation, IdenticalTrajectoriesHaveZeroErrorUnderEveryAlignment) {
  const Trajectory t = curve();
  for (Alignment a : {Alignment::kNone, Alignment::kSe3, Alignment::kSim3}) {
    SCOPED_TRACE(alignmentName(a));
    const Evaluation e = evaluate(t, t, withAlignment(a));
    EXPECT_EQ(e.association.gt.size(), t.size());
    EXPECT_NEAR(e.alignment.scale, 1, 1e-12);
    expectAllZero(e);
  }
}

TEST(Evaluation, RigidTransformVanishesWithSe3AlignmentOnly) {
  const Trajectory gt = curve();
  const Similarity moved = someRigidTransform();
  const Trajectory est = transformed(gt, moved);

  const Evaluation none = evaluate(gt, est, withAlignment(Alignment::kNone));
  EXPECT_GT(none.ate_m.min, 0.1);
  // Relative errors do not see a rigid transform of the whole estimate.
  EXPECT_LT(none.rpe.translation_m.max, 1e-9);

  const Evaluation se3 = evaluate(gt, est, withAlignment(Alignment::kSe3));
  expectAllZero(se3);
  // The alignment found is the inverse of the transform applied.
  EXPECT_LT((se3.alignment.rotation * moved.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_LT((se3.alignment.rotation * moved.translation + se3.alignment.translation).norm(), 1e-9);
}

TEST(Evaluation, ScaleVanishesWithSim3AlignmentOnly) {
  const Trajectory gt = curve();
  Similarity scaled = someRigidTransform();
  scaled.scale = 0.37;  // a monocular estimate
  const Trajectory est = transformed(gt, scaled);

  const Evaluation se3 = evaluate(gt, est, withAlignment(Alignment::kSe3));
  EXPECT_GT(se3.ate_m.rmse, 0.5);
  EXPECT_GT(se3.rpe.translation_m.mean, 0.1);
  EXPECT_GT(se3.relative.median_rte_percent, 10);  // 63 % of each segment's chord

  const Evaluation sim3 = evaluate(gt, est, withAlignment(Alignment::kSim3));
  EXPECT_NEAR(sim3.alignment.scale, 1 / 0.37, 1e-9);
  expectAllZero(sim3);
}

TEST(Evaluation, ConstantOffsetGivesThatAte) {
  const Trajectory gt = curve();
  Trajectory est = gt;
  const Eigen::Vector3d offset(0.03, -0.04, 0.12);  // 0.13 m
  for (StampedPose& p : est) p.position += offset;
  const Evaluation e = evaluate(gt, est, withAlignment(Alignment::kNone));
  EXPECT_NEAR(e.ate_m.rmse, 0.13, 1e-12);
  EXPECT_NEAR(e.ate_m.mean, 0.13, 1e-12);
  EXPECT_NEAR(e.ate_m.median, 0.13, 1e-12);
  EXPECT_NEAR(e.ate_m.min, 0.13, 1e-12);
  EXPECT_NEAR(e.ate_m.max, 0.13, 1e-12);
  EXPECT_NEAR(e.ate_m.std, 0, 1e-12);
  EXPECT_EQ(e.ate_m.count, gt.size());
}

TEST(Evaluation, ErrorStatsAreEvoStats) {
  const ErrorStats s = errorStats({3, 1, 4, 1, 5, 9});
  EXPECT_EQ(s.count, 6u);
  EXPECT_DOUBLE_EQ(s.mean, 23.0 / 6);
  EXPECT_DOUBLE_EQ(s.median, 3.5);  // mean of the middle two
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(133.0 / 6));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(133.0 / 6 - (23.0 / 6) * (23.0 / 6)));  // population
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 9);
  EXPECT_DOUBLE_EQ(errorStats({2, 7, 5}).median, 5);
  EXPECT_TRUE(std::isnan(errorStats({}).rmse));
}

TEST(Evaluation, AssociationWithJitteredAndMissingStamps) {
  const Trajectory gt = line(100);  // stamps 0, 0.1, ... 9.9
  Trajectory est;
  std::mt19937 random(7);
  std::uniform_real_distribution<double> jitter(-0.015, 0.015);
  std::vector<size_t> expected_gt;
  for (size_t i = 0; i < gt.size(); ++i) {
    if (i % 7 == 3) continue;  // dropped by the estimator
    StampedPose p = gt[i];
    if (i % 11 == 5) {
      p.stamp += 0.03;  // beyond max_diff (0.02) of gt i, and 0.07 from i + 1
    } else {
      p.stamp += jitter(random);
      expected_gt.push_back(i);
    }
    est.push_back(p);
  }
  const Association a = associate(gt, est);
  EXPECT_EQ(a.gt, expected_gt);
  ASSERT_EQ(a.est.size(), a.gt.size());
  for (size_t k = 0; k < a.gt.size(); ++k)
    EXPECT_LE(std::abs(est[a.est[k]].stamp - gt[a.gt[k]].stamp), 0.02);

  // A tighter max_diff drops the jittered poses that are farther off.
  AssociationOptions tight;
  tight.max_diff_s = 0.005;
  const Association b = associate(gt, est, tight);
  EXPECT_LT(b.gt.size(), a.gt.size());
  EXPECT_GT(b.gt.size(), 0u);

  // The estimate longer than the ground truth: each ground truth pose finds its nearest; a tie
  // goes to the earlier pose.
  Trajectory sparse_gt = {gt[0], gt[0], gt[0]}, dense_est = line(6);
  sparse_gt[0].stamp = 0.5, sparse_gt[1].stamp = 1.0, sparse_gt[2].stamp = 2.0;
  const double est_stamps[] = {0.25, 0.75, 1.25, 1.75, 1.8, 3.0};  // exact in binary
  for (size_t i = 0; i < dense_est.size(); ++i) dense_est[i].stamp = est_stamps[i];
  AssociationOptions wide;
  wide.max_diff_s = 0.25;
  const Association c = associate(sparse_gt, dense_est, wide);
  EXPECT_EQ(c.gt, (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(c.est, (std::vector<size_t>{0, 1, 4}));  // ties 0.25 / 0.25 go to the earlier
  EXPECT_EQ(associate(sparse_gt, dense_est).gt.size(), 0u);

  Trajectory late = gt;
  for (StampedPose& p : late) p.stamp += 100;
  EXPECT_THROW(evaluate(gt, late), TrajectoryError);
}

TEST(Evaluation, RpePerMetreOnAScaledLine) {
  // 20 m of line, the estimate 10 % too long. evo measures the 1 m of a pair on the estimate:
  // 10 of its 0.11 m steps (9 are 0.99 m), 1.0 m true, an error of 0.1 m each.
  const Trajectory gt = line(201);
  Trajectory est = gt;
  for (StampedPose& p : est) p.position.x() *= 1.1;
  const RpeResult r = relativePoseError(gt, est);
  EXPECT_EQ(r.translation_m.count, 20u);
  EXPECT_NEAR(r.translation_m.min, 0.1, 1e-9);
  EXPECT_NEAR(r.translation_m.max, 0.1, 1e-9);
  EXPECT_LT(r.rotation_deg.max, 1e-9);
  // Measured on the ground truth with 0.95 m: 10 of its 0.1 m steps, 1.1 m estimated.
  RpeOptions on_reference;
  on_reference.pairs_from_reference = true;
  on_reference.delta_m = 0.95;
  const RpeResult g = relativePoseError(gt, est, on_reference);
  EXPECT_EQ(g.translation_m.count, 20u);
  EXPECT_NEAR(g.translation_m.min, 0.1, 1e-9);
  EXPECT_NEAR(g.translation_m.max, 0.1, 1e-9);
}

TEST(Evaluation, RelativeErrorsOfScaleAndRotationDrift) {
  // 10 m line, 0.1 m a step; a tight length tolerance keeps the segments exactly L long (the
  // default 20 % also accepts shorter ones at the end, as rpg does).
  const Trajectory gt = line(101);
  RelativeErrorOptions exact;
  exact.max_length_diff_fraction = 0.01;

  // Scale alone: every segment 2 % long.
  Trajectory longer = gt;
  for (StampedPose& p : longer) p.position.x() *= 1.02;
  const RelativeErrors l = relativeErrors(gt, longer, exact);
  ASSERT_EQ(l.per_length.size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    const SegmentErrors& s = l.per_length[k];
    SCOPED_TRACE(s.length_m);
    EXPECT_NEAR(s.length_m, 1.0 * (k + 1), 1e-9);
    EXPECT_EQ(s.rte_percent.size(), 101 - 10 * (k + 1));  // every start with a pose L farther on
    EXPECT_NEAR(s.rte_percent_stats.min, 2, 1e-9);
    EXPECT_NEAR(s.rte_percent_stats.max, 2, 1e-9);
    EXPECT_LT(s.rre_deg_per_m_stats.max, 1e-9);
  }
  EXPECT_NEAR(l.median_rte_percent, 2, 1e-9);

  // The estimate's yaw drifting 0.5 deg per metre walked.
  Trajectory drifting = gt;
  for (StampedPose& p : drifting)
    p.orientation =
        p.orientation * yawPitchRoll(0.5 * p.position.x() * std::numbers::pi / 180, 0, 0);
  const RelativeErrors d = relativeErrors(gt, drifting, exact);
  for (const SegmentErrors& s : d.per_length) {
    EXPECT_NEAR(s.rre_deg_per_m_stats.min, 0.5, 1e-9);
    EXPECT_NEAR(s.rre_deg_per_m_stats.max, 0.5, 1e-9);
  }
  EXPECT_NEAR(d.median_rre_deg_per_m, 0.5, 1e-9);

  // The default tolerance (20 % of L) adds the shorter segments at the end: for L = 1 m, the
  // starts 91 (0.9 m left) but not 93 (0.7 m).
  const RelativeErrors loose = relativeErrors(gt, longer);
  EXPECT_GE(loose.per_length[0].rte_percent.size(), 92u);
  EXPECT_LE(loose.per_length[0].rte_percent.size(), 93u);
  EXPECT_LT(loose.per_length[0].rte_percent_stats.min, 1.9);
}

// A mirror image of the truth fits it exactly, but no rigid motion makes it: the alignment must
// stay a rotation (det +1), so a mirrored estimate keeps its large error.
TEST(Evaluation, AMirroredEstimateIsNotAlignedAway) {
  const Trajectory gt = curve();
  Trajectory mirrored = gt;
  for (StampedPose& p : mirrored) p.position.x() = -p.position.x();
  const Evaluation e = evaluate(gt, mirrored, withAlignment(Alignment::kSe3));
  EXPECT_NEAR(e.alignment.rotation.determinant(), 1.0, 1e-9);
  EXPECT_GT(e.ate_m.rmse, 1.0);
}

// evo closes a pair where the path walked reaches delta: with 0.5 m steps and delta 1 m, every
// second pose.
TEST(Evaluation, RpePairsCloseWhenThePathReachesDelta) {
  Trajectory gt;
  for (int i = 0; i < 21; ++i)
    gt.push_back({0.1 * i, Eigen::Vector3d(0.5 * i, 0, 1), yawPitchRoll(0.3, 0, 0)});
  Trajectory est = gt;
  for (StampedPose& p : est) p.position.y() += 0.01 * p.position.x();
  RpeOptions on_reference;  // the truth's steps are exactly 0.5 m
  on_reference.pairs_from_reference = true;
  const RpeResult r = relativePoseError(gt, est, on_reference);
  EXPECT_EQ(r.translation_m.count, 10u);
}

// rpg computes no relative error of a length that only one sub-trajectory has: a single segment
// says nothing about drift.
TEST(Evaluation, RelativeErrorsNeedTwoSegmentsOfALength) {
  const Trajectory gt = line(101);  // 10 m
  Trajectory est = gt;
  for (StampedPose& p : est) p.position.x() *= 1.02;
  RelativeErrorOptions options;
  options.max_length_diff_fraction = 0.005;
  options.length_fractions = {1.0, 0.95};
  const RelativeErrors r = relativeErrors(gt, est, options);
  ASSERT_EQ(r.per_length.size(), 2u);
  EXPECT_TRUE(r.per_length[0].rte_percent.empty());  // only the whole path is 10 m long
  EXPECT_EQ(r.per_length[0].rte_percent_stats.count, 0u);
  EXPECT_EQ(r.per_length[1].rte_percent.size(), 6u);  // starts 0 to 0.5 m
  EXPECT_NEAR(r.median_rte_percent, 2, 1e-9);
}

// A pair exactly max_diff apart is associated, on either side (evo compares with <=).
TEST(Evaluation, AssociationIncludesAPairExactlyMaxDiffApart) {
  Trajectory gt, est;
  for (const double t : {0.5, 5.0}) gt.push_back({t, Eigen::Vector3d(t, 0, 0), {}});
  for (const double t : {0.25, 5.25, 5.375}) est.push_back({t, Eigen::Vector3d(t, 0, 0), {}});
  AssociationOptions options;
  options.max_diff_s = 0.25;  // binary fractions: the differences are exact
  const Association a = associate(gt, est, options);
  ASSERT_EQ(a.gt.size(), 2u);  // gt is the shorter: both of its poses find a partner
  EXPECT_EQ(a.est[0], 0u);     // 0.5 - 0.25, the upper neighbour
  EXPECT_EQ(a.est[1], 1u);     // 5.25 - 5.0, the lower
}

// rpg ends a segment at the pose whose distance is nearest the wanted length, also when the pose
// before the target is within the tolerance too.
TEST(Evaluation, RelativeErrorSegmentsEndAtTheNearestPose) {
  Trajectory gt;
  for (const double x : {0.0, 1.0, 2.0, 2.9, 3.05, 4.0, 5.0, 6.0})
    gt.push_back({x, Eigen::Vector3d(x, 0, 1), yawPitchRoll(0.3, 0, 0)});
  Trajectory est = gt;
  est[3].position.y() += 0.3;  // only segments that start or end at pose 3 see an error
  RelativeErrorOptions options;
  options.length_fractions = {0.5};  // 3 m of 6
  options.max_length_diff_fraction = 0.05;
  const RelativeErrors r = relativeErrors(gt, est, options);
  ASSERT_EQ(r.per_length[0].rte_percent.size(), 5u);
  // From pose 0 the target is 3 m: 3.05 (pose 4) is nearer than 2.9 (pose 3).
  EXPECT_LT(r.per_length[0].rte_percent[0], 1e-9);
  EXPECT_NEAR(r.per_length[0].rte_percent[3], 10, 1e-6);  // pose 3 to pose 7
}

TEST(Evaluation, PathLengthsAreTheSummedSteps) {
  const Trajectory gt = line(101);  // 100 steps of 0.1 m
  EXPECT_NEAR(pathLength(gt), 10.0, 1e-9);
  EXPECT_EQ(pathLength(Trajectory(gt.begin(), gt.begin() + 1)), 0.0);
  Trajectory est = gt;
  for (StampedPose& p : est) p.position.x() *= 1.5;
  const Evaluation e = evaluate(gt, est, withAlignment(Alignment::kNone));
  EXPECT_NEAR(e.gt_path_length_m, 10.0, 1e-9);
  EXPECT_NEAR(e.est_path_length_m, 15.0, 1e-9);
}

TEST(Evaluation, DegenerateAlignmentThrows) {
  const Trajectory gt = line(50);  // all on a line: rotation about it is undetermined
  EXPECT_THROW(evaluate(gt, gt, withAlignment(Alignment::kSe3)), TrajectoryError);
  EXPECT_NO_THROW(evaluate(gt, gt, withAlignment(Alignment::kNone)));
}

}  // namespace
