// SPDX-License-Identifier: GPL-3.0-or-later
// Trajectory evaluation against ground truth, on TUM files ("t tx ty tz qx qy qz qw"):
// association by time stamp, Umeyama alignment, the absolute trajectory error (ATE), evo's
// relative pose error over path deltas (evo_rpe --delta_unit m) and rpg_trajectory_evaluation's
// relative errors over sub-trajectories of 10..50 % of the path length. The figures follow evo
// 1.38 and rpg_trajectory_evaluation (see docs/evaluation.md for where they differ).
#pragma once

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lfslam::evaluation {

/// A trajectory file that cannot be read or written, or trajectories that cannot be evaluated;
/// what() names the file and line where there is one ("FILE:LINE: reason").
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One pose: world-from-body, stamped in seconds.
struct StampedPose {
  double stamp = 0;                                                 ///< Seconds.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               ///< Metres, in the world frame.
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< Unit, world-from-body.
};
using Trajectory = std::vector<StampedPose>;

/// Reads a TUM trajectory: one pose a line, "t tx ty tz qx qy qz qw", blank lines and '#'
/// comments skipped; quaternions are normalised. Throws TrajectoryError naming the file, the
/// line and the reason (wrong number of fields, not a number, zero quaternion, no poses).
Trajectory readTum(const std::filesystem::path& file);
/// As readTum, from the text of a file; `source` names it in messages.
Trajectory parseTum(const std::string& text, const std::string& source);
/// Writes a TUM trajectory at full double precision (what readTum reads back bit for bit).
void writeTum(const std::filesystem::path& file, const Trajectory& trajectory);
/// The text writeTum writes.
std::string formatTum(const Trajectory& trajectory);

/// How estimate and ground truth poses are paired.
struct AssociationOptions {
  double max_diff_s = 0.02;  ///< Largest stamp difference of a pair (evo's --t_max_diff).
};

/// Index pairs into ground truth and estimate, in the order of the shorter trajectory.
struct Association {
  std::vector<size_t> gt;   ///< Indices into the ground truth.
  std::vector<size_t> est;  ///< Indices into the estimate, same length as gt.
};

/// Pairs each pose of the trajectory with fewer poses (the estimate on a tie) with the nearest
/// stamp of the other, if within max_diff_s, as evo's associate_trajectories (nearest_time): the
/// earlier pose wins a tie and a pose of the longer one may be used twice.
Association associate(const Trajectory& gt, const Trajectory& est,
                      const AssociationOptions& options = {});

enum class Alignment {
  kNone,  ///< Compare as given.
  kSe3,   ///< Rotation and translation (evo -a).
  kSim3,  ///< Rotation, translation and scale (evo -a -s): for monocular estimates.
};
/// "none", "se3", "sim3".
const char* alignmentName(Alignment alignment);

/// x -> scale * rotation * x + translation.
struct Similarity {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1;
};

/// The least-squares similarity taking `from` onto `to` (Umeyama 1991; scale 1 unless
/// with_scale). Throws TrajectoryError when the sizes differ or the points are degenerate
/// (fewer than 2 non-zero singular values of the covariance, as evo).
Similarity umeyama(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to,
                   bool with_scale);
/// Applies `s` to every pose: positions scaled, rotated and shifted, orientations rotated.
Trajectory transformed(const Trajectory& trajectory, const Similarity& s);

/// Summary of a set of errors (as evo's stats; std is the population one). NaN when empty.
struct ErrorStats {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
};
ErrorStats errorStats(std::vector<double> errors);

/// The rotation angle of R in degrees, accurate near 0 and 180.
double rotationAngleDeg(const Eigen::Matrix3d& r);
/// Summed distances between consecutive positions, metres.
double pathLength(const Trajectory& trajectory);

/// evo_rpe's deltas over travelled distance (--delta D --delta_unit m, consecutive pairs).
struct RpeOptions {
  double delta_m = 1;                 ///< Path length between the two poses of a pair.
  bool pairs_from_reference = false;  ///< Measure the path on the ground truth, not the estimate.
};

/// Per-pair errors of relative motions over delta_m.
struct RpeResult {
  ErrorStats translation_m;  ///< |t| of (gt_i^-1 gt_j)^-1 (est_i^-1 est_j) (evo -r trans_part).
  ErrorStats rotation_deg;   ///< Its rotation angle (evo -r angle_deg).
  ErrorStats rotation_part;  ///< Its |R - I|_F, dimensionless (evo -r rot_part).
};

/// rpg_trajectory_evaluation's relative errors over sub-trajectories.
struct RelativeErrorOptions {
  /// Sub-trajectory lengths, as fractions of the ground truth path length.
  std::vector<double> length_fractions = {0.1, 0.2, 0.3, 0.4, 0.5};
  /// A sub-trajectory's actual length may differ from the wanted one by less than this fraction
  /// of it (rpg's max_dist_diff = 0.2 * length).
  double max_length_diff_fraction = 0.2;
};

/// Relative errors of the sub-trajectories of one length.
struct SegmentErrors {
  double length_m = 0;                ///< The wanted length (not each segment's own).
  std::vector<double> rte_percent;    ///< Translation error / length * 100, one per segment.
  std::vector<double> rre_deg_per_m;  ///< Rotation error (deg) / length, one per segment.
  ErrorStats rte_percent_stats, rre_deg_per_m_stats;
};

struct RelativeErrors {
  std::vector<SegmentErrors> per_length;  ///< One per length fraction, in that order.
  double median_rte_percent = 0;          ///< Median over all segments of all lengths (NaN: none).
  double median_rre_deg_per_m = 0;        ///< Likewise.
};

/// Everything evaluate() computes, and how.
struct EvaluationOptions {
  AssociationOptions association;
  Alignment alignment = Alignment::kSe3;
  RpeOptions rpe;
  RelativeErrorOptions relative;
};

struct Evaluation {
  size_t gt_poses = 0, est_poses = 0;  ///< Poses in the two inputs.
  Association association;             ///< The pairs all figures use.
  double gt_path_length_m = 0;         ///< Over the associated ground truth poses.
  double est_path_length_m = 0;        ///< Over the associated, aligned estimate.
  Similarity alignment;                ///< Applied to the estimate (identity for kNone).
  ErrorStats ate_m;                    ///< |gt position - aligned estimate position| per pair.
  RpeResult rpe;
  RelativeErrors relative;
};

/// The translational ATE of an already associated and aligned pair of equal length.
ErrorStats absoluteTrajectoryError(const Trajectory& gt, const Trajectory& est);
/// evo's RPE on an associated, aligned pair of equal length; empty stats when no pair is found.
RpeResult relativePoseError(const Trajectory& gt, const Trajectory& est,
                            const RpeOptions& options = {});
/// rpg's relative errors on an associated, aligned pair of equal length: for each start pose i
/// and length L, the pose j >= i whose ground-truth distance from i is nearest L (within the
/// tolerance; the earlier on a tie) closes a segment.
RelativeErrors relativeErrors(const Trajectory& gt, const Trajectory& est,
                              const RelativeErrorOptions& options = {});

/// Associates, aligns the estimate onto the ground truth and computes every figure. Throws
/// TrajectoryError when nothing associates or the alignment is degenerate.
Evaluation evaluate(const Trajectory& gt, const Trajectory& est,
                    const EvaluationOptions& options = {});

}  // namespace lfslam::evaluation
