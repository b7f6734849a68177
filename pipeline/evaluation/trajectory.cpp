// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/evaluation/trajectory.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string_view>
#include <utility>

#include <Eigen/SVD>

namespace lfslam::evaluation {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Relative motion a^-1 b of two poses, as a rotation and a translation.
struct Motion {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
};
Motion between(const StampedPose& a, const StampedPose& b) {
  const Eigen::Matrix3d ra = a.orientation.toRotationMatrix();
  return {ra.transpose() * b.orientation.toRotationMatrix(),
          ra.transpose() * (b.position - a.position)};
}
// The error of an estimated relative motion against the true one: true^-1 * estimated (evo's
// relative_se3(Q_rel, P_rel), rpg's T_error up to a rotation that changes no norm).
Motion motionError(const Motion& truth, const Motion& estimate) {
  return {truth.rotation.transpose() * estimate.rotation,
          truth.rotation.transpose() * (estimate.translation - truth.translation)};
}

void requireSameLength(const Trajectory& gt, const Trajectory& est, const char* what) {
  if (gt.size() != est.size())
    throw TrajectoryError(std::string(what) + ": ground truth and estimate differ in length (" +
                          std::to_string(gt.size()) + " and " + std::to_string(est.size()) +
                          " poses); associate them first");
}

double median(std::vector<double> values) {
  if (values.empty()) return kNan;
  const size_t half = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + half, values.end());
  const double upper = values[half];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (*std::max_element(values.begin(), values.begin() + half) + upper);
}

}  // namespace

Trajectory parseTum(const std::string& text, const std::string& source) {
  Trajectory trajectory;
  size_t line_number = 0;
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    ++line_number;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    const std::string where = source + ":" + std::to_string(line_number) + ": ";

    double fields[8];
    int count = 0;
    size_t pos = 0;
    while (true) {
      while (pos < line.size() && isBlank(line[pos])) ++pos;
      if (pos == line.size()) break;
      size_t stop = pos;
      while (stop < line.size() && !isBlank(line[stop])) ++stop;
      const std::string_view token = line.substr(pos, stop - pos);
      if (count < 8) {
        double value = 0;
        const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
        if (ec != std::errc() || ptr != token.data() + token.size() || !std::isfinite(value))
          throw TrajectoryError(where + "field " + std::to_string(count + 1) + " '" +
                                std::string(token.substr(0, 40)) + "' is not a finite number");
        fields[count] = value;
      }
      ++count;
      pos = stop;
    }
    if (count == 0) continue;  // blank or comment
    if (count != 8)
      throw TrajectoryError(where + "expected 8 fields (t tx ty tz qx qy qz qw), found " +
                            std::to_string(count));
    // TUM's order is qx qy qz qw; Eigen's constructor takes w first.
    Eigen::Quaterniond q(fields[7], fields[4], fields[5], fields[6]);
    const double norm = q.norm();
    if (!(norm > 1e-12)) throw TrajectoryError(where + "the quaternion (qx qy qz qw) is zero");
    q.coeffs() /= norm;
    trajectory.push_back({fields[0], Eigen::Vector3d(fields[1], fields[2], fields[3]), q});
  }
  if (trajectory.empty()) throw TrajectoryError(source + ": no poses (an empty TUM trajectory)");
  return trajectory;
}

Trajectory readTum(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw TrajectoryError(file.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw TrajectoryError(file.string() + ": read error");
  return parseTum(text.str(), file.string());
}

std::string formatTum(const Trajectory& trajectory) {
  std::string out = "# timestamp tx ty tz qx qy qz qw\n";
  char buffer[32];
  for (const StampedPose& pose : trajectory) {
    const double values[8] = {pose.stamp,           pose.position.x(),    pose.position.y(),
                              pose.position.z(),    pose.orientation.x(), pose.orientation.y(),
                              pose.orientation.z(), pose.orientation.w()};
    for (int i = 0; i < 8; ++i) {
      // Shortest text that reads back to the same double.
      const auto result = std::to_chars(buffer, buffer + sizeof(buffer), values[i]);
      if (i > 0) out += ' ';
      out.append(buffer, result.ptr);
    }
    out += '\n';
  }
  return out;
}

void writeTum(const std::filesystem::path& file, const Trajectory& trajectory) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw TrajectoryError(file.string() + ": cannot open for writing");
  out << formatTum(trajectory);
  out.close();
  if (!out) throw TrajectoryError(file.string() + ": write error");
}

Association associate(const Trajectory& gt, const Trajectory& est,
                      const AssociationOptions& options) {
  // As evo: walk the shorter trajectory (the estimate on a tie), look up the nearest stamp in the
  // longer one, with the same comparisons so that ties and borders come out alike.
  const bool est_longer = est.size() > gt.size();
  const Trajectory& shorter = est_longer ? gt : est;
  const Trajectory& longer = est_longer ? est : gt;
  const double max_diff = options.max_diff_s;
  std::vector<double> stamps(longer.size());
  for (size_t i = 0; i < longer.size(); ++i) stamps[i] = longer[i].stamp;
  const bool sorted = std::is_sorted(stamps.begin(), stamps.end());

  Association association;
  for (size_t i = 0; i < shorter.size() && !stamps.empty(); ++i) {
    const double stamp = shorter[i].stamp;
    size_t best = 0;
    if (sorted) {
      if (stamp < stamps.front() - max_diff || stamp > stamps.back() + max_diff) continue;
      size_t upper = std::upper_bound(stamps.begin(), stamps.end(), stamp) - stamps.begin();
      if (upper >= stamps.size()) upper = stamps.size() - 1;
      const double diff_ub = stamps[upper] - stamp;
      const double diff_lb =
          upper > 0 ? stamp - stamps[upper - 1] : std::numeric_limits<double>::infinity();
      if (diff_ub <= max_diff && diff_ub < diff_lb) {
        best = upper;
      } else if (diff_lb <= max_diff && diff_lb <= diff_ub) {
        best = upper - 1;
      } else {
        continue;
      }
    } else {
      double best_diff = std::numeric_limits<double>::infinity();
      for (size_t j = 0; j < stamps.size(); ++j) {
        const double diff = std::abs(stamps[j] - stamp);
        if (diff < best_diff) best_diff = diff, best = j;
      }
      if (!(best_diff <= max_diff)) continue;
    }
    association.gt.push_back(est_longer ? i : best);
    association.est.push_back(est_longer ? best : i);
  }
  return association;
}

const char* alignmentName(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
  }
  return "?";
}

Similarity umeyama(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to,
                   bool with_scale) {
  if (from.size() != to.size())
    throw TrajectoryError("alignment: " + std::to_string(from.size()) + " and " +
                          std::to_string(to.size()) + " points");
  if (from.empty()) throw TrajectoryError("alignment: no points");
  const double n = static_cast<double>(from.size());
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) mean_from += from[i], mean_to += to[i];
  mean_from /= n;
  mean_to /= n;
  double variance_from = 0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    variance_from += (from[i] - mean_from).squaredNorm();
    covariance += (to[i] - mean_to) * (from[i] - mean_from).transpose();
  }
  variance_from /= n;
  covariance /= n;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  // evo's test, an absolute epsilon: a trajectory on a line (rank 1) cannot be aligned.
  if ((d.array() > std::numeric_limits<double>::epsilon()).count() < 2)
    throw TrajectoryError("alignment: degenerate point set (all on a line or a point)");
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;  // no mirror
  Similarity result;
  result.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  result.scale = with_scale ? (d.asDiagonal() * s).trace() / variance_from : 1.0;
  result.translation = mean_to - result.scale * result.rotation * mean_from;
  return result;
}

Trajectory transformed(const Trajectory& trajectory, const Similarity& s) {
  Trajectory out = trajectory;
  const Eigen::Quaterniond q(s.rotation);
  for (StampedPose& pose : out) {
    pose.position = s.rotation * (s.scale * pose.position) + s.translation;
    pose.orientation = (q * pose.orientation).normalized();
  }
  return out;
}

ErrorStats errorStats(std::vector<double> errors) {
  ErrorStats stats;
  stats.count = errors.size();
  if (errors.empty()) {
    stats.rmse = stats.mean = stats.median = stats.std = stats.min = stats.max = kNan;
    return stats;
  }
  const double n = static_cast<double>(errors.size());
  double sum = 0, sum_squares = 0;
  for (double e : errors) sum += e, sum_squares += e * e;
  stats.mean = sum / n;
  stats.rmse = std::sqrt(sum_squares / n);
  double deviation = 0;
  for (double e : errors) deviation += (e - stats.mean) * (e - stats.mean);
  stats.std = std::sqrt(deviation / n);  // two passes: no cancellation when std << mean
  const auto [min, max] = std::minmax_element(errors.begin(), errors.end());
  stats.min = *min;
  stats.max = *max;
  stats.median = median(std::move(errors));
  return stats;
}

double rotationAngleDeg(const Eigen::Matrix3d& r) {
  // atan2 of sin and cos: acos((trace - 1) / 2) alone loses half the digits near 0 and 180.
  const Eigen::Vector3d axis(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  const double angle = std::atan2(0.5 * axis.norm(), 0.5 * (r.trace() - 1));
  return angle * 180.0 / std::numbers::pi;
}

double pathLength(const Trajectory& trajectory) {
  double length = 0;
  for (size_t i = 1; i < trajectory.size(); ++i)
    length += (trajectory[i].position - trajectory[i - 1].position).norm();
  return length;
}

ErrorStats absoluteTrajectoryError(const Trajectory& gt, const Trajectory& est) {
  requireSameLength(gt, est, "ATE");
  std::vector<double> errors(gt.size());
  for (size_t i = 0; i < gt.size(); ++i) errors[i] = (est[i].position - gt[i].position).norm();
  return errorStats(std::move(errors));
}

RpeResult relativePoseError(const Trajectory& gt, const Trajectory& est,
                            const RpeOptions& options) {
  requireSameLength(gt, est, "RPE");
  // evo's filter_pairs_by_path, consecutive pairs: a new pair ends where the path walked since
  // the last one reaches delta (no carry-over of the excess).
  const Trajectory& path = options.pairs_from_reference ? gt : est;
  std::vector<size_t> ids;
  if (!path.empty()) ids.push_back(0);
  double walked = 0;
  for (size_t i = 1; i < path.size(); ++i) {
    walked += (path[i].position - path[i - 1].position).norm();
    if (walked >= options.delta_m) {
      ids.push_back(i);
      walked = 0;
    }
  }
  std::vector<double> translation, rotation, rotation_part;
  for (size_t k = 1; k < ids.size(); ++k) {
    const size_t i = ids[k - 1], j = ids[k];
    const Motion e = motionError(between(gt[i], gt[j]), between(est[i], est[j]));
    translation.push_back(e.translation.norm());
    rotation.push_back(rotationAngleDeg(e.rotation));
    rotation_part.push_back((e.rotation - Eigen::Matrix3d::Identity()).norm());
  }
  return {errorStats(std::move(translation)), errorStats(std::move(rotation)),
          errorStats(std::move(rotation_part))};
}

RelativeErrors relativeErrors(const Trajectory& gt, const Trajectory& est,
                              const RelativeErrorOptions& options) {
  requireSameLength(gt, est, "relative errors");
  std::vector<double> distance(gt.size(), 0.0);  // along the ground truth, from its start
  for (size_t i = 1; i < gt.size(); ++i)
    distance[i] = distance[i - 1] + (gt[i].position - gt[i - 1].position).norm();
  const double total = distance.empty() ? 0.0 : distance.back();

  RelativeErrors result;
  std::vector<double> all_rte, all_rre;
  for (double fraction : options.length_fractions) {
    SegmentErrors segments;
    segments.length_m = fraction * total;
    const double length = segments.length_m;
    const double tolerance = options.max_length_diff_fraction * length;
    std::vector<std::pair<size_t, size_t>> pairs;
    for (size_t i = 0; i < gt.size() && length > 0; ++i) {
      // The j >= i with |distance[j] - target| smallest, the earliest on a tie (distance is
      // non-decreasing: the candidates are the first at or past the target and the first of the
      // run just before it).
      const double target = distance[i] + length;
      const auto first = distance.begin() + static_cast<std::ptrdiff_t>(i);
      const auto at = std::lower_bound(first, distance.end(), target);
      size_t best = gt.size();
      double best_error = tolerance;
      if (at != first) {
        const auto run = std::lower_bound(first, at, *(at - 1));
        if (std::abs(*run - target) < best_error)
          best = run - distance.begin(), best_error = std::abs(*run - target);
      }
      if (at != distance.end() && std::abs(*at - target) < best_error) best = at - distance.begin();
      if (best < gt.size()) pairs.emplace_back(i, best);
    }
    if (pairs.size() >= 2) {  // rpg computes nothing from fewer than 2 segments
      for (const auto& [i, j] : pairs) {
        const Motion e = motionError(between(gt[i], gt[j]), between(est[i], est[j]));
        segments.rte_percent.push_back(e.translation.norm() / length * 100.0);
        segments.rre_deg_per_m.push_back(rotationAngleDeg(e.rotation) / length);
      }
    }
    all_rte.insert(all_rte.end(), segments.rte_percent.begin(), segments.rte_percent.end());
    all_rre.insert(all_rre.end(), segments.rre_deg_per_m.begin(), segments.rre_deg_per_m.end());
    segments.rte_percent_stats = errorStats(segments.rte_percent);
    segments.rre_deg_per_m_stats = errorStats(segments.rre_deg_per_m);
    result.per_length.push_back(std::move(segments));
  }
  result.median_rte_percent = median(std::move(all_rte));
  result.median_rre_deg_per_m = median(std::move(all_rre));
  return result;
}

Evaluation evaluate(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options) {
  Evaluation evaluation;
  evaluation.gt_poses = gt.size();
  evaluation.est_poses = est.size();
  evaluation.association = associate(gt, est, options.association);
  const Association& pairs = evaluation.association;
  if (pairs.gt.empty())
    throw TrajectoryError("no estimate pose is within " +
                          std::to_string(options.association.max_diff_s) +
                          " s of a ground truth stamp: nothing to evaluate");
  Trajectory gt_matched, est_matched;
  for (size_t k = 0; k < pairs.gt.size(); ++k) {
    gt_matched.push_back(gt[pairs.gt[k]]);
    est_matched.push_back(est[pairs.est[k]]);
  }
  if (options.alignment != Alignment::kNone) {
    std::vector<Eigen::Vector3d> from, to;
    for (size_t k = 0; k < gt_matched.size(); ++k) {
      from.push_back(est_matched[k].position);
      to.push_back(gt_matched[k].position);
    }
    evaluation.alignment = umeyama(from, to, options.alignment == Alignment::kSim3);
    est_matched = transformed(est_matched, evaluation.alignment);
  }
  evaluation.gt_path_length_m = pathLength(gt_matched);
  evaluation.est_path_length_m = pathLength(est_matched);
  evaluation.ate_m = absoluteTrajectoryError(gt_matched, est_matched);
  evaluation.rpe = relativePoseError(gt_matched, est_matched, options.rpe);
  evaluation.relative = relativeErrors(gt_matched, est_matched, options.relative);
  return evaluation;
}

}  // namespace lfslam::evaluation
