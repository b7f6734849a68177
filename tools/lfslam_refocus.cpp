// SPDX-License-Identifier: GPL-3.0-or-later
// lfslam-refocus: the light-field front-end on one snapshot from files: a Kalibr camchain, one
// image per camera and optional person masks; writes the static background's disparity and depth,
// the see-through refocused reference view and pictures of the intermediate results.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/calibration.h"
#include "pipeline/core/command_line.h"
#include "pipeline/core/config_reader.h"
#include "pipeline/core/pfm.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/segmentation/dnn/dnn_segmenter.h"

namespace {

namespace fs = std::filesystem;
using namespace lfslam;

constexpr const char* kDescription =
    "Runs the light-field front-end (static masks, support points, Delaunay prior, dense "
    "matching, post-processing, see-through refocus) on one snapshot of a calibrated camera "
    "array.";

constexpr const char* kOutputs = R"(Output files, in --out DIR (created):
  disparity.pfm         static-background disparity of the reference, px (generalized
                        disparity, -1 = invalid)
  depth.pfm             z-depth, m (0 = invalid)
  depth_mm.png          uint16 z-depth in mm (0 = invalid, 65535 = farther)
  disparity.png         the disparity colour-coded (black = invalid)
  refocused.png         the refocused reference view
  reference.png         the reference view, undistorted
  static_mask_camK.png  per view (calibration index K), 255 = static
  probability_camK.png  --segment: the network's person probability x 255
  unseen.png            255 = dynamic pixels whose background no view sees
  support_points.png    the reference with the support points coloured by disparity
                        (circles: reference, squares: other views)
  summary.txt           the one-line summary printed on stdout

--config FILE: YAML with any of: backend (opencl|cpu), opencl_device (auto|cpu|gpu|name),
mask_threshold, mask_dilation_px, cross_view (true: carry each view's people into the others,
for masks of a per-view segmenter), refocus (see_through|focal_plane), visibility_test
(true|false), visibility_margin (px), focal_depth_m, and a depth: section with the
DepthOptions keys (disp_min, disp_max, disp_step, sampling, beta, ...; docs/method.md).)";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a failure while running\n"
    "  2  bad usage or input (the message names the file or option)\n";

// Bad usage or input: exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Args {
  std::string camchain, folder, mask_folder, config, backend, out, cameras;
  std::vector<std::string> images, masks;
  int reference = -1;  // -1: the central camera
  bool segment = false;
};

void addOptions(CLI::App& app, Args& a) {
  app.add_option("--camchain", a.camchain, "Kalibr camchain.yaml of the array (cam0..camN-1)")
      ->required();
  CLI::Option* images = app.add_option(
      "--images", a.images,
      "one image per camera, in camera order: either all N cameras of the camchain or one per "
      "camera of --cameras, in that order; \"-\" marks a missing view");
  CLI::Option* folder = app.add_option(
      "--folder", a.folder,
      "the image files of DIR (png, jpg, bmp, tif, ppm, pgm), sorted by name, as for --images");
  images->excludes(folder);
  CLI::Option* masks = app.add_option(
      "--masks", a.masks,
      "person masks per image, 8-bit, same size as its image: 255 = dynamic, or a probability "
      "of \"dynamic\" scaled to 0..255 (dynamic where >= mask_threshold); \"-\" = nothing "
      "dynamic in that view (default: nothing dynamic anywhere)");
  CLI::Option* mask_folder = app.add_option("--mask-folder", a.mask_folder,
                                            "the mask files of DIR sorted by name, as for --masks");
  CLI::Option* segment = app.add_flag(
      "--segment", a.segment,
      "find the people with the person network (docs/segmentation.md; the model tools/setup "
      "writes) instead of mask files, and carry each view's people into the others "
      "(cross_view); writes probability_camK.png too");
  masks->excludes(mask_folder)->excludes(segment);
  mask_folder->excludes(segment);
  app.add_option("--cameras", a.cameras,
                 "calibration indices of the views to use, comma-separated (default: all)");
  app.add_option("--reference", a.reference,
                 "calibration index of the reference camera (default: the camera of --cameras "
                 "nearest to the array's centre)")
      ->check(nonNegativeInteger());
  app.add_option("--config", a.config, "front-end options, YAML (below)");
  app.add_option("--backend", a.backend, "overrides the config (default opencl)")
      ->check(oneOf({"opencl", "cpu"}));
  app.add_option("--out", a.out, "output folder (created; the files below)")->required();
}

// What CLI11 cannot say: one of --images and --folder is needed.
void checkArgs(const Args& a) {
  if (a.images.empty() == a.folder.empty()) throw UsageError("give one of --images and --folder");
}

std::vector<int> parseCameraList(const std::string& text, int calibration_size) {
  std::vector<int> cameras;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    int cam = -1;
    try {
      cam = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || cam < 0)
      throw UsageError("--cameras: '" + item + "' is not a camera index (list like 0,2,4)");
    if (cam >= calibration_size)
      throw UsageError("--cameras: camera " + std::to_string(cam) + " is not in the camchain (" +
                       std::to_string(calibration_size) + " cameras)");
    if (std::find(cameras.begin(), cameras.end(), cam) != cameras.end())
      throw UsageError("--cameras: camera " + std::to_string(cam) + " is listed twice");
    cameras.push_back(cam);
  }
  if (!text.empty() && text.back() == ',') throw UsageError("--cameras: trailing comma");
  if (cameras.size() < 2) throw UsageError("--cameras: at least 2 cameras are needed");
  return cameras;
}

// The camera of `cameras` whose centre is nearest the mean of their centres (ties: the first).
int centralCamera(const Calibration& calibration, const std::vector<int>& cameras) {
  std::vector<Eigen::Vector3d> centres;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int cam : cameras) {
    centres.push_back(calibration.transform(cam, 0).inverse().translation());  // in cam0's frame
    mean += centres.back();
  }
  mean /= static_cast<double>(cameras.size());
  size_t best = 0;
  for (size_t i = 1; i < cameras.size(); ++i)
    if ((centres[i] - mean).norm() < (centres[best] - mean).norm() - 1e-12) best = i;
  return cameras[best];
}

std::vector<std::string> imageFilesIn(const std::string& dir, const std::string& option) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw UsageError(option + " " + dir + ": not a folder");
  std::vector<std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" ||
                                ext == ".tif" || ext == ".tiff" || ext == ".ppm" || ext == ".pgm"))
      files.push_back(e.path().string());
  }
  if (ec) throw UsageError(option + " " + dir + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw UsageError(option + " " + dir + ": no image files in it");
  return files;
}

// Per view of `cameras`: the file given for it ("" = none), from a list for all cameras of the
// camchain or for the listed ones.
std::vector<std::string> filesPerView(const std::vector<std::string>& files,
                                      const std::vector<int>& cameras, int calibration_size,
                                      const std::string& what) {
  const size_t K = cameras.size(), N = static_cast<size_t>(calibration_size);
  std::vector<std::string> per_view(K);
  if (files.size() == K) {
    per_view = files;
  } else if (files.size() == N) {
    for (size_t k = 0; k < K; ++k) per_view[k] = files[static_cast<size_t>(cameras[k])];
  } else {
    throw UsageError(
        what + ": " + std::to_string(files.size()) + " files, expected " + std::to_string(N) +
        " (one per camera of the camchain)" +
        (K != N ? " or " + std::to_string(K) + " (one per camera of --cameras)" : std::string()));
  }
  for (std::string& f : per_view)
    if (f == "-") f.clear();
  return per_view;
}

FrontEndOptions readOptions(const std::string& file) {
  FrontEndOptions o;
  if (file.empty()) return o;
  ConfigReader cfg = ConfigReader::loadFile(file);
  std::string backend = "opencl", refocus = "see_through";
  cfg.readChoice("backend", backend, {"opencl", "cpu"});
  o.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
  cfg.read("opencl_device", o.compute.device);
  cfg.read("mask_threshold", o.mask_threshold, 1e-6, 1.0);
  cfg.read("mask_dilation_px", o.mask_dilation_px, 0, 1000);
  cfg.read("cross_view", o.completion.enabled);
  cfg.readChoice("refocus", refocus, {"see_through", "focal_plane"});
  o.refocus = refocus == "focal_plane" ? RefocusMode::kFocalPlane : RefocusMode::kSeeThrough;
  cfg.read("focal_depth_m", o.focal_depth_m, 1e-6, 1e6);
  cfg.read("visibility_test", o.visibility_test);
  cfg.read("visibility_margin", o.visibility_margin, 0.0f, 1000.0f);
  ConfigReader depth = cfg.child("depth");
  o.depth = readDepthOptions(depth);
  cfg.finish();
  return o;
}

cv::Mat readImage(const std::string& file, const CameraModel& camera, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw UsageError(what + " " + file + ": no such file");
  cv::Mat image = cv::imread(file, cv::IMREAD_COLOR);
  if (image.empty()) throw UsageError(what + " " + file + ": not a readable image");
  if (image.size() != camera.resolution)
    throw UsageError(what + " " + file + ": " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + ", but " + camera.label + " of the camchain is " +
                     std::to_string(camera.resolution.width) + "x" +
                     std::to_string(camera.resolution.height));
  return image;
}

cv::Mat readMask(const std::string& file, cv::Size size) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw UsageError("mask " + file + ": no such file");
  cv::Mat mask = cv::imread(file, cv::IMREAD_UNCHANGED);
  if (mask.empty()) throw UsageError("mask " + file + ": not a readable image");
  if (mask.depth() != CV_8U) throw UsageError("mask " + file + ": not 8-bit");
  if (mask.channels() == 3) cv::cvtColor(mask, mask, cv::COLOR_BGR2GRAY);
  if (mask.channels() == 4) cv::cvtColor(mask, mask, cv::COLOR_BGRA2GRAY);
  if (mask.size() != size)
    throw UsageError("mask " + file + ": " + std::to_string(mask.cols) + "x" +
                     std::to_string(mask.rows) + ", its image is " + std::to_string(size.width) +
                     "x" + std::to_string(size.height));
  return mask;
}

// Colour-coded disparity over [lo, hi], black where invalid.
cv::Mat colourDisparity(const cv::Mat& disparity, float lo, float hi) {
  cv::Mat scaled;
  disparity.convertTo(scaled, CV_8U, 255.0 / std::max(hi - lo, 1e-6f), -lo * 255.0 / (hi - lo));
  cv::Mat colour;
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar::all(0), disparity < 0);
  return colour;
}

cv::Mat drawSupportPoints(const cv::Mat& reference, const SupportPointSet& support, float lo,
                          float hi) {
  cv::Mat canvas;
  if (reference.channels() == 1)
    cv::cvtColor(reference, canvas, cv::COLOR_GRAY2BGR);
  else
    canvas = reference.clone();
  cv::Mat ramp(1, 256, CV_8UC1), lut;
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(i) = static_cast<uint8_t>(i);
  cv::applyColorMap(ramp, lut, cv::COLORMAP_TURBO);
  for (const SupportPoint& p : support.points) {
    const int level =
        std::clamp(static_cast<int>(std::lround(255 * (p.d - lo) / (hi - lo))), 0, 255);
    const cv::Vec3b c = lut.at<cv::Vec3b>(level);
    const cv::Scalar colour(c[0], c[1], c[2]);
    const cv::Point at(static_cast<int>(std::lround(p.u)), static_cast<int>(std::lround(p.v)));
    switch (p.source) {
      case SupportSource::kReference:
        cv::circle(canvas, at, 2, colour, cv::FILLED, cv::LINE_AA);
        break;
      case SupportSource::kOtherViews:
        cv::rectangle(canvas, at - cv::Point(2, 2), at + cv::Point(2, 2), colour, cv::FILLED);
        break;
      case SupportSource::kCorner:
        cv::drawMarker(canvas, at, colour, cv::MARKER_CROSS, 7, 1);
        break;
    }
  }
  return canvas;
}

void writeImage(const fs::path& file, const cv::Mat& image) {
  if (!cv::imwrite(file.string(), image))
    throw std::runtime_error(file.string() + ": cannot write the image");
}

int run(const Args& args) {
  checkArgs(args);
  FrontEndOptions options = readOptions(args.config);
  if (!args.backend.empty())
    options.backend = args.backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;

  std::error_code ec;
  if (!fs::is_regular_file(args.camchain, ec))
    throw UsageError("--camchain " + args.camchain + ": no such file");
  const Calibration calibration = Calibration::loadKalibr(args.camchain);
  std::vector<int> cameras(static_cast<size_t>(calibration.size()));
  for (int i = 0; i < calibration.size(); ++i) cameras[static_cast<size_t>(i)] = i;
  if (!args.cameras.empty()) cameras = parseCameraList(args.cameras, calibration.size());
  const int reference = args.reference >= 0 ? args.reference : centralCamera(calibration, cameras);
  if (std::find(cameras.begin(), cameras.end(), reference) == cameras.end())
    throw UsageError("--reference: camera " + std::to_string(reference) +
                     " is not one of the views used");

  std::optional<ArrayGeometry> geometry;
  try {
    geometry.emplace(calibration, cameras, reference);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--cameras/--reference: ") + e.what());
  }
  const int K = geometry->viewCount();

  const std::vector<std::string> image_files = filesPerView(
      !args.images.empty() ? args.images : imageFilesIn(args.folder, "--folder"), cameras,
      calibration.size(), !args.images.empty() ? "--images" : "--folder " + args.folder);
  FrontEndInput input;
  input.images.resize(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) {
    const std::string& file = image_files[static_cast<size_t>(k)];
    if (!file.empty())
      input.images[static_cast<size_t>(k)] = readImage(file, geometry->model(k), "image");
  }
  if (!args.masks.empty() || !args.mask_folder.empty()) {
    const std::vector<std::string> mask_files = filesPerView(
        !args.masks.empty() ? args.masks : imageFilesIn(args.mask_folder, "--mask-folder"), cameras,
        calibration.size(), !args.masks.empty() ? "--masks" : "--mask-folder " + args.mask_folder);
    input.dynamic_probability.resize(static_cast<size_t>(K));
    for (int k = 0; k < K; ++k) {
      const std::string& file = mask_files[static_cast<size_t>(k)];
      if (!file.empty())
        input.dynamic_probability[static_cast<size_t>(k)] = readMask(file, geometry->size(k));
    }
  }

  if (args.segment) {
    try {
      DnnSegmenter segmenter{DnnSegmenterOptions{}};
      input.dynamic_probability = segmenter.probabilities(input.images);
    } catch (const SegmentationError& e) {
      throw UsageError(std::string("--segment: ") + e.what());
    }
    options.completion.enabled = true;
  }

  const fs::path dir(args.out);
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir))
    throw UsageError("--out " + args.out + ": cannot create the folder" +
                     (ec ? " (" + ec.message() + ")" : std::string()));
  // A file of an earlier run that this one does not write (no depth, fewer views) must not stay.
  for (const char* name :
       {"disparity.pfm", "depth.pfm", "depth_mm.png", "disparity.png", "refocused.png",
        "reference.png", "unseen.png", "support_points.png", "summary.txt"})
    fs::remove(dir / name, ec);
  for (int cam = 0; cam < calibration.size(); ++cam) {
    fs::remove(dir / ("static_mask_cam" + std::to_string(cam) + ".png"), ec);
    fs::remove(dir / ("probability_cam" + std::to_string(cam) + ".png"), ec);
  }

  std::unique_ptr<LightFieldFrontEnd> frontend;
  try {
    frontend = std::make_unique<LightFieldFrontEnd>(*geometry, options);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(args.config.empty() ? "options" : args.config) + ": " + e.what());
  } catch (const ComputeError& e) {
    throw std::runtime_error(std::string("OpenCL: ") + e.what() + " (try --backend cpu)");
  }
  const FrontEndOutput out = frontend->process(input);

  const DepthOptions& depth = options.depth;
  const bool have_depth = !out.disparity.empty();
  if (have_depth) {
    writePfm(dir / "disparity.pfm", out.disparity);
    writePfm(dir / "depth.pfm", out.depth);
    cv::Mat depth_mm;
    out.depth.convertTo(depth_mm, CV_16U, 1000.0);  // saturates at 65535
    writeImage(dir / "depth_mm.png", depth_mm);
    writeImage(dir / "disparity.png",
               colourDisparity(out.disparity, depth.disp_min, depth.disp_max));
  }
  if (!out.reference.empty()) {
    writeImage(dir / "reference.png", out.reference);
    writeImage(dir / "support_points.png",
               drawSupportPoints(out.reference, out.support, depth.disp_min, depth.disp_max));
  }
  if (!out.refocused.empty()) writeImage(dir / "refocused.png", out.refocused);
  if (!out.unseen.empty()) writeImage(dir / "unseen.png", out.unseen);
  for (size_t k = 0; k < out.static_masks.size(); ++k)
    writeImage(dir / ("static_mask_cam" + std::to_string(cameras[k]) + ".png"),
               out.static_masks[k]);
  if (args.segment)
    for (size_t k = 0; k < input.dynamic_probability.size(); ++k) {
      if (input.dynamic_probability[k].empty()) continue;
      cv::Mat p8;
      input.dynamic_probability[k].convertTo(p8, CV_8U, 255.0);
      writeImage(dir / ("probability_cam" + std::to_string(cameras[k]) + ".png"), p8);
    }

  int valid = 0, corners = 0;
  if (have_depth) valid = cv::countNonZero(out.disparity >= 0);
  for (const SupportPoint& p : out.support.points) corners += p.source == SupportSource::kCorner;
  const cv::Size ref_size = geometry->size(geometry->referenceView());
  char line[1024];
  std::snprintf(
      line, sizeof line,
      "lfslam-refocus: K=%d reference=cam%d backend=%s | support %zu (reference %d, other views "
      "%d, corners %d; %d candidates) prior=%s | valid depth %.1f %% unseen %d px | conditions=%s "
      "| ms: undistort %.1f masks %.1f descriptors %.1f support %.1f prior %.1f dense %.1f "
      "post %.1f refocus %.1f total %.1f",
      K, reference, frontend->backendName().c_str(), out.support.points.size(),
      out.support.from_reference, out.support.from_other_views, corners, out.support.candidates,
      out.prior.grid.empty()           ? "none"
      : out.prior.plane_sweep_fallback ? "plane_sweep"
                                       : "delaunay",
      100.0 * valid / std::max(1, ref_size.area()),
      out.unseen.empty() ? 0 : cv::countNonZero(out.unseen),
      out.conditions ? conditionNames(out.conditions).c_str() : "none", out.timings.undistort,
      out.timings.masks, out.timings.descriptors, out.timings.support, out.timings.prior,
      out.timings.dense, out.timings.postprocess, out.timings.refocus, out.timings.total());
  std::ofstream(dir / "summary.txt") << line << "\n";
  std::cout << line << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto app = makeCommandLine("lfslam-refocus", kDescription, kExitCodes);
  app->footer(std::string(kOutputs) + "\n\n" + app->get_footer());
  Args args;
  addOptions(*app, args);
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  try {
    return run(args);
  } catch (const UsageError& e) {
    std::cerr << "lfslam-refocus: " << e.what() << "\n";
    return 2;
  } catch (const ConfigError& e) {
    std::cerr << "lfslam-refocus: " << e.what() << "\n";
    return 2;
  } catch (const CalibrationError& e) {
    std::cerr << "lfslam-refocus: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lfslam-refocus: " << e.what() << "\n";
    return 1;
  }
}
