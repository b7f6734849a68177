// SPDX-License-Identifier: GPL-3.0-or-later
#include "calibration.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string_view>
#include <system_error>

#include <yaml-cpp/yaml.h>
#include <opencv2/calib3d.hpp>

namespace lfslam {
namespace {

/// Largest |R^T R - I| accepted for a rotation; Kalibr writes 17 digits, hand-written files fewer.
constexpr double kRotationTolerance = 1e-5;
/// A converged undistortion reprojects to ~1e-12 px; anything above this did not find the inverse
/// (the pixel lies outside the region where the lens model is invertible) and becomes NaN.
constexpr double kMaxReprojectionErrorPx = 1e-4;
/// Points per parallel chunk of the batched undistortion.
constexpr int kChunk = 4096;

// Keys a camera may have. T_cam_imu and timeshift_cam_imu come from Kalibr's camchain-imucam and
// are accepted but ignored: the front-end has no IMU.
constexpr std::array<std::string_view, 10> kCameraKeys = {
    "camera_model", "intrinsics",   "distortion_model", "distortion_coeffs", "resolution",
    "T_cn_cnm1",    "cam_overlaps", "rostopic",         "T_cam_imu",         "timeshift_cam_imu"};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string camKey(int k) { return "cam" + std::to_string(k); }

/// The number N of a top-level key "camN" (no sign, no leading zeros), or -1.
int cameraIndex(const std::string& key) {
  if (key.size() < 4 || key.compare(0, 3, "cam") != 0) return -1;
  const char* first = key.data() + 3;
  const char* last = key.data() + key.size();
  if (*first == '0' && last - first > 1) return -1;
  int k = -1;
  const auto [end, ec] = std::from_chars(first, last, k);
  if (ec != std::errc() || end != last || k < 0) return -1;
  return k;
}

/// Shortest text that reads back to the same double, spelled as PyYAML (Kalibr) spells floats:
/// always with a '.', e.g. "512.0", "1.0e-05", so that Python tools read floats, not ints/strings.
std::string formatDouble(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, end);
  if (s.find_first_of(".ni") != std::string::npos) return s;  // has a '.', or is nan/inf
  const size_t e = s.find('e');
  if (e == std::string::npos) return s + ".0";
  return s.insert(e, ".0");
}

std::string formatList(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + formatDouble(v[i]);
  return s + "]";
}

/// Why `R` is not a proper rotation (orthonormal, determinant +1), or "" when it is.
std::string rigidProblem(const Eigen::Matrix3d& R) {
  if (!R.allFinite()) return "not a rigid transform: rotation has non-finite entries";
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > kRotationTolerance) {
    std::ostringstream os;
    os << "not a rigid transform: rotation is not orthonormal (max |R^T R - I| = " << err << " > "
       << kRotationTolerance << ")";
    return os.str();
  }
  const double det = R.determinant();
  if (det < 0) {
    std::ostringstream os;
    os << "not a rigid transform: rotation has determinant " << det
       << " (a reflection), expected +1";
    return os.str();
  }
  return "";
}

/// Why camera k of an n-camera array is unusable, as "camK.key: reason", or "" when it is fine.
std::string cameraProblem(const CameraModel& cam, int k, int n) {
  const std::string key = camKey(k);
  std::ostringstream os;
  if (!(std::isfinite(cam.fx) && std::isfinite(cam.fy) && cam.fx > 0 && cam.fy > 0)) {
    os << key << ".intrinsics: focal lengths must be positive and finite, got fu=" << cam.fx
       << " fv=" << cam.fy;
  } else if (!std::isfinite(cam.cx) || !std::isfinite(cam.cy)) {
    os << key << ".intrinsics: principal point must be finite, got pu=" << cam.cx
       << " pv=" << cam.cy;
  } else if (cam.resolution.width <= 0 || cam.resolution.height <= 0) {
    os << key << ".resolution: width and height must be positive, got [" << cam.resolution.width
       << ", " << cam.resolution.height << "]";
  } else if (!cv::checkRange(cam.distortion)) {
    os << key << ".distortion_coeffs: must be finite numbers";
  } else {
    for (size_t i = 0; i < cam.overlaps.size(); ++i) {
      const int o = cam.overlaps[i];
      if (o < 0 || o >= n) {
        os << key << ".cam_overlaps[" << i << "]: camera " << o << " does not exist (";
        if (n == 1) {
          os << "cam0 is the only camera)";
        } else {
          os << "the cameras are cam0..cam" << n - 1 << ")";
        }
        break;
      }
      if (o == k) {
        os << key << ".cam_overlaps[" << i << "]: lists the camera itself";
        break;
      }
    }
  }
  return os.str();
}

/// Reads camchain YAML, throwing CalibrationError("SOURCE: KEY: reason") for anything unusable.
class KalibrParser {
 public:
  explicit KalibrParser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
    throw CalibrationError(source_ + ": " + key + ": " + reason);
  }
  [[noreturn]] void failFile(const std::string& reason) const {
    throw CalibrationError(source_ + ": " + reason);
  }

  /// The root mapping's cameras in index order; rejects gaps, unknown and duplicate keys.
  std::vector<YAML::Node> cameras(const std::string& text) const {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      failFile("line " + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
    }
    if (!root || root.IsNull()) failFile("no cameras (expected keys cam0, cam1, ...)");
    if (!root.IsMap()) failFile("the document must be a mapping of keys cam0, cam1, ...");
    std::map<int, YAML::Node> by_index;
    for (const auto& kv : root) {
      const std::string key = kv.first.Scalar();
      const int k = cameraIndex(key);
      if (k < 0) fail(key, "unknown key (expected cam0, cam1, ...)");
      if (!by_index.emplace(k, kv.second).second) fail(key, "duplicate key");
    }
    if (by_index.empty()) failFile("no cameras (expected keys cam0, cam1, ...)");
    std::vector<YAML::Node> nodes;
    for (const auto& [k, node] : by_index) {
      const int expected = static_cast<int>(nodes.size());
      if (k != expected) {
        fail(camKey(expected), "missing (cameras are numbered from cam0 without gaps, but " +
                                   (expected ? camKey(k) + " follows " + camKey(expected - 1)
                                             : "the first one is " + camKey(k)) +
                                   ")");
      }
      nodes.push_back(node);
    }
    return nodes;
  }

  /// Camera k; for k > 0 also its T_cn_cnm1.
  CameraModel camera(const YAML::Node& node, int k, int n, Eigen::Isometry3d& T_cn_cnm1) const {
    const std::string key = camKey(k);
    if (!node.IsMap()) fail(key, "expected a mapping of keys");
    std::set<std::string> keys;
    for (const auto& kv : node) {
      const std::string name = kv.first.Scalar();
      if (std::find(kCameraKeys.begin(), kCameraKeys.end(), name) == kCameraKeys.end()) {
        std::string known;
        for (const std::string_view c : kCameraKeys) {
          known += (known.empty() ? "" : ", ") + std::string(c);
        }
        fail(key + "." + name, "unknown key (known: " + known + ")");
      }
      if (!keys.insert(name).second) fail(key + "." + name, "duplicate key");
    }
    auto require = [&](const char* name) {
      const YAML::Node value = node[name];
      if (!value) fail(key + "." + name, "missing (required)");
      return value;
    };

    CameraModel cam;
    cam.label = key;
    const std::string model = scalar(require("camera_model"), key + ".camera_model");
    if (model != "pinhole") {
      fail(key + ".camera_model", "unsupported camera model '" + model + "' (supported: pinhole)");
    }
    const std::vector<double> in = numbers(require("intrinsics"), key + ".intrinsics", 4);
    cam.fx = in[0];
    cam.fy = in[1];
    cam.cx = in[2];
    cam.cy = in[3];

    // "none" (Kalibr's undistorted pinhole) is read as radtan with zero coefficients, which is the
    // same camera; it is written back as radtan.
    const std::string dist = scalar(require("distortion_model"), key + ".distortion_model");
    if (dist == "radtan" || dist == "equidistant") {
      cam.distortion_model =
          dist == "radtan" ? DistortionModel::kRadTan : DistortionModel::kEquidistant;
      const std::vector<double> d =
          numbers(require("distortion_coeffs"), key + ".distortion_coeffs", 4);
      cam.distortion = cv::Vec4d(d[0], d[1], d[2], d[3]);
    } else if (dist == "none") {
      cam.distortion_model = DistortionModel::kRadTan;
      cam.distortion = cv::Vec4d::all(0);
      if (const YAML::Node d = node["distortion_coeffs"]) {
        const std::vector<double> c = numbers(d, key + ".distortion_coeffs", 0);
        if (std::any_of(c.begin(), c.end(), [](double v) { return v != 0; })) {
          fail(key + ".distortion_coeffs", "must be empty or zeros for distortion model none");
        }
      }
    } else {
      fail(key + ".distortion_model",
           "unsupported distortion model '" + dist + "' (supported: radtan, equidistant, none)");
    }

    const std::vector<int> res = integers(require("resolution"), key + ".resolution", 2);
    cam.resolution = cv::Size(res[0], res[1]);
    if (const YAML::Node topic = node["rostopic"]) cam.rostopic = scalar(topic, key + ".rostopic");
    if (const YAML::Node o = node["cam_overlaps"]) {
      cam.overlaps = integers(o, key + ".cam_overlaps", 0);
    }
    if (const std::string problem = cameraProblem(cam, k, n); !problem.empty()) {
      throw CalibrationError(source_ + ": " + problem);
    }

    if (k == 0) {
      if (node["T_cn_cnm1"]) {
        fail(key + ".T_cn_cnm1", "not allowed for cam0 (the chain starts there)");
      }
      T_cn_cnm1.setIdentity();
    } else {
      T_cn_cnm1 = transform(require("T_cn_cnm1"), key + ".T_cn_cnm1");
    }
    return cam;
  }

 private:
  std::string scalar(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected a string");
    return node.Scalar();
  }

  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected a number");
    const std::string& s = node.Scalar();
    const char* first = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
    const char* last = s.data() + s.size();
    double v = 0;
    const auto [end, ec] = std::from_chars(first, last, v);
    if (ec == std::errc() && end == last && std::isfinite(v)) return v;
    std::string lower(first, last);
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if ((ec == std::errc() && end == last) || ec == std::errc::result_out_of_range ||
        lower == ".nan" || lower == ".inf" || lower == "-.inf") {
      fail(key, "must be a finite number, got '" + s + "'");
    }
    fail(key, "expected a number, got '" + s + "'");
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected an integer");
    const std::string& s = node.Scalar();
    const char* first = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
    const char* last = s.data() + s.size();
    int v = 0;
    const auto [end, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || end != last) fail(key, "expected an integer, got '" + s + "'");
    return v;
  }

  /// A list of exactly `count` entries (count 0: any length).
  void checkList(const YAML::Node& node, const std::string& key, size_t count,
                 const char* what) const {
    const std::string n = count ? std::to_string(count) + " " : "";
    if (!node.IsSequence()) fail(key, "expected a list of " + n + what);
    if (count && node.size() != count) {
      fail(key, "expected " + n + what + ", got " + std::to_string(node.size()));
    }
  }

  std::vector<double> numbers(const YAML::Node& node, const std::string& key, size_t count) const {
    checkList(node, key, count, "numbers");
    std::vector<double> out;
    for (size_t i = 0; i < node.size(); ++i) {
      out.push_back(number(node[i], key + "[" + std::to_string(i) + "]"));
    }
    return out;
  }

  std::vector<int> integers(const YAML::Node& node, const std::string& key, size_t count) const {
    checkList(node, key, count, "integers");
    std::vector<int> out;
    for (size_t i = 0; i < node.size(); ++i) {
      out.push_back(integer(node[i], key + "[" + std::to_string(i) + "]"));
    }
    return out;
  }

  /// A 4x4 rigid transform written as 4 rows of 4 numbers, the last row 0 0 0 1.
  Eigen::Isometry3d transform(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence() || node.size() != 4) {
      fail(key, "expected a 4x4 matrix (a list of 4 rows of 4 numbers)" +
                    (node.IsSequence() ? ", got " + std::to_string(node.size()) + " rows" : ""));
    }
    for (size_t r = 0; r < 4; ++r) {
      if (!node[r].IsSequence()) {
        fail(key, "expected a 4x4 matrix (a list of 4 rows of 4 numbers), row " +
                      std::to_string(r) + " is not a list");
      }
    }
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      const std::vector<double> row = numbers(node[r], key + "[" + std::to_string(r) + "]", 4);
      for (int c = 0; c < 4; ++c) m(r, c) = row[c];
    }
    if (m(3, 0) != 0 || m(3, 1) != 0 || m(3, 2) != 0 || m(3, 3) != 1) {
      const double last[4] = {m(3, 0), m(3, 1), m(3, 2), m(3, 3)};
      fail(key + "[3]", "last row must be [0, 0, 0, 1], got " + formatList(last, 4));
    }
    if (const std::string problem = rigidProblem(m.topLeftCorner<3, 3>()); !problem.empty()) {
      fail(key, problem);
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = m.topLeftCorner<3, 3>();
    T.translation() = m.topRightCorner<3, 1>();
    return T;
  }

  std::string source_;
};

/// Distorts normalised points (Nx1 CV_64FC3, z = 1 or any z > 0) to pixels (Nx1 CV_64FC2).
cv::Mat distort(const CameraModel& cam, const cv::Mat& points) {
  cv::Mat pixels;
  const cv::Vec3d zero(0, 0, 0);
  if (cam.distortion_model == DistortionModel::kEquidistant) {
    cv::fisheye::projectPoints(points, pixels, zero, zero, cam.cameraMatrix(), cam.distortion);
  } else {
    cv::projectPoints(points, zero, zero, cam.cameraMatrix(), cam.distortion, pixels);
  }
  return pixels.reshape(2, points.rows);
}

/// Undistorts pixels (Nx1 CV_64FC2) to normalised coordinates. Both OpenCV iterations are run to
/// ~1e-12 (their defaults stop at ~1e-3 px for strong radtan and snap pixels within 1e-8 * f of
/// the centre onto it for fisheye); results that do not reproject onto their pixel become NaN.
cv::Mat undistort(const CameraModel& cam, const cv::Mat& pixels) {
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12);
  cv::Mat normalized(pixels.rows, 1, CV_64FC2);
  cv::parallel_for_(cv::Range(0, (pixels.rows + kChunk - 1) / kChunk), [&](const cv::Range& r) {
    const cv::Range rows(r.start * kChunk, std::min(pixels.rows, r.end * kChunk));
    const cv::Mat src = pixels.rowRange(rows);
    cv::Mat dst = normalized.rowRange(rows);
    if (cam.distortion_model == DistortionModel::kEquidistant) {
      cv::fisheye::undistortPoints(src, dst, cam.cameraMatrix(), cam.distortion, cv::noArray(),
                                   cv::noArray(), criteria);
    } else {
      cv::undistortPoints(src, dst, cam.cameraMatrix(), cam.distortion, cv::noArray(),
                          cv::noArray(), criteria);
    }
    CV_Assert(dst.data == normalized.ptr(rows.start));  // written in place, not reallocated
    cv::Mat points(dst.rows, 1, CV_64FC3);
    for (int i = 0; i < dst.rows; ++i) {
      const cv::Vec2d& n = dst.at<cv::Vec2d>(i);
      points.at<cv::Vec3d>(i) = cv::Vec3d(n[0], n[1], 1);
    }
    const cv::Mat back = distort(cam, points);
    for (int i = 0; i < dst.rows; ++i) {
      if (!(cv::norm(back.at<cv::Vec2d>(i) - src.at<cv::Vec2d>(i)) <= kMaxReprojectionErrorPx)) {
        dst.at<cv::Vec2d>(i) = cv::Vec2d(kNaN, kNaN);
      }
    }
  });
  return normalized;
}

}  // namespace

const char* toString(DistortionModel model) {
  switch (model) {
    case DistortionModel::kRadTan:
      return "radtan";
    case DistortionModel::kEquidistant:
      return "equidistant";
  }
  return "unknown";
}

cv::Matx33d CameraModel::cameraMatrix() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }

std::vector<cv::Point2d> CameraModel::project(const std::vector<cv::Point3d>& points_cam) const {
  std::vector<cv::Point2d> pixels(points_cam.size(), cv::Point2d(kNaN, kNaN));
  std::vector<size_t> index;
  std::vector<cv::Point3d> front;
  for (size_t i = 0; i < points_cam.size(); ++i) {
    if (points_cam[i].z > 0) {
      index.push_back(i);
      front.push_back(points_cam[i]);
    }
  }
  if (front.empty()) return pixels;
  const cv::Mat projected = distort(*this, cv::Mat(front));
  for (size_t j = 0; j < index.size(); ++j) {
    const cv::Vec2d& p = projected.at<cv::Vec2d>(static_cast<int>(j));
    pixels[index[j]] = cv::Point2d(p[0], p[1]);
  }
  return pixels;
}

/// Pixels that no ray of the lens model reaches (beyond the fold of a strong radtan distortion,
/// 90 degrees or more off the axis for equidistant) give NaN.
std::vector<cv::Point2d> CameraModel::unproject(const std::vector<cv::Point2d>& pixels) const {
  if (pixels.empty()) return {};
  const cv::Mat normalized = undistort(*this, cv::Mat(pixels));
  return std::vector<cv::Point2d>(normalized.begin<cv::Point2d>(), normalized.end<cv::Point2d>());
}

cv::Mat CameraModel::normalizedRayMap() const {
  const int w = resolution.width;
  const int h = resolution.height;
  cv::Mat pixels(w * h, 1, CV_64FC2);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) pixels.at<cv::Vec2d>(v * w + u) = cv::Vec2d(u, v);
  }
  return undistort(*this, pixels).reshape(2, h);
}

void CameraModel::undistortMaps(const cv::Matx33d& new_camera_matrix, cv::Size new_size,
                                cv::Mat& map_x, cv::Mat& map_y) const {
  const cv::Matx33d R = cv::Matx33d::eye();
  if (distortion_model == DistortionModel::kEquidistant) {
    cv::fisheye::initUndistortRectifyMap(cameraMatrix(), distortion, R, new_camera_matrix, new_size,
                                         CV_32FC1, map_x, map_y);
  } else {
    cv::initUndistortRectifyMap(cameraMatrix(), distortion, R, new_camera_matrix, new_size,
                                CV_32FC1, map_x, map_y);
  }
}

/// Validates the cameras and poses (std::invalid_argument) and sets every camera's label to its
/// Kalibr key "camK", which its position determines.
Calibration::Calibration(std::vector<CameraModel> cameras,
                         std::vector<Eigen::Isometry3d> T_cam_cam0)
    : cameras_(std::move(cameras)), T_cam_cam0_(std::move(T_cam_cam0)) {
  const int n = size();
  if (T_cam_cam0_.size() != cameras_.size()) {
    throw std::invalid_argument("Calibration: " + std::to_string(cameras_.size()) +
                                " cameras but " + std::to_string(T_cam_cam0_.size()) + " poses");
  }
  for (int k = 0; k < n; ++k) {
    cameras_[k].label = camKey(k);
    if (const std::string problem = cameraProblem(cameras_[k], k, n); !problem.empty()) {
      throw std::invalid_argument("Calibration: " + problem);
    }
    if (!T_cam_cam0_[k].matrix().allFinite()) {
      throw std::invalid_argument("Calibration: T_cam_cam0[" + std::to_string(k) +
                                  "]: non-finite entries");
    }
  }
  if (n && !T_cam_cam0_[0].isApprox(Eigen::Isometry3d::Identity(), 1e-12)) {
    throw std::invalid_argument("Calibration: T_cam_cam0[0]: must be the identity");
  }
  // Check what saveKalibr will write, so that every Calibration can be saved and read back.
  T_cn_cnm1_.assign(n, Eigen::Isometry3d::Identity());
  for (int k = 1; k < n; ++k) {
    T_cn_cnm1_[k] = T_cam_cam0_[k] * T_cam_cam0_[k - 1].inverse();
    if (const std::string problem = rigidProblem(T_cn_cnm1_[k].linear()); !problem.empty()) {
      throw std::invalid_argument("Calibration: T_cam_cam0[" + std::to_string(k) + "]: " + problem);
    }
  }
}

Calibration Calibration::loadKalibr(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) {
    throw CalibrationError(name + ": cannot read the file: is a directory");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw CalibrationError(name + ": cannot open the file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw CalibrationError(name + ": cannot read the file");
  return parseKalibr(text.str(), name);
}

/// Chains T_cn_c0 = T_cn_cnm1 * T_cnm1_c0 and keeps the file's T_cn_cnm1 for writing back. The
/// parser has validated each camera and each file transform, so the constructor's checks (which
/// would re-test chained products against the rotation tolerance) are not run.
Calibration Calibration::parseKalibr(const std::string& yaml_text, const std::string& source) {
  const KalibrParser parser(source);
  const std::vector<YAML::Node> nodes = parser.cameras(yaml_text);
  const int n = static_cast<int>(nodes.size());
  Calibration calib;
  calib.cameras_.resize(n);
  calib.T_cn_cnm1_.assign(n, Eigen::Isometry3d::Identity());
  calib.T_cam_cam0_.assign(n, Eigen::Isometry3d::Identity());
  for (int k = 0; k < n; ++k) {
    calib.cameras_[k] = parser.camera(nodes[k], k, n, calib.T_cn_cnm1_[k]);
    if (k > 0) calib.T_cam_cam0_[k] = calib.T_cn_cnm1_[k] * calib.T_cam_cam0_[k - 1];
  }
  return calib;
}

void Calibration::saveKalibr(const std::filesystem::path& file) const {
  const std::string text = toKalibrYaml();
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw CalibrationError(file.string() + ": cannot open the file for writing");
  out << text;
  out.close();
  if (!out) throw CalibrationError(file.string() + ": cannot write the file");
}

/// Keys in Kalibr's (sorted) order, numbers as the shortest text that reads back identically.
std::string Calibration::toKalibrYaml() const {
  if (cameras_.empty()) throw std::logic_error("Calibration::toKalibrYaml: no cameras to write");
  std::string s;
  for (int k = 0; k < size(); ++k) {
    const CameraModel& cam = cameras_[k];
    s += camKey(k) + ":\n";
    if (k > 0) {
      const Eigen::Matrix4d m = T_cn_cnm1_[k].matrix();
      s += "  T_cn_cnm1:\n";
      for (int r = 0; r < 3; ++r) {
        const double row[4] = {m(r, 0), m(r, 1), m(r, 2), m(r, 3)};
        s += "  - " + formatList(row, 4) + "\n";
      }
      s += "  - [0.0, 0.0, 0.0, 1.0]\n";
    }
    if (!cam.overlaps.empty()) {
      s += "  cam_overlaps: [";
      for (size_t i = 0; i < cam.overlaps.size(); ++i) {
        s += (i ? ", " : "") + std::to_string(cam.overlaps[i]);
      }
      s += "]\n";
    }
    const double in[4] = {cam.fx, cam.fy, cam.cx, cam.cy};
    s += "  camera_model: pinhole\n";
    s += "  distortion_coeffs: " + formatList(cam.distortion.val, 4) + "\n";
    s += std::string("  distortion_model: ") + toString(cam.distortion_model) + "\n";
    s += "  intrinsics: " + formatList(in, 4) + "\n";
    s += "  resolution: [" + std::to_string(cam.resolution.width) + ", " +
         std::to_string(cam.resolution.height) + "]\n";
    if (!cam.rostopic.empty()) {
      YAML::Emitter topic;  // quotes the topic where YAML needs it
      topic << cam.rostopic;
      s += std::string("  rostopic: ") + topic.c_str() + "\n";
    }
  }
  return s;
}

const CameraModel& Calibration::camera(int k) const {
  if (k < 0 || k >= size()) {
    throw std::out_of_range("Calibration::camera: index " + std::to_string(k) +
                            " out of range [0, " + std::to_string(size()) + ")");
  }
  return cameras_[k];
}

Eigen::Isometry3d Calibration::transform(int to, int from) const {
  if (to < 0 || to >= size() || from < 0 || from >= size()) {
    throw std::out_of_range("Calibration::transform: index " +
                            std::to_string(to < 0 || to >= size() ? to : from) +
                            " out of range [0, " + std::to_string(size()) + ")");
  }
  if (to == from) return Eigen::Isometry3d::Identity();  // exact, not T * T^-1
  return T_cam_cam0_[to] * T_cam_cam0_[from].inverse();
}

}  // namespace lfslam
