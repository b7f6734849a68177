// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/dataset/dataset.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cinttypes>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

namespace lfslam {
namespace fs = std::filesystem;
namespace {

const std::vector<int> kPngFast{cv::IMWRITE_PNG_COMPRESSION, 1};

std::string camDir(int k) { return "cam" + std::to_string(k); }

// ::isdigit on a char above 127 (negative) is undefined.
bool allDigits(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

// Decimal digits as int64; false when they do not fit (std::stoll would throw out_of_range).
bool parseDigits(const std::string& digits, int64_t& value) {
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  return ec == std::errc() && end == digits.data() + digits.size();
}

cv::Mat depthToPng(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16U);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const double v = std::round(d[x] * kDepthScale);
      o[x] = (std::isfinite(d[x]) && v > 0 && v <= 65535) ? static_cast<uint16_t>(v) : 0;
    }
  }
  return out;
}

cv::Mat depthFromPng(const cv::Mat& png) {
  cv::Mat out;
  png.convertTo(out, CV_32F, 1.0 / kDepthScale);
  return out;
}

cv::Mat readImage(const fs::path& file, int flags, bool required) {
  if (!fs::exists(file)) {
    if (required) throw DatasetError(file.string() + ": missing");
    return {};
  }
  cv::Mat img = cv::imread(file.string(), flags);
  if (img.empty()) throw DatasetError(file.string() + ": cannot decode the image");
  return img;
}

}  // namespace

std::string secondsString(int64_t ns) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%" PRId64 ".%09" PRId64, ns / 1000000000, ns % 1000000000);
  return buf;
}

int64_t parseSeconds(const std::string& text) {
  const size_t dot = text.find('.');
  const std::string whole = text.substr(0, dot);
  std::string frac = dot == std::string::npos ? "" : text.substr(dot + 1);
  if (whole.empty() || !allDigits(whole) || !allDigits(frac) || frac.size() > 9) {
    throw std::invalid_argument("not a time in seconds: '" + text + "'");
  }
  frac.resize(9, '0');
  int64_t seconds = 0, nanos = 0;
  parseDigits(frac, nanos);  // 9 digits always fit
  // int64 nanoseconds end in 2262; the product must not overflow (found by fuzz_dataset_text).
  if (!parseDigits(whole, seconds) ||
      seconds > (std::numeric_limits<int64_t>::max() - nanos) / 1000000000) {
    throw std::invalid_argument("time in seconds out of range (int64 nanoseconds): '" + text + "'");
  }
  return seconds * 1000000000 + nanos;
}

std::string nanosecondStem(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%019" PRId64, ns);
  return buf;
}

std::string tumLine(int64_t ns, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f", secondsString(ns).c_str(),
                t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return buf;
}

DatasetWriter::DatasetWriter(fs::path dir, const Calibration& calibration, int reference,
                             std::string source)
    : dir_(std::move(dir)),
      cameras_(calibration.size()),
      reference_(reference),
      source_(std::move(source)) {
  std::error_code ec;
  for (int k = 0; k < cameras_; ++k) {
    for (const fs::path& sub :
         {dir_ / camDir(k), dir_ / "segmasks" / camDir(k), dir_ / "depth" / camDir(k)}) {
      fs::create_directories(sub, ec);
      if (ec) throw DatasetError(sub.string() + ": cannot create the folder: " + ec.message());
    }
  }
  for (const char* sub : {"background", "background_depth"}) {
    fs::create_directories(dir_ / sub, ec);
    if (ec)
      throw DatasetError((dir_ / sub).string() + ": cannot create the folder: " + ec.message());
  }
  try {
    calibration.saveKalibr(dir_ / "camchain.yaml");
  } catch (const std::exception& e) {
    throw DatasetError((dir_ / "camchain.yaml").string() + ": " + e.what());
  }
  groundtruth_.open(dir_ / "groundtruth.txt");
  coverage_.open(dir_ / "coverage.txt");
  if (!groundtruth_ || !coverage_)
    throw DatasetError(dir_.string() + ": cannot write the ground-truth files");
  groundtruth_ << "# timestamp tx ty tz qx qy qz qw (reference camera cam" << reference_
               << " in the world frame)\n";
  coverage_ << "# timestamp fraction of the reference view covered by people\n";
}

DatasetWriter::~DatasetWriter() {
  try {
    finish();
  } catch (...) {
    // Destructors must not throw; finish() reports errors when called explicitly.
  }
}

void DatasetWriter::write(const GroundTruthSnapshot& gt) {
  const int64_t ns = gt.snapshot.trigger_time_ns;
  const std::string stem = nanosecondStem(ns);
  const std::string mask_stem = secondsString(ns);
  struct Job {
    fs::path file;
    cv::Mat image;
    std::vector<int> params;
  };
  std::vector<Job> jobs;
  for (int k = 0; k < cameras_; ++k) {
    const auto& frame = gt.snapshot.frames.at(static_cast<size_t>(k));
    jobs.push_back({dir_ / camDir(k) / (stem + ".png"), frame.image, kPngFast});
    if (k < static_cast<int>(gt.masks.size()) && !gt.masks[static_cast<size_t>(k)].empty())
      jobs.push_back({dir_ / "segmasks" / camDir(k) / (mask_stem + ".bmp"),
                      gt.masks[static_cast<size_t>(k)],
                      {}});
    if (k < static_cast<int>(gt.depth.size()) && !gt.depth[static_cast<size_t>(k)].empty())
      jobs.push_back({dir_ / "depth" / camDir(k) / (stem + ".png"),
                      depthToPng(gt.depth[static_cast<size_t>(k)]), kPngFast});
  }
  if (!gt.background.empty())
    jobs.push_back({dir_ / "background" / (stem + ".png"), gt.background, kPngFast});
  if (!gt.background_depth.empty())
    jobs.push_back(
        {dir_ / "background_depth" / (stem + ".png"), depthToPng(gt.background_depth), kPngFast});

  std::vector<std::string> failed(jobs.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(jobs.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      const Job& j = jobs[static_cast<size_t>(i)];
      bool ok = false;
      try {
        ok = cv::imwrite(j.file.string(), j.image, j.params);
      } catch (const cv::Exception& e) {
        failed[static_cast<size_t>(i)] = e.what();
      }
      if (!ok && failed[static_cast<size_t>(i)].empty())
        failed[static_cast<size_t>(i)] = "write failed";
    }
  });
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (!failed[i].empty()) throw DatasetError(jobs[i].file.string() + ": " + failed[i]);
  }
  groundtruth_ << tumLine(ns, gt.T_world_ref) << "\n";
  char cov[64];
  std::snprintf(cov, sizeof cov, " %.6f", gt.coverage);
  coverage_ << secondsString(ns) << cov << "\n";
  ++written_;
}

void DatasetWriter::finish() {
  if (finished_) return;
  finished_ = true;
  groundtruth_.close();
  coverage_.close();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "lfslam-dataset-1";
  out << YAML::Key << "source" << YAML::Value << source_;
  out << YAML::Key << "cameras" << YAML::Value << cameras_;
  out << YAML::Key << "reference_camera" << YAML::Value << reference_;
  out << YAML::Key << "snapshots" << YAML::Value << written_;
  out << YAML::Key << "depth_scale" << YAML::Value << kDepthScale;
  out << YAML::EndMap;
  std::ofstream f(dir_ / "dataset.yaml");
  f << "# lfslam dataset: see docs/dataset.md\n" << out.c_str() << "\n";
  if (!f) throw DatasetError((dir_ / "dataset.yaml").string() + ": cannot write");
}

DatasetReader::DatasetReader(fs::path dir) : dir_(std::move(dir)) {
  if (!fs::is_directory(dir_)) throw DatasetError(dir_.string() + ": not a folder");
  try {
    calibration_ = Calibration::loadKalibr(dir_ / "camchain.yaml");
  } catch (const CalibrationError& e) {
    throw DatasetError(e.what());
  }
  reference_ = (calibration_.size() - 1) / 2;
  const fs::path info = dir_ / "dataset.yaml";
  if (fs::exists(info)) {
    try {
      const YAML::Node n = YAML::LoadFile(info.string());
      if (n["reference_camera"]) reference_ = n["reference_camera"].as<int>();
    } catch (const YAML::Exception& e) {
      throw DatasetError(info.string() + ": " + e.what());
    }
    if (reference_ < 0 || reference_ >= calibration_.size())
      throw DatasetError(info.string() + ": reference_camera: " + std::to_string(reference_) +
                         " is not a camera of camchain.yaml");
  }
  // Snapshots are the time stamps of cam0's images; the other cameras must have the same ones.
  const fs::path cam0 = dir_ / "cam0";
  if (!fs::is_directory(cam0)) throw DatasetError(cam0.string() + ": missing");
  for (const auto& e : fs::directory_iterator(cam0)) {
    if (e.path().extension() != ".png") continue;
    const std::string stem = e.path().stem().string();
    int64_t ns = 0;
    if (stem.empty() || !allDigits(stem) || !parseDigits(stem, ns))
      throw DatasetError(e.path().string() + ": image names must be nanosecond time stamps");
    timestamps_.push_back(ns);
  }
  std::sort(timestamps_.begin(), timestamps_.end());
  if (timestamps_.empty()) throw DatasetError(cam0.string() + ": no images");

  const fs::path gt = dir_ / "groundtruth.txt";
  if (fs::exists(gt)) {
    std::ifstream in(gt);
    std::map<int64_t, Eigen::Isometry3d> by_time;
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      std::string t;
      double v[7];
      ls >> t;
      for (double& x : v) ls >> x;
      if (!ls)
        throw DatasetError(gt.string() + ": line " + std::to_string(line_no) +
                           ": expected 'timestamp tx ty tz qx qy qz qw'");
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
      try {
        by_time[parseSeconds(t)] = T;
      } catch (const std::invalid_argument& e) {
        throw DatasetError(gt.string() + ": line " + std::to_string(line_no) + ": " + e.what());
      }
    }
    for (int64_t ts : timestamps_) {
      auto it = by_time.find(ts);
      if (it == by_time.end()) {
        poses_.clear();
        break;
      }
      poses_.push_back(it->second);
    }
  }
}

GroundTruthSnapshot DatasetReader::read(int index) const {
  if (index < 0 || index >= size())
    throw DatasetError(dir_.string() + ": snapshot " + std::to_string(index) + " is outside [0, " +
                       std::to_string(size()) + ")");
  const int64_t ns = timestamps_[static_cast<size_t>(index)];
  const std::string stem = nanosecondStem(ns);
  GroundTruthSnapshot gt;
  gt.reference = reference_;
  gt.snapshot.seq = static_cast<uint64_t>(index);
  gt.snapshot.trigger_time_ns = ns;
  for (int k = 0; k < calibration_.size(); ++k) {
    Frame f;
    f.camera = k;
    f.frame_id = static_cast<uint64_t>(index) + 1;
    f.camera_time_ns = ns;
    f.host_time_ns = ns;
    f.image = readImage(dir_ / camDir(k) / (stem + ".png"), cv::IMREAD_UNCHANGED, true);
    if (f.image.size() != calibration_.camera(k).resolution)
      throw DatasetError((dir_ / camDir(k) / (stem + ".png")).string() +
                         ": size differs from camchain.yaml's resolution");
    gt.snapshot.frames.push_back(f);
    gt.masks.push_back(readImage(dir_ / "segmasks" / camDir(k) / (secondsString(ns) + ".bmp"),
                                 cv::IMREAD_GRAYSCALE, false));
    cv::Mat d =
        readImage(dir_ / "depth" / camDir(k) / (stem + ".png"), cv::IMREAD_UNCHANGED, false);
    gt.depth.push_back(d.empty() ? d : depthFromPng(d));
  }
  gt.background = readImage(dir_ / "background" / (stem + ".png"), cv::IMREAD_COLOR, false);
  cv::Mat bd = readImage(dir_ / "background_depth" / (stem + ".png"), cv::IMREAD_UNCHANGED, false);
  gt.background_depth = bd.empty() ? bd : depthFromPng(bd);
  if (hasPoses()) gt.T_world_ref = poses_[static_cast<size_t>(index)];
  const cv::Mat& ref_mask = gt.masks[static_cast<size_t>(reference_)];
  if (!ref_mask.empty())
    gt.coverage = cv::countNonZero(ref_mask >= 128) / static_cast<double>(ref_mask.total());
  return gt;
}

}  // namespace lfslam
