// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam-eval: an estimated trajectory against ground truth, both TUM files: ATE, evo's RPE per
// metre and rpg_trajectory_evaluation's relative errors (docs/evaluation.md); optionally a
// top-view plot and the figures as JSON.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/command_line.h"
#include "pipeline/evaluation/trajectory.h"

namespace {

using namespace lfslam::evaluation;

constexpr const char* kDescription =
    "Compares an estimated trajectory with the ground truth; both are TUM files, one pose a "
    "line: \"t tx ty tz qx qy qz qw\" (seconds, metres, world-from-body quaternion), '#' starts "
    "a comment. Prints ATE, evo's RPE per metre and rpg_trajectory_evaluation's relative "
    "errors.";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a failure while evaluating\n"
    "  2  a bad command line or input (the message names the file or option)\n";

// Bad input: exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Args {
  std::string gt, est, plot, json;
  EvaluationOptions options;
};

void addOptions(CLI::App& app, Args& a) {
  app.add_option("--gt", a.gt, "ground truth trajectory")->required();
  app.add_option("--est", a.est, "estimated trajectory")->required();
  const std::map<std::string, Alignment> alignments = {
      {"se3", Alignment::kSe3}, {"sim3", Alignment::kSim3}, {"none", Alignment::kNone}};
  lfslam::addChoice(app, "--align", a.options.alignment, alignments,
                    "alignment of the estimate onto the ground truth before the errors: se3 "
                    "(rotation and translation, the default), sim3 (and scale, for monocular "
                    "estimates) or none");
  app.add_option("--max-diff", a.options.association.max_diff_s,
                 "largest stamp difference of an associated pair, s (default 0.02)")
      ->check(lfslam::positiveNumber());
  app.add_option("--delta", a.options.rpe.delta_m,
                 "path length between the poses of an RPE pair, m (default 1)")
      ->check(lfslam::positiveNumber());
  app.add_option("--plot", a.plot, "draws the x-y top view: the truth and the aligned estimate");
  app.add_option("--json", a.json, "writes every figure at full precision");
}

std::string number(double v, int precision) {
  if (std::isnan(v)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", precision, v);
  return buffer;
}

void printStats(std::ostream& out, const char* name, const ErrorStats& s, const char* unit) {
  out << "  " << name << " (" << unit << ", " << s.count << "):"
      << " rmse " << number(s.rmse, 6) << "  mean " << number(s.mean, 6) << "  median "
      << number(s.median, 6) << "  std " << number(s.std, 6) << "  min " << number(s.min, 6)
      << "  max " << number(s.max, 6) << "\n";
}

// Non-finite figures (no pairs, no segments) become null.
nlohmann::json json(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
nlohmann::json json(const ErrorStats& s) {
  return {{"count", s.count},         {"rmse", json(s.rmse)}, {"mean", json(s.mean)},
          {"median", json(s.median)}, {"std", json(s.std)},   {"min", json(s.min)},
          {"max", json(s.max)}};
}

std::string toJson(const Args& a, const Evaluation& e) {
  nlohmann::json per_length = nlohmann::json::array();
  for (const SegmentErrors& s : e.relative.per_length)
    per_length.push_back({{"length_m", json(s.length_m)},
                          {"rte_percent", json(s.rte_percent_stats)},
                          {"rre_deg_per_m", json(s.rre_deg_per_m_stats)}});
  const nlohmann::json out = {{"gt", a.gt},
                              {"est", a.est},
                              {"align", alignmentName(a.options.alignment)},
                              {"max_diff_s", json(a.options.association.max_diff_s)},
                              {"gt_poses", e.gt_poses},
                              {"est_poses", e.est_poses},
                              {"matched", e.association.gt.size()},
                              {"gt_path_length_m", json(e.gt_path_length_m)},
                              {"est_path_length_m", json(e.est_path_length_m)},
                              {"scale", json(e.alignment.scale)},
                              {"ate_m", json(e.ate_m)},
                              {"rpe",
                               {{"delta_m", json(a.options.rpe.delta_m)},
                                {"translation_m", json(e.rpe.translation_m)},
                                {"rotation_deg", json(e.rpe.rotation_deg)},
                                {"rotation_part", json(e.rpe.rotation_part)}}},
                              {"relative",
                               {{"median_rte_percent", json(e.relative.median_rte_percent)},
                                {"median_rre_deg_per_m", json(e.relative.median_rre_deg_per_m)},
                                {"per_length", per_length}}}};
  return out.dump(2) + "\n";
}

// A round step (1, 2 or 5 times a power of ten) near `span / count`.
double niceStep(double span, double count) {
  const double raw = span / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= raw) return m * power;
  return 10 * power;
}

void drawPlot(const std::string& file, const Trajectory& gt, const Trajectory& est,
              const std::string& title) {
  constexpr int kWidth = 1000, kHeight = 800, kLeft = 90, kRight = 30, kTop = 50, kBottom = 60;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Trajectory* t : {&gt, &est})
    for (const StampedPose& p : *t) {
      x0 = std::min(x0, p.position.x()), x1 = std::max(x1, p.position.x());
      y0 = std::min(y0, p.position.y()), y1 = std::max(y1, p.position.y());
    }
  const double span = std::max({x1 - x0, y1 - y0, 1e-6});
  const double pad = 0.05 * span;
  x0 -= pad, x1 += pad, y0 -= pad, y1 += pad;
  // One scale for both axes so that the top view is not distorted.
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  const double scale = std::min(plot_w / (x1 - x0), plot_h / (y1 - y0));
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  auto pixel = [&](double x, double y) {
    return cv::Point2d(kLeft + plot_w / 2 + (x - cx) * scale, kTop + plot_h / 2 - (y - cy) * scale);
  };
  const double vx0 = cx - plot_w / 2 / scale, vx1 = cx + plot_w / 2 / scale;
  const double vy0 = cy - plot_h / 2 / scale, vy1 = cy + plot_h / 2 / scale;

  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar grid(225, 225, 225), axis(0, 0, 0), text(40, 40, 40);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  const double step = niceStep(std::max(vx1 - vx0, vy1 - vy0), 8);
  char label[32];
  for (double x = std::ceil(vx0 / step) * step; x <= vx1; x += step) {
    const cv::Point2d p = pixel(x, vy0);
    cv::line(image, {int(p.x), kTop}, {int(p.x), kHeight - kBottom}, grid, 1);
    std::snprintf(label, sizeof(label), "%g", std::abs(x) < step / 2 ? 0.0 : x);
    cv::putText(image, label, {int(p.x) - 15, kHeight - kBottom + 20}, font, 0.45, text, 1,
                cv::LINE_AA);
  }
  for (double y = std::ceil(vy0 / step) * step; y <= vy1; y += step) {
    const cv::Point2d p = pixel(vx0, y);
    cv::line(image, {kLeft, int(p.y)}, {kWidth - kRight, int(p.y)}, grid, 1);
    std::snprintf(label, sizeof(label), "%g", std::abs(y) < step / 2 ? 0.0 : y);
    cv::putText(image, label, {kLeft - 50, int(p.y) + 5}, font, 0.45, text, 1, cv::LINE_AA);
  }
  cv::rectangle(image, {kLeft, kTop}, {kWidth - kRight, kHeight - kBottom}, axis, 1);
  cv::putText(image, "x (m)", {kLeft + int(plot_w / 2) - 20, kHeight - 15}, font, 0.55, axis, 1,
              cv::LINE_AA);
  // Above the axis, clear of the tick labels.
  cv::putText(image, "y (m)", {kLeft - 55, kTop - 8}, font, 0.55, axis, 1, cv::LINE_AA);
  cv::putText(image, title, {kLeft + 20, 30}, font, 0.55, axis, 1, cv::LINE_AA);

  const cv::Scalar gt_colour(60, 60, 60), est_colour(30, 90, 230);  // BGR: grey, orange-red
  auto polyline = [&](const Trajectory& t, const cv::Scalar& colour, int thickness) {
    for (size_t i = 1; i < t.size(); ++i)
      cv::line(image, pixel(t[i - 1].position.x(), t[i - 1].position.y()),
               pixel(t[i].position.x(), t[i].position.y()), colour, thickness, cv::LINE_AA);
  };
  polyline(gt, gt_colour, 2);
  polyline(est, est_colour, 1);

  // Legend, top left inside the plot.
  const int lx = kLeft + 15, ly = kTop + 20;
  cv::rectangle(image, {lx - 8, ly - 14}, {lx + 215, ly + 32}, cv::Scalar(255, 255, 255), -1);
  cv::rectangle(image, {lx - 8, ly - 14}, {lx + 215, ly + 32}, grid, 1);
  cv::line(image, {lx, ly - 4}, {lx + 30, ly - 4}, gt_colour, 2, cv::LINE_AA);
  cv::putText(image, "ground truth", {lx + 40, ly}, font, 0.45, text, 1, cv::LINE_AA);
  cv::line(image, {lx, ly + 18}, {lx + 30, ly + 18}, est_colour, 2, cv::LINE_AA);
  cv::putText(image, "estimate (aligned)", {lx + 40, ly + 22}, font, 0.45, text, 1, cv::LINE_AA);

  // Scale bar, bottom right inside the plot: about a fifth of the width.
  const double bar_m = niceStep(plot_w / scale, 5);
  const int bar_px = static_cast<int>(std::lround(bar_m * scale));
  const int bx = kWidth - kRight - 20 - bar_px, by = kHeight - kBottom - 20;
  cv::line(image, {bx, by}, {bx + bar_px, by}, axis, 3);
  cv::line(image, {bx, by - 6}, {bx, by + 6}, axis, 1);
  cv::line(image, {bx + bar_px, by - 6}, {bx + bar_px, by + 6}, axis, 1);
  std::snprintf(label, sizeof(label), "%g m", bar_m);
  cv::putText(image, label, {bx + bar_px / 2 - 20, by - 10}, font, 0.5, axis, 1, cv::LINE_AA);

  bool written = false;
  try {
    written = cv::imwrite(file, image);
  } catch (const cv::Exception&) {
    written = false;
  }
  if (!written) throw UsageError(file + ": cannot write the plot (a .png path in a folder)");
}

int run(const Args& a) {
  Trajectory gt, est;
  Evaluation e;
  try {
    gt = readTum(a.gt);
    est = readTum(a.est);
    e = evaluate(gt, est, a.options);
  } catch (const TrajectoryError& error) {
    throw UsageError(error.what());
  }

  std::ostream& out = std::cout;
  out << "ground truth " << a.gt << ": " << e.gt_poses << " poses; estimate " << a.est << ": "
      << e.est_poses << " poses; " << e.association.gt.size() << " associated (max diff "
      << number(a.options.association.max_diff_s, 6) << " s)\n";
  out << "path length: ground truth " << number(e.gt_path_length_m, 6) << " m, estimate "
      << number(e.est_path_length_m, 6) << " m (aligned); alignment "
      << alignmentName(a.options.alignment);
  if (a.options.alignment == Alignment::kSim3) out << ", scale " << number(e.alignment.scale, 8);
  out << "\n";
  out << "ATE, translation:\n";
  printStats(out, "ate", e.ate_m, "m");
  out << "RPE over " << number(a.options.rpe.delta_m, 6)
      << " m of path (evo_rpe --delta_unit m):\n";
  printStats(out, "translation", e.rpe.translation_m, "m");
  printStats(out, "rotation", e.rpe.rotation_deg, "deg");
  out << "relative errors over sub-trajectories (rpg_trajectory_evaluation):\n";
  for (const SegmentErrors& s : e.relative.per_length)
    out << "  " << number(s.length_m, 6) << " m (" << s.rte_percent.size()
        << " segments): RTE median " << number(s.rte_percent_stats.median, 6) << " %  mean "
        << number(s.rte_percent_stats.mean, 6) << " %;  RRE median "
        << number(s.rre_deg_per_m_stats.median, 6) << " deg/m  mean "
        << number(s.rre_deg_per_m_stats.mean, 6) << " deg/m\n";
  out << "  all lengths: RTE median " << number(e.relative.median_rte_percent, 6)
      << " %;  RRE median " << number(e.relative.median_rre_deg_per_m, 6) << " deg/m\n";

  if (!a.json.empty()) {
    std::ofstream file(a.json);
    file << toJson(a, e);
    file.close();
    if (!file) throw UsageError(a.json + ": cannot write the JSON figures");
  }
  if (!a.plot.empty()) {
    const std::string title = "ATE rmse " + number(e.ate_m.rmse, 4) + " m (" +
                              alignmentName(a.options.alignment) + "-aligned), " +
                              std::to_string(e.association.gt.size()) + " poses";
    drawPlot(a.plot, gt, transformed(est, e.alignment), title);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto app = lfslam::makeCommandLine("lfslam-eval", kDescription, kExitCodes);
  Args args;
  addOptions(*app, args);
  if (const int status = lfslam::parseCommandLine(*app, argc, argv); status >= 0) return status;
  try {
    return run(args);
  } catch (const UsageError& error) {
    std::cerr << "lfslam-eval: " << error.what() << "\n(lfslam-eval --help for the usage)\n";
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "lfslam-eval: " << error.what() << "\n";
    return 1;
  }
}
