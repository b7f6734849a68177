// SPDX-License-Identifier: GPL-3.0-or-later
// bench_hci: the light-field front-end on real images with ground truth, the centre row of the HCI
// 4D Light Field Benchmark's "antinous" (test/data/hci_antinous_row4, README.md there).
//  1. Depth: for K = 5 wide (Cam036,038,040,042,044), K = 5 narrow (Cam038..042) and K = 9, the
//     front-end's disparity of the centre view in the benchmark's convention, scored with HCI's
//     BadPix(0.07) and MSE x 100 (15 px border ignored); beside it OpenCV's StereoSGBM on
//     Cam040/Cam044.
//  2. See-through: textured person-shaped occluders pasted consistently into every view in front of
//     the scene (with their masks); the original views are the truth. PSNR of the refocused centre
//     view inside the occluders where some view sees the background, against the equal-weight
//     refocus at the true disparity and OpenCV's Telea inpainting.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "pipeline/core/calibration.h"
#include "pipeline/core/command_line.h"
#include "pipeline/core/config_reader.h"
#include "pipeline/core/pfm.h"
#include "pipeline/frontend/light_field_frontend.h"
#include "pipeline/refocus/see_through_refocus.h"

namespace {

namespace fs = std::filesystem;
using namespace lfslam;

constexpr const char* kDescription =
    "Depth and see-through figures of the front-end on the HCI 'antinous' centre row; with "
    "--score-refocus DIR only the score of DIR/refocused.png and DIR/unseen.png.";

constexpr const char* kExitCodes =
    "  0  done\n"
    "  1  a failure while running\n"
    "  2  a bad command line, config or light field\n";

// README.md of the data: Z = 5.12 / (d + 5) m for the benchmark's disparity d (px per view step).
constexpr double kHciDepthScale = 5.12;
constexpr double kHciShift = 5;
constexpr int kBorder = 15;
constexpr double kBadPixThreshold = 0.07;
constexpr int kCentreCamera = 4;  // Cam040
constexpr int kRowCameras = 9;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Setup {
  const char* key;
  const char* name;
  std::vector<int> cameras;
  bool unit_baseline;  // uses --config-unit
};

const std::vector<Setup> kSetups = {
    {"wide", "K=5 wide", {0, 2, 4, 6, 8}, false},
    {"narrow", "K=5 narrow", {2, 3, 4, 5, 6}, true},
    {"nine", "K=9", {0, 1, 2, 3, 4, 5, 6, 7, 8}, true},
};

// The same keys as lfslam-refocus --config.
FrontEndOptions readOptions(const std::string& file) {
  FrontEndOptions o;
  ConfigReader cfg = ConfigReader::loadFile(file);
  std::string backend = "opencl", refocus = "see_through";
  cfg.readChoice("backend", backend, {"opencl", "cpu"});
  o.backend = backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
  cfg.read("opencl_device", o.compute.device);
  cfg.read("mask_threshold", o.mask_threshold, 1e-6, 1.0);
  cfg.read("mask_dilation_px", o.mask_dilation_px, 0, 1000);
  cfg.readChoice("refocus", refocus, {"see_through", "focal_plane"});
  o.refocus = refocus == "focal_plane" ? RefocusMode::kFocalPlane : RefocusMode::kSeeThrough;
  cfg.read("focal_depth_m", o.focal_depth_m, 1e-6, 1e6);
  ConfigReader depth = cfg.child("depth");
  o.depth = readDepthOptions(depth);
  cfg.finish();
  return o;
}

struct LightField {
  Calibration calibration;
  std::vector<cv::Mat> views;  // Cam036..Cam044 = cam0..cam8, BGR
  cv::Mat gt;                  // disparity of Cam040, px per view step
};

LightField loadLightField(const fs::path& dir) {
  LightField lf;
  lf.calibration = Calibration::loadKalibr(dir / "camchain.yaml");
  for (int i = 0; i < kRowCameras; ++i) {
    const fs::path file = dir / ("input_Cam0" + std::to_string(36 + i) + ".png");
    cv::Mat image = cv::imread(file.string(), cv::IMREAD_COLOR);
    if (image.empty()) throw UsageError(file.string() + ": cannot read the image");
    lf.views.push_back(image);
  }
  lf.gt = readPfm(dir / "gt_disp_lowres.pfm");
  return lf;
}

// Our generalized disparity <-> the benchmark's, through metric depth.
double hciFromOurs(const ArrayGeometry& g, double d) {
  return kHciDepthScale / g.depthOf(d) - kHciShift;
}
double oursFromHci(const ArrayGeometry& g, double d_hci) {
  return g.disparityOf(kHciDepthScale / (d_hci + kHciShift));
}

// The benchmark's disparity of our output; NaN where invalid.
cv::Mat toHci(const ArrayGeometry& g, const cv::Mat& disparity) {
  cv::Mat out(disparity.size(), CV_32FC1);
  for (int v = 0; v < disparity.rows; ++v)
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      out.at<float>(v, u) =
          d > 0 ? static_cast<float>(hciFromOurs(g, d)) : std::numeric_limits<float>::quiet_NaN();
    }
  return out;
}

// Fills NaN pixels from the farther (smaller) of their nearest valid row neighbours, the usual
// background fill of stereo benchmarks; rows with no valid pixel get the image's smallest value.
// Returns the number of pixels filled.
int fillInvalid(cv::Mat& d) {
  int filled = 0;
  float global_min = std::numeric_limits<float>::infinity();
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u)
      if (!std::isnan(d.at<float>(v, u))) global_min = std::min(global_min, d.at<float>(v, u));
  if (!std::isfinite(global_min)) global_min = 0;
  for (int v = 0; v < d.rows; ++v) {
    float* row = d.ptr<float>(v);
    std::vector<float> left(static_cast<size_t>(d.cols)), right(static_cast<size_t>(d.cols));
    float last = std::numeric_limits<float>::quiet_NaN();
    for (int u = 0; u < d.cols; ++u)
      left[static_cast<size_t>(u)] = std::isnan(row[u]) ? last : (last = row[u]);
    last = std::numeric_limits<float>::quiet_NaN();
    for (int u = d.cols - 1; u >= 0; --u)
      right[static_cast<size_t>(u)] = std::isnan(row[u]) ? last : (last = row[u]);
    for (int u = 0; u < d.cols; ++u) {
      if (!std::isnan(row[u])) continue;
      const float l = left[static_cast<size_t>(u)], r = right[static_cast<size_t>(u)];
      row[u] =
          std::isnan(l) ? (std::isnan(r) ? global_min : r) : (std::isnan(r) ? l : std::min(l, r));
      ++filled;
    }
  }
  return filled;
}

struct DepthScores {
  double badpix = 0;  // %
  double mse100 = 0;
  int pixels = 0;
};

// HCI's metrics inside the 15 px border, over `mask` (255) when given.
DepthScores scoreDepth(const cv::Mat& d_hci, const cv::Mat& gt, const cv::Mat& mask = cv::Mat()) {
  DepthScores s;
  double bad = 0, se = 0;
  for (int v = kBorder; v < gt.rows - kBorder; ++v)
    for (int u = kBorder; u < gt.cols - kBorder; ++u) {
      if (!mask.empty() && !mask.at<uint8_t>(v, u)) continue;
      const double e = d_hci.at<float>(v, u) - gt.at<float>(v, u);
      bad += std::abs(e) > kBadPixThreshold;
      se += e * e;
      ++s.pixels;
    }
  if (s.pixels) {
    s.badpix = 100 * bad / s.pixels;
    s.mse100 = 100 * se / s.pixels;
  }
  return s;
}

// OpenCV's semi-global matcher on Cam040 (left) and Cam044 (right): I_44(x - 4 d) = I_40(x), so
// SGBM's disparity is 4 d, negative on the far wall.
cv::Mat sgbmHci(const LightField& lf, int* invalid) {
  constexpr int kBlock = 5, kChannels = 3, kSteps = 4;
  const cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      -16, 32, kBlock, 8 * kChannels * kBlock * kBlock, 32 * kChannels * kBlock * kBlock, 0, 0, 0,
      0, 0, cv::StereoSGBM::MODE_HH);
  cv::Mat disp16;
  sgbm->compute(lf.views[kCentreCamera], lf.views[kCentreCamera + kSteps], disp16);
  cv::Mat d(disp16.size(), CV_32FC1);
  const int invalid_value = (sgbm->getMinDisparity() - 1) * 16;
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) {
      const short s = disp16.at<short>(v, u);
      d.at<float>(v, u) =
          s <= invalid_value ? std::numeric_limits<float>::quiet_NaN() : s / (16.0f * kSteps);
    }
  *invalid = fillInvalid(d);
  return d;
}

// ---- Occluders ------------------------------------------------------------------------------

// A person-shaped, textured, fronto-parallel occluder: head (ellipse), neck and a body with
// rounded shoulders. Geometry in Cam040's pixels; in the view at step k (Cam040+k) it appears
// k * disparity px to the left, like the scene (I_k(x - k d) = I_40(x)).
struct Person {
  double x, y;       // head centre in Cam040, px
  double scale;      // 1: head 24 px wide, shoulders 56 px wide, 137 px tall
  double disparity;  // px per view step, larger than the scene's 2.69: in front of it
  cv::Vec3d colour;  // BGR base colour
  uint32_t seed;
};

const std::vector<Person> kPersons = {
    {70, 230, 1.0, 4.0, {60, 90, 200}, 1},    // on the left wall and floor
    {235, 245, 1.0, 7.0, {190, 120, 40}, 2},  // in front of the bust's chest
    {420, 140, 1.2, 4.5, {70, 170, 90}, 3},   // on the right wall
};

bool insidePerson(const Person& p, double x, double y) {
  const double lx = (x - p.x) / p.scale, ly = (y - p.y) / p.scale;
  if ((lx / 12) * (lx / 12) + (ly / 15) * (ly / 15) <= 1) return true;  // head
  if (std::abs(lx) <= 6 && ly >= 10 && ly <= 24) return true;           // neck
  // Body: the points within 12 px of the rectangle [-16, 16] x [32, 110] (rounded shoulders).
  const double dx = std::max(0.0, std::abs(lx) - 16);
  const double dy = std::max({0.0, 32 - ly, ly - 110});
  return dx * dx + dy * dy <= 144;
}

uint32_t hash3(uint32_t a, int32_t b, int32_t c) {
  uint32_t h = a * 0x9e3779b1u ^ static_cast<uint32_t>(b) * 0x85ebca77u ^
               static_cast<uint32_t>(c) * 0xc2b2ae3du;
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  h ^= h >> 15;
  return h;
}

// Value noise in [0, 1] on a 3 px lattice, bilinear: continuous, so that the sub-pixel shifts of
// the views sample one consistent texture.
double valueNoise(uint32_t seed, double x, double y) {
  constexpr double kCell = 3;
  const double fx = x / kCell, fy = y / kCell;
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const double tx = fx - ix, ty = fy - iy;
  auto at = [&](int i, int j) { return (hash3(seed, ix + i, iy + j) & 0xffff) / 65535.0; };
  return (1 - ty) * ((1 - tx) * at(0, 0) + tx * at(1, 0)) +
         ty * ((1 - tx) * at(0, 1) + tx * at(1, 1));
}

cv::Vec3b personTexture(const Person& p, double x, double y) {
  const double lx = x - p.x, ly = y - p.y;
  const double stripes = 0.5 + 0.5 * std::sin(2 * CV_PI * (0.8 * lx + 0.6 * ly) / 7.0);
  const double noise = valueNoise(p.seed, lx, ly);
  const double shade = 0.3 + 0.45 * stripes + 0.5 * noise;
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<uint8_t>(p.colour[c] * shade + 20 * noise);
  return out;
}

// Pastes the persons into the view at step k (nearer persons last); `mask` gets 255 on them.
void pastePersons(cv::Mat& view, cv::Mat& mask, int step) {
  mask = cv::Mat::zeros(view.size(), CV_8UC1);
  std::vector<const Person*> order;
  for (const Person& p : kPersons) order.push_back(&p);
  std::sort(order.begin(), order.end(),
            [](const Person* a, const Person* b) { return a->disparity < b->disparity; });
  for (const Person* p : order) {
    for (int y = 0; y < view.rows; ++y)
      for (int x = 0; x < view.cols; ++x) {
        const double xr = x + step * p->disparity;  // the person's point seen at x
        if (!insidePerson(*p, xr, y)) continue;
        view.at<cv::Vec3b>(y, x) = personTexture(*p, xr, y);
        mask.at<uint8_t>(y, x) = 255;
      }
  }
}

struct Occluded {
  std::vector<cv::Mat> views, masks;  // cam0..cam8
};

Occluded occlude(const LightField& lf) {
  Occluded o;
  for (int i = 0; i < kRowCameras; ++i) {
    cv::Mat view = lf.views[static_cast<size_t>(i)].clone(), mask;
    pastePersons(view, mask, i - kCentreCamera);
    o.views.push_back(view);
    o.masks.push_back(mask);
  }
  return o;
}

struct RefocusScores {
  double psnr = 0;
  int pixels = 0;
};

// PSNR of `image` against `truth` over `region` (255).
RefocusScores psnrIn(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& region) {
  RefocusScores s;
  double se = 0;
  for (int v = 0; v < truth.rows; ++v)
    for (int u = 0; u < truth.cols; ++u) {
      if (!region.at<uint8_t>(v, u)) continue;
      const cv::Vec3b a = image.at<cv::Vec3b>(v, u), b = truth.at<cv::Vec3b>(v, u);
      for (int c = 0; c < 3; ++c) se += (a[c] - b[c]) * (a[c] - b[c]);
      ++s.pixels;
    }
  const double mse = se / std::max(1, 3 * s.pixels);
  s.psnr = mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : std::numeric_limits<double>::infinity();
  return s;
}

// The baseline: every view of the setup averaged with equal weights, no masks, at the true
// background disparity of each reference pixel.
cv::Mat equalWeightRefocus(const ArrayGeometry& g, const std::vector<cv::Mat>& views,
                           const cv::Mat& gt) {
  const int ref = g.referenceView();
  const cv::Size size = g.size(ref);
  cv::Mat sum = cv::Mat::zeros(size, CV_32FC3), count = cv::Mat::zeros(size, CV_32FC1);
  for (int k = 0; k < g.viewCount(); ++k) {
    cv::Mat map_x(size, CV_32FC1), map_y(size, CV_32FC1), inside(size, CV_8UC1);
    for (int v = 0; v < size.height; ++v)
      for (int u = 0; u < size.width; ++u) {
        const float d = static_cast<float>(oursFromHci(g, gt.at<float>(v, u)));
        const cv::Point2f p = g.warp(k, ref).apply(static_cast<float>(u), static_cast<float>(v), d);
        map_x.at<float>(v, u) = p.x;
        map_y.at<float>(v, u) = p.y;
        inside.at<uint8_t>(v, u) =
            p.x >= 0 && p.y >= 0 && p.x <= g.size(k).width - 1 && p.y <= g.size(k).height - 1 ? 255
                                                                                              : 0;
      }
    cv::Mat warped, warped_f;
    cv::remap(views[static_cast<size_t>(k)], warped, map_x, map_y, cv::INTER_LINEAR,
              cv::BORDER_REPLICATE);
    warped.convertTo(warped_f, CV_32FC3);
    cv::add(sum, warped_f, sum, inside);
    cv::add(count, 1.0, count, inside);
  }
  cv::Mat out(size, CV_8UC3);
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u) {
      const float n = std::max(1.0f, count.at<float>(v, u));
      const cv::Vec3f s = sum.at<cv::Vec3f>(v, u);
      out.at<cv::Vec3b>(v, u) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(s[0] / n), cv::saturate_cast<uint8_t>(s[1] / n),
                    cv::saturate_cast<uint8_t>(s[2] / n));
    }
  return out;
}

cv::Mat colourHci(const cv::Mat& d_hci) {
  cv::Mat scaled, colour;
  d_hci.convertTo(scaled, CV_8U, 255.0 / 6.0, 3.2 * 255.0 / 6.0);  // -3.2 .. 2.8
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  return colour;
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

struct Args {
  fs::path data = fs::path(LFSLAM_SOURCE_DIR) / "test/data/hci_antinous_row4";
  std::string config = std::string(LFSLAM_SOURCE_DIR) + "/tools/bench/hci.yaml";
  std::string config_unit = std::string(LFSLAM_SOURCE_DIR) + "/tools/bench/hci_unit.yaml";
  std::string backend, only, write, score;
  bool sgbm = true, see_through = true;
};

void addOptions(CLI::App& app, Args& a) {
  app.add_option("--data", a.data, "the light field (default: test/data/hci_antinous_row4)");
  app.add_option("--config", a.config,
                 "front-end config of K = 5 wide (default: tools/bench/hci.yaml)");
  app.add_option("--config-unit", a.config_unit,
                 "front-end config of K = 5 narrow and K = 9, whose unit baseline is half as "
                 "long, so all disparities are half as large (default: tools/bench/hci_unit.yaml)");
  app.add_option("--backend", a.backend, "overrides the configs' backend")
      ->check(oneOf({"opencl", "cpu"}));
  std::vector<std::string> setups;
  for (const Setup& s : kSetups) setups.push_back(s.key);
  app.add_option("--only", a.only, "run one setup")->check(oneOf(setups));
  app.add_flag_callback(
      "--no-sgbm", [&a] { a.sgbm = false; }, "leave out OpenCV's StereoSGBM");
  app.add_flag_callback(
      "--no-see-through", [&a] { a.see_through = false; }, "leave out the see-through table");
  app.add_option("--write", a.write,
                 "save the occluded views (DIR/views), their masks (DIR/masks) and the pictures "
                 "of every setup, for the docs and for lfslam-refocus");
  app.add_option("--score-refocus", a.score,
                 "score DIR/refocused.png and DIR/unseen.png (lfslam-refocus --out DIR on the "
                 "views and masks --write saved) like the see-through table");
}

// --write: the occluded views and their masks, the truth and its disparity.
void writeOccludedViews(const Args& args, const Occluded& occ, const LightField& lf) {
  fs::create_directories(fs::path(args.write) / "views");
  fs::create_directories(fs::path(args.write) / "masks");
  for (int i = 0; i < kRowCameras; ++i) {
    const std::string name = "cam" + std::to_string(i) + ".png";
    cv::imwrite((fs::path(args.write) / "views" / name).string(),
                occ.views[static_cast<size_t>(i)]);
    cv::imwrite((fs::path(args.write) / "masks" / name).string(),
                occ.masks[static_cast<size_t>(i)]);
  }
  cv::imwrite((fs::path(args.write) / "truth_cam4.png").string(), lf.views[kCentreCamera]);
  cv::imwrite((fs::path(args.write) / "gt_disparity.png").string(), colourHci(lf.gt));
}

// The region the see-through PSNR is measured over: occluded in Cam040, background seen by some
// other view (unseen == 0).
cv::Mat seenOccluded(const cv::Mat& reference_mask, const cv::Mat& unseen) {
  cv::Mat seen;
  cv::bitwise_and(reference_mask, unseen == 0, seen);
  return seen;
}

int scoreRefocusOutput(const Args& args, const LightField& lf) {
  const Occluded occ = occlude(lf);
  const fs::path dir(args.score);
  const cv::Mat refocused = cv::imread((dir / "refocused.png").string(), cv::IMREAD_COLOR);
  const cv::Mat unseen = cv::imread((dir / "unseen.png").string(), cv::IMREAD_GRAYSCALE);
  if (refocused.empty() || unseen.empty())
    throw UsageError(args.score + ": needs refocused.png and unseen.png (lfslam-refocus --out)");
  if (refocused.size() != lf.gt.size() || unseen.size() != lf.gt.size())
    throw UsageError(args.score + ": the images are not 512x512");
  const cv::Mat& mask = occ.masks[kCentreCamera];
  const cv::Mat region = seenOccluded(mask, unseen);
  const RefocusScores s = psnrIn(refocused, lf.views[kCentreCamera], region);
  std::printf("%s: occluded %d px, seen %.1f %%, PSNR %.2f dB\n", args.score.c_str(),
              cv::countNonZero(mask), 100.0 * s.pixels / std::max(1, cv::countNonZero(mask)),
              s.psnr);
  return 0;
}

int run(const Args& args) {
  const LightField lf = loadLightField(args.data);
  if (!args.score.empty()) return scoreRefocusOutput(args, lf);

  const FrontEndOptions wide = readOptions(args.config), unit = readOptions(args.config_unit);
  const Occluded occ = occlude(lf);
  const cv::Mat& ref_mask = occ.masks[kCentreCamera];
  const cv::Mat& truth = lf.views[kCentreCamera];
  if (!args.write.empty()) writeOccludedViews(args, occ, lf);
  auto out_file = [&](const std::string& name) { return (fs::path(args.write) / name).string(); };

  struct DepthRow {
    std::string name;
    DepthScores all;
    double invalid = 0, ms = 0;
    int support = 0;
  };
  struct SeeRow {
    std::string name;
    double seen = 0;
    RefocusScores ours, equal, inpaint, oracle;
    RefocusScores all;  // ours over every occluded pixel some view sees (the method's holes too)
    int black = 0;      // occluded pixels left black
    DepthScores under, around;
    double ms = 0;
  };
  std::vector<DepthRow> depth_rows;
  std::vector<SeeRow> see_rows;
  std::string backend_name;
  const int occluded_px = cv::countNonZero(ref_mask);

  cv::Mat inpainted;
  cv::inpaint(occ.views[kCentreCamera], ref_mask, inpainted, 5, cv::INPAINT_TELEA);
  if (!args.write.empty()) cv::imwrite(out_file("inpaint_telea.png"), inpainted);

  for (const Setup& setup : kSetups) {
    if (!args.only.empty() && args.only != setup.key) continue;
    FrontEndOptions options = setup.unit_baseline ? unit : wide;
    if (!args.backend.empty())
      options.backend = args.backend == "cpu" ? ComputeBackend::kCpu : ComputeBackend::kOpenCl;
    const ArrayGeometry g(lf.calibration, setup.cameras, kCentreCamera);
    LightFieldFrontEnd frontend(g, options);
    backend_name = frontend.backendName();

    FrontEndInput clean;
    for (int cam : setup.cameras) clean.images.push_back(lf.views[static_cast<size_t>(cam)]);
    auto t0 = std::chrono::steady_clock::now();
    const FrontEndOutput out = frontend.process(clean);
    DepthRow row;
    row.name = setup.name;
    row.ms = msSince(t0);
    row.support = static_cast<int>(out.support.points.size());
    cv::Mat d_hci = toHci(g, out.disparity);
    row.invalid = 100.0 * fillInvalid(d_hci) / d_hci.total();
    row.all = scoreDepth(d_hci, lf.gt);
    depth_rows.push_back(row);
    if (!args.write.empty()) {
      cv::imwrite(out_file(std::string(setup.key) + "_disparity.png"), colourHci(d_hci));
      writePfm(out_file(std::string(setup.key) + "_disparity_hci.pfm"), d_hci);
    }
    if (!args.see_through) continue;

    FrontEndInput input;
    for (int cam : setup.cameras) {
      input.images.push_back(occ.views[static_cast<size_t>(cam)]);
      input.dynamic_probability.push_back(occ.masks[static_cast<size_t>(cam)]);
    }
    t0 = std::chrono::steady_clock::now();
    const FrontEndOutput see = frontend.process(input);
    SeeRow s;
    s.name = setup.name;
    s.ms = msSince(t0);
    const cv::Mat region = seenOccluded(ref_mask, see.unseen);
    s.ours = psnrIn(see.refocused, truth, region);
    s.seen = 100.0 * s.ours.pixels / std::max(1, occluded_px);
    cv::Mat equal = equalWeightRefocus(g, input.images, lf.gt);
    s.equal = psnrIn(equal, truth, region);
    s.inpaint = psnrIn(inpainted, truth, region);
    cv::Mat true_d(lf.gt.size(), CV_32FC1);
    for (int v = 0; v < true_d.rows; ++v)
      for (int u = 0; u < true_d.cols; ++u)
        true_d.at<float>(v, u) = static_cast<float>(oursFromHci(g, lf.gt.at<float>(v, u)));
    const SeeThroughImage oracle = refocusSeeThroughCpu(g, input.images, see.static_masks, true_d);
    // Over its own seen pixels: with the true disparity fewer rays may reach the background.
    const cv::Mat truly_seen = seenOccluded(ref_mask, oracle.unseen);
    s.oracle = psnrIn(oracle.image, truth, truly_seen);
    s.all = psnrIn(see.refocused, truth, truly_seen);
    cv::Mat black;
    cv::inRange(see.refocused, cv::Scalar::all(0), cv::Scalar::all(0), black);
    s.black = cv::countNonZero(black & ref_mask);
    cv::Mat see_hci = toHci(g, see.disparity);
    fillInvalid(see_hci);
    s.under = scoreDepth(see_hci, lf.gt, ref_mask);
    cv::Mat not_occluded;
    cv::bitwise_not(ref_mask, not_occluded);
    s.around = scoreDepth(see_hci, lf.gt, not_occluded);
    see_rows.push_back(s);
    if (!args.write.empty()) {
      const std::string key = setup.key;
      cv::imwrite(out_file(key + "_refocused.png"), see.refocused);
      cv::imwrite(out_file(key + "_equal_weight.png"), equal);
      cv::imwrite(out_file(key + "_see_through_true_d.png"), oracle.image);
      cv::imwrite(out_file(key + "_unseen.png"), see.unseen);
      cv::imwrite(out_file(key + "_occluded_disparity.png"), colourHci(see_hci));
    }
  }

  std::printf("bench_hci: HCI antinous, centre row, 512x512, backend %s\n", backend_name.c_str());
  std::printf("configs: %s (K=5 wide), %s (K=5 narrow, K=9)\n\n", args.config.c_str(),
              args.config_unit.c_str());
  std::printf(
      "Depth of Cam040 (HCI metrics, %d px border ignored; invalid pixels filled from the "
      "farther row neighbour, then scored)\n",
      kBorder);
  std::printf(
      "| method | BadPix(0.07) %% | MSE x100 | invalid before fill %% | support points | ms |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const DepthRow& r : depth_rows)
    std::printf("| front-end %s | %.2f | %.2f | %.2f | %d | %.0f |\n", r.name.c_str(), r.all.badpix,
                r.all.mse100, r.invalid, r.support, r.ms);
  if (args.sgbm) {
    int invalid = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat sgbm = sgbmHci(lf, &invalid);
    const double ms = msSince(t0);
    const DepthScores s = scoreDepth(sgbm, lf.gt);
    std::printf("| SGBM HH, block 5, Cam040/Cam044 | %.2f | %.2f | %.2f | - | %.0f |\n", s.badpix,
                s.mse100, 100.0 * invalid / sgbm.total(), ms);
    if (!args.write.empty()) cv::imwrite(out_file("sgbm_disparity.png"), colourHci(sgbm));
  }
  if (!see_rows.empty()) {
    std::printf(
        "\nSee-through: %zu textured persons pasted into every view, %d px of Cam040; PSNR "
        "(dB) against the original Cam040 over the occluded pixels some view sees\n",
        kPersons.size(), occluded_px);
    std::printf(
        "| setup | seen %% | ours | equal-weight at true d | Telea inpaint | "
        "see-through at true d: seen %% | PSNR | ours over those (holes filled) | black px | "
        "BadPix under / around persons %% | ms |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const SeeRow& s : see_rows)
      std::printf(
          "| %s | %.1f | %.2f | %.2f | %.2f | %.1f | %.2f | %.2f | %d | %.1f / %.1f | %.0f |\n",
          s.name.c_str(), s.seen, s.ours.psnr, s.equal.psnr, s.inpaint.psnr,
          100.0 * s.oracle.pixels / std::max(1, occluded_px), s.oracle.psnr, s.all.psnr, s.black,
          s.under.badpix, s.around.badpix, s.ms);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto app = makeCommandLine("bench_hci", kDescription, kExitCodes);
  Args args;
  addOptions(*app, args);
  if (const int status = parseCommandLine(*app, argc, argv); status >= 0) return status;
  try {
    return run(args);
  } catch (const UsageError& e) {
    std::cerr << "bench_hci: " << e.what() << "\n";
    return 2;
  } catch (const ConfigError& e) {
    std::cerr << "bench_hci: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_hci: " << e.what() << "\n";
    return 1;
  }
}
