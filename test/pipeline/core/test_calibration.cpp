// SPDX-License-Identifier: GPL-3.0-or-later
// Tests of the Kalibr camchain reader/writer, the camera models and the array's transforms.
#include "pipeline/core/calibration.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include <opencv2/imgproc.hpp>

namespace lfslam {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(LFSLAM_TEST_DATA) / "calibration";

Eigen::Isometry3d pose(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

double maxAbsDiff(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

bool sameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

std::string readBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path tempPath(const std::string& name) {
  return fs::path(::testing::TempDir()) /
         ("lfslam_test_calibration_" + std::to_string(getpid()) + "_" + name);
}

/// T_cn_cnm1 of radtan5.yaml, rebuilt from the rotations its header documents.
std::vector<Eigen::Isometry3d> radtan5Steps() {
  const Eigen::Vector3d t(-0.165, 0, 0);
  return {Eigen::Isometry3d::Identity(), pose(0.002, Eigen::Vector3d::UnitZ(), t),
          pose(-0.0015, Eigen::Vector3d::UnitY(), t), pose(0.001, Eigen::Vector3d::UnitX(), t),
          pose(0.0025, Eigen::Vector3d(1, 1, 1), t)};
}

/// A pixel grid every `step` pixels plus the last row and column, so the corners are included.
std::vector<cv::Point2d> pixelGrid(cv::Size size, int step) {
  std::vector<int> us, vs;
  for (int u = 0; u < size.width; u += step) us.push_back(u);
  for (int v = 0; v < size.height; v += step) vs.push_back(v);
  if (us.back() != size.width - 1) us.push_back(size.width - 1);
  if (vs.back() != size.height - 1) vs.push_back(size.height - 1);
  std::vector<cv::Point2d> pixels;
  for (int v : vs)
    for (int u : us) pixels.emplace_back(u, v);
  return pixels;
}

/// Largest pixel error of unproject -> project over `pixels`, with the rays scaled to depth 2.5.
double roundTripError(const CameraModel& cam, const std::vector<cv::Point2d>& pixels) {
  const std::vector<cv::Point2d> rays = cam.unproject(pixels);
  std::vector<cv::Point3d> points;
  for (const auto& r : rays) points.emplace_back(2.5 * r.x, 2.5 * r.y, 2.5);
  const std::vector<cv::Point2d> back = cam.project(points);
  double err = 0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const double e = cv::norm(back[i] - pixels[i]);
    if (!(e <= err)) err = std::isnan(e) ? INFINITY : e;
  }
  return err;
}

CameraModel strongRadtan() {
  CameraModel cam;
  cam.resolution = cv::Size(720, 540);
  cam.fx = 890;
  cam.fy = 890;
  cam.cx = 359.5;
  cam.cy = 269.5;
  cam.distortion_model = DistortionModel::kRadTan;
  cam.distortion = cv::Vec4d(-0.3, 0.1, 0.0008, -0.0005);
  return cam;
}

// ---------------------------------------------------------------------------------------------
// Good files

TEST(DistortionModel, KalibrNames) {
  EXPECT_STREQ(toString(DistortionModel::kRadTan), "radtan");
  EXPECT_STREQ(toString(DistortionModel::kEquidistant), "equidistant");
}

TEST(CameraModel, CameraMatrix) {
  CameraModel cam;
  cam.fx = 890.5;
  cam.fy = 891.5;
  cam.cx = 359.25;
  cam.cy = 270.75;
  const cv::Matx33d K = cam.cameraMatrix();
  const cv::Matx33d expected(890.5, 0, 359.25, 0, 891.5, 270.75, 0, 0, 1);
  EXPECT_EQ(cv::norm(K - expected, cv::NORM_INF), 0.0);
}

TEST(KalibrLoad, Radtan5Values) {
  const Calibration calib = Calibration::loadKalibr(kData / "radtan5.yaml");
  ASSERT_EQ(calib.size(), 5);
  const CameraModel& c0 = calib.camera(0);
  EXPECT_EQ(c0.label, "cam0");
  EXPECT_EQ(c0.resolution, cv::Size(720, 540));
  EXPECT_EQ(c0.fx, 889.7);
  EXPECT_EQ(c0.fy, 890.3);
  EXPECT_EQ(c0.cx, 359.8);
  EXPECT_EQ(c0.cy, 270.1);
  EXPECT_EQ(c0.distortion_model, DistortionModel::kRadTan);
  EXPECT_EQ(c0.distortion, cv::Vec4d(-0.1213, 0.0817, 0.00031, -0.00022));
  EXPECT_EQ(c0.rostopic, "/cam0/image_raw");
  EXPECT_EQ(c0.overlaps, (std::vector<int>{1, 2, 3, 4}));
  const CameraModel& c4 = calib.camera(4);
  EXPECT_EQ(c4.label, "cam4");
  EXPECT_EQ(c4.fx, 889.2);
  EXPECT_EQ(c4.fy, 889.8);
  EXPECT_EQ(c4.cx, 359.1);
  EXPECT_EQ(c4.cy, 270.8);
  EXPECT_EQ(c4.distortion, cv::Vec4d(-0.1205, 0.0808, 0.00044, 0.00016));
  EXPECT_EQ(c4.rostopic, "/cam4/image_raw");
  EXPECT_EQ(c4.overlaps, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(calib.camera(2).distortion, cv::Vec4d(-0.1224, 0.0832, 0.00018, 0.00009));
}

TEST(KalibrLoad, Radtan5Chain) {
  const Calibration calib = Calibration::loadKalibr(kData / "radtan5.yaml");
  ASSERT_EQ(calib.size(), 5);
  const std::vector<Eigen::Isometry3d> steps = radtan5Steps();
  Eigen::Isometry3d T_k_0 = Eigen::Isometry3d::Identity();
  for (int k = 1; k < 5; ++k) {
    EXPECT_LT(maxAbsDiff(calib.transform(k, k - 1), steps[k]), 1e-12) << "camera " << k;
    T_k_0 = steps[k] * T_k_0;  // T_cn_c0 = T_cn_cnm1 * T_cnm1_c0
    EXPECT_LT(maxAbsDiff(calib.transform(k, 0), T_k_0), 1e-12) << "camera " << k;
  }
  // Camera 4 is four baselines along +x: p_4 = T_40 p_0 shifts x by about -0.66 m; its centre
  // in camera 0's frame is at about +0.66 m. The small rotations bend this by a few millimetres.
  const Eigen::Vector3d t40 = calib.transform(4, 0).translation();
  EXPECT_NEAR(t40.x(), -0.66, 1e-3);
  EXPECT_NEAR(t40.norm(), 0.66, 1e-3);
  const Eigen::Vector3d centre4 = calib.transform(0, 4).translation();
  EXPECT_NEAR(centre4.x(), 0.66, 1e-3);
  EXPECT_NEAR(centre4.y(), 0.0, 5e-3);
  EXPECT_NEAR(centre4.z(), 0.0, 5e-3);
  // The order of the chain matters at this precision: the reversed product is measurably off.
  const std::vector<Eigen::Isometry3d> s = steps;
  EXPECT_GT(maxAbsDiff(calib.transform(4, 0), s[1] * s[2] * s[3] * s[4]), 1e-5);
}

TEST(KalibrLoad, RebaseOnReferenceCamera2) {
  const Calibration calib = Calibration::loadKalibr(kData / "radtan5.yaml");
  const int ref = 2;
  EXPECT_TRUE(calib.transform(ref, ref).matrix() == Eigen::Matrix4d::Identity());
  for (int k = 0; k < calib.size(); ++k) {
    EXPECT_LT(maxAbsDiff(calib.transform(k, ref) * calib.transform(ref, k),
                         Eigen::Isometry3d::Identity()),
              1e-12)
        << "camera " << k;
    EXPECT_TRUE(calib.T_cam_ref(k, ref).matrix() == calib.transform(k, ref).matrix());
  }
  for (int a = 0; a < calib.size(); ++a)
    for (int b = 0; b < calib.size(); ++b)
      for (int c = 0; c < calib.size(); ++c)
        EXPECT_LT(maxAbsDiff(calib.transform(a, b) * calib.transform(b, c), calib.transform(a, c)),
                  1e-12)
            << a << " " << b << " " << c;
  // In camera 2's frame camera 0's centre is two baselines along -x, camera 4's two along +x.
  EXPECT_NEAR(calib.transform(ref, 0).translation().x(), -0.33, 1e-3);
  EXPECT_NEAR(calib.transform(ref, 4).translation().x(), 0.33, 1e-3);
  const std::vector<Eigen::Isometry3d> s = radtan5Steps();
  EXPECT_LT(maxAbsDiff(calib.transform(4, ref), s[4] * s[3]), 1e-12);
  EXPECT_LT(maxAbsDiff(calib.transform(0, ref), (s[2] * s[1]).inverse()), 1e-12);
}

TEST(KalibrLoad, Equidistant2) {
  const Calibration calib = Calibration::loadKalibr(kData / "equidistant2.yaml");
  ASSERT_EQ(calib.size(), 2);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(calib.camera(k).distortion_model, DistortionModel::kEquidistant);
    EXPECT_EQ(calib.camera(k).resolution, cv::Size(640, 480));
  }
  const CameraModel& c1 = calib.camera(1);
  EXPECT_EQ(c1.fx, 329.6);
  EXPECT_EQ(c1.fy, 330.8);
  EXPECT_EQ(c1.cx, 321.1);
  EXPECT_EQ(c1.cy, 239.2);
  EXPECT_EQ(c1.distortion, cv::Vec4d(-0.0118, 0.0197, -0.0162, 0.0038));
  EXPECT_LT(maxAbsDiff(calib.transform(1, 0),
                       pose(0.003, Eigen::Vector3d(0.2, 1, 0.1), Eigen::Vector3d(-0.12, 0.001, 0))),
            1e-12);
}

TEST(KalibrLoad, HciAntinousRow4) {
  const fs::path file = fs::path(LFSLAM_TEST_DATA) / "hci_antinous_row4/camchain.yaml";
  const Calibration calib = Calibration::loadKalibr(file);
  ASSERT_EQ(calib.size(), 9);
  for (int k = 0; k < 9; ++k) {
    const CameraModel& cam = calib.camera(k);
    EXPECT_EQ(cam.fx, 512.0);
    EXPECT_EQ(cam.fy, 512.0);
    EXPECT_EQ(cam.cx, 235.5 + 5 * k);
    EXPECT_EQ(cam.cy, 255.5);
    EXPECT_EQ(cam.resolution, cv::Size(512, 512));
    EXPECT_EQ(cam.distortion, cv::Vec4d(0, 0, 0, 0));
    if (k > 0) {
      EXPECT_NEAR(calib.transform(k, k - 1).translation().norm(), 0.01, 1e-12);
    }
  }
  const Eigen::Isometry3d T80 = calib.transform(8, 0);
  EXPECT_NEAR(T80.translation().norm(), 0.08, 1e-12);
  EXPECT_NEAR(T80.translation().x(), -0.08, 1e-12);
  EXPECT_LT(maxAbsDiff(Eigen::Isometry3d(T80.linear()), Eigen::Isometry3d::Identity()), 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Writing

void expectBitIdentical(const Calibration& a, const Calibration& b) {
  ASSERT_EQ(a.size(), b.size());
  for (int k = 0; k < a.size(); ++k) {
    const CameraModel& x = a.camera(k);
    const CameraModel& y = b.camera(k);
    EXPECT_EQ(x.label, y.label);
    EXPECT_EQ(x.resolution, y.resolution);
    EXPECT_EQ(x.distortion_model, y.distortion_model);
    EXPECT_EQ(x.rostopic, y.rostopic);
    EXPECT_EQ(x.overlaps, y.overlaps);
    const double xi[] = {
        x.fx, x.fy, x.cx, x.cy, x.distortion[0], x.distortion[1], x.distortion[2], x.distortion[3]};
    const double yi[] = {
        y.fx, y.fy, y.cx, y.cy, y.distortion[0], y.distortion[1], y.distortion[2], y.distortion[3]};
    for (int i = 0; i < 8; ++i) EXPECT_TRUE(sameBits(xi[i], yi[i])) << "camera " << k << " " << i;
    for (int from : {0, std::max(k - 1, 0)}) {
      const Eigen::Matrix4d ma = a.transform(k, from).matrix();
      const Eigen::Matrix4d mb = b.transform(k, from).matrix();
      for (int i = 0; i < 16; ++i)
        EXPECT_TRUE(sameBits(ma(i), mb(i))) << "T_" << k << "_" << from << " entry " << i;
    }
  }
}

TEST(KalibrSave, RoundTripIsBitIdentical) {
  for (const char* name : {"radtan5.yaml", "equidistant2.yaml"}) {
    SCOPED_TRACE(name);
    const Calibration calib = Calibration::loadKalibr(kData / name);
    const std::string text = calib.toKalibrYaml();
    const Calibration back = Calibration::parseKalibr(text, "written.yaml");
    expectBitIdentical(calib, back);
    EXPECT_EQ(back.toKalibrYaml(), text);
  }
}

TEST(KalibrSave, DropsImuKeys) {
  const std::string text = Calibration::loadKalibr(kData / "radtan5.yaml").toKalibrYaml();
  EXPECT_EQ(text.find("T_cam_imu"), std::string::npos);
  EXPECT_EQ(text.find("timeshift_cam_imu"), std::string::npos);
}

TEST(KalibrSave, SavingTwiceGivesIdenticalBytes) {
  const Calibration calib = Calibration::loadKalibr(kData / "radtan5.yaml");
  const fs::path a = tempPath("a.yaml");
  const fs::path b = tempPath("b.yaml");
  calib.saveKalibr(a);
  calib.saveKalibr(b);
  const std::string bytes = readBytes(a);
  EXPECT_FALSE(bytes.empty());
  EXPECT_EQ(bytes, readBytes(b));
  EXPECT_EQ(bytes, calib.toKalibrYaml());
  calib.saveKalibr(a);  // overwriting gives the same bytes, not appended ones
  EXPECT_EQ(readBytes(a), bytes);
  expectBitIdentical(calib, Calibration::loadKalibr(a));
  fs::remove(a);
  fs::remove(b);
}

TEST(KalibrSave, UnwritablePathNamesTheFile) {
  const Calibration calib = Calibration::loadKalibr(kData / "equidistant2.yaml");
  const fs::path file = tempPath("no_such_dir") / "camchain.yaml";
  try {
    calib.saveKalibr(file);
    FAIL() << "saved to " << file;
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

Calibration twoCameraRig() {
  CameraModel c0;
  c0.resolution = cv::Size(640, 480);
  c0.fx = 512;
  c0.fy = 512.25;
  c0.cx = 319.5;
  c0.cy = 239.5;
  c0.distortion = cv::Vec4d(0.1, -0.05, 1e-05, 0);
  c0.rostopic = "/cam0/image_raw";
  c0.overlaps = {1};
  CameraModel c1 = c0;
  c1.distortion_model = DistortionModel::kEquidistant;
  c1.distortion = cv::Vec4d(0.01, 0, 0, -2.5e-20);
  c1.rostopic.clear();
  c1.overlaps.clear();
  return Calibration({c0, c1}, {Eigen::Isometry3d::Identity(),
                                pose(0, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(-0.1, 0, 0))});
}

TEST(KalibrSave, WritesKalibrLayout) {
  // Keys sorted as Kalibr (PyYAML) writes them, flow lists, floats always with a '.' so that
  // Python reads floats, and a T_cn_cnm1 of 4 flow rows.
  const std::string expected =
      "cam0:\n"
      "  cam_overlaps: [1]\n"
      "  camera_model: pinhole\n"
      "  distortion_coeffs: [0.1, -0.05, 1.0e-05, 0.0]\n"
      "  distortion_model: radtan\n"
      "  intrinsics: [512.0, 512.25, 319.5, 239.5]\n"
      "  resolution: [640, 480]\n"
      "  rostopic: /cam0/image_raw\n"
      "cam1:\n"
      "  T_cn_cnm1:\n"
      "  - [1.0, 0.0, 0.0, -0.1]\n"
      "  - [0.0, 1.0, 0.0, 0.0]\n"
      "  - [0.0, 0.0, 1.0, 0.0]\n"
      "  - [0.0, 0.0, 0.0, 1.0]\n"
      "  camera_model: pinhole\n"
      "  distortion_coeffs: [0.01, 0.0, 0.0, -2.5e-20]\n"
      "  distortion_model: equidistant\n"
      "  intrinsics: [512.0, 512.25, 319.5, 239.5]\n"
      "  resolution: [640, 480]\n";
  EXPECT_EQ(twoCameraRig().toKalibrYaml(), expected);
}

TEST(KalibrSave, AwkwardValuesFromCodeRoundTrip) {
  std::vector<CameraModel> cams(3);
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < 3; ++k) {
    CameraModel& c = cams[k];
    c.resolution = cv::Size(1280 + k, 1024);
    c.fx = 890.0 / 3 + k;
    c.fy = std::nextafter(890.1, 1e9);
    c.cx = 0.1 + 0.2;  // 0.30000000000000004
    c.cy = -0.0;
    c.distortion = cv::Vec4d(1.0 / 7, -1e-300, 6.02214076e23, std::sqrt(2.0) * 1e-7);
    c.distortion_model = k % 2 ? DistortionModel::kEquidistant : DistortionModel::kRadTan;
    c.rostopic = k == 1 ? "cam: #1, \"odd\" topic" : "/camera" + std::to_string(k);
    poses.push_back(k == 0 ? Eigen::Isometry3d::Identity()
                           : pose(0.3 * k, Eigen::Vector3d(1, -2, 0.5 * k),
                                  Eigen::Vector3d(-0.165 * k, 1.0 / 3, 1e-9)));
  }
  const Calibration calib(cams, poses);
  const std::string text = calib.toKalibrYaml();
  const Calibration back = Calibration::parseKalibr(text, "written.yaml");
  for (int k = 0; k < 3; ++k) {
    const CameraModel& c = back.camera(k);
    EXPECT_TRUE(sameBits(c.fx, cams[k].fx) && sameBits(c.fy, cams[k].fy));
    EXPECT_TRUE(sameBits(c.cx, cams[k].cx) && sameBits(c.cy, cams[k].cy));
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(sameBits(c.distortion[i], cams[k].distortion[i]));
    EXPECT_EQ(c.rostopic, cams[k].rostopic);
    EXPECT_EQ(c.distortion_model, cams[k].distortion_model);
    // Poses built in code are written as T_k * T_{k-1}^-1 and chained again on reading: equal to
    // rounding, not to the bit.
    EXPECT_LT(maxAbsDiff(back.transform(k, 0), poses[k]), 1e-15);
  }
  // From then on the file's own numbers are kept, so writing again gives the same text.
  EXPECT_EQ(back.toKalibrYaml(), text);
}

// ---------------------------------------------------------------------------------------------
// Construction in code

TEST(Calibration, ConstructorChecksItsInput) {
  const Calibration good = twoCameraRig();
  EXPECT_EQ(good.camera(1).label, "cam1");  // labels follow the position
  std::vector<CameraModel> cams = {good.camera(0), good.camera(1)};
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d T1 = good.transform(1, 0);
  EXPECT_THROW((void)Calibration(cams, {I}), std::invalid_argument);
  EXPECT_THROW((void)Calibration(cams, {T1, T1}),
               std::invalid_argument);  // T_cam0_cam0 not identity
  Eigen::Isometry3d sheared = T1;
  sheared.linear()(0, 1) = 0.01;
  EXPECT_THROW((void)Calibration(cams, {I, sheared}), std::invalid_argument);
  cams[1].fx = 0;
  EXPECT_THROW((void)Calibration(cams, {I, T1}), std::invalid_argument);
  cams[1] = good.camera(1);
  cams[1].overlaps = {2};
  EXPECT_THROW((void)Calibration(cams, {I, T1}), std::invalid_argument);
  EXPECT_THROW(Calibration().toKalibrYaml(), std::logic_error);
}

TEST(Calibration, IndicesOutOfRange) {
  const Calibration calib = twoCameraRig();
  EXPECT_THROW(calib.camera(2), std::out_of_range);
  EXPECT_THROW(calib.camera(-1), std::out_of_range);
  EXPECT_THROW(calib.transform(2, 0), std::out_of_range);
  EXPECT_THROW(calib.transform(0, -1), std::out_of_range);
}

// ---------------------------------------------------------------------------------------------
// Camera models

TEST(CameraModelProjection, RadtanFollowsKalibrCoefficientOrder) {
  CameraModel cam = strongRadtan();
  cam.distortion = cv::Vec4d(-0.25, 0.07, 0.002, -0.003);  // k1 k2 r1 r2
  const cv::Point3d p(0.3, -0.2, 1.5);
  const double x = p.x / p.z, y = p.y / p.z, r2 = x * x + y * y;
  const double radial = 1 - 0.25 * r2 + 0.07 * r2 * r2;  // Kalibr's radtan, r1 = p1, r2 = p2
  const double xd = x * radial + 2 * 0.002 * x * y - 0.003 * (r2 + 2 * x * x);
  const double yd = y * radial + 0.002 * (r2 + 2 * y * y) + 2 * -0.003 * x * y;
  const cv::Point2d px = cam.project({p})[0];
  EXPECT_NEAR(px.x, cam.fx * xd + cam.cx, 1e-9);
  EXPECT_NEAR(px.y, cam.fy * yd + cam.cy, 1e-9);
}

TEST(CameraModelProjection, EquidistantFollowsKalibrFormula) {
  CameraModel cam;
  cam.fx = 330;
  cam.fy = 331;
  cam.cx = 320;
  cam.cy = 240;
  cam.distortion_model = DistortionModel::kEquidistant;
  cam.distortion = cv::Vec4d(-0.013, 0.021, -0.017, 0.004);
  const cv::Point3d p(1.2, -0.7, 0.9);  // 57 degrees off the axis
  const double r = std::hypot(p.x / p.z, p.y / p.z), t = std::atan(r), t2 = t * t;
  const double td = t * (1 + t2 * (-0.013 + t2 * (0.021 + t2 * (-0.017 + t2 * 0.004))));
  const cv::Point2d px = cam.project({p})[0];
  EXPECT_NEAR(px.x, cam.fx * td / r * p.x / p.z + cam.cx, 1e-9);
  EXPECT_NEAR(px.y, cam.fy * td / r * p.y / p.z + cam.cy, 1e-9);
}

TEST(CameraModelProjection, PointsNotInFrontAreNaN) {
  for (const char* name : {"radtan5.yaml", "equidistant2.yaml"}) {
    const CameraModel cam = Calibration::loadKalibr(kData / name).camera(0);
    const std::vector<cv::Point2d> px =
        cam.project({{0.1, 0.2, 0.0}, {0.1, 0.2, 1.0}, {0.1, 0.2, -1.0}, {0, 0, 2}});
    ASSERT_EQ(px.size(), 4u);
    EXPECT_TRUE(std::isnan(px[0].x) && std::isnan(px[0].y)) << name;
    EXPECT_TRUE(std::isnan(px[2].x) && std::isnan(px[2].y)) << name;
    EXPECT_TRUE(std::isfinite(px[1].x) && std::isfinite(px[1].y)) << name;
    EXPECT_NEAR(px[3].x, cam.cx, 1e-12) << name;
    EXPECT_NEAR(px[3].y, cam.cy, 1e-12) << name;
  }
  EXPECT_TRUE(strongRadtan().project({}).empty());
}

TEST(CameraModelProjection, StrongRadtanRoundTripIncludingCorners) {
  const CameraModel cam = strongRadtan();
  const std::vector<cv::Point2d> grid = pixelGrid(cam.resolution, 9);
  EXPECT_LT(roundTripError(cam, grid), 1e-6);
  // The corners are displaced by tens of pixels, so a poorly converged inverse would show.
  const cv::Point2d corner = cam.unproject({{0, 0}})[0];
  const cv::Point2d pinhole = {corner.x * cam.fx + cam.cx, corner.y * cam.fy + cam.cy};
  EXPECT_GT(cv::norm(pinhole - cv::Point2d(0, 0)), 20.0);
}

TEST(CameraModelProjection, RadtanFileRoundTrip) {
  const Calibration calib = Calibration::loadKalibr(kData / "radtan5.yaml");
  for (int k = 0; k < calib.size(); ++k) {
    EXPECT_LT(roundTripError(calib.camera(k), pixelGrid(calib.camera(k).resolution, 13)), 1e-6)
        << "camera " << k;
  }
}

TEST(CameraModelProjection, EquidistantRoundTrip) {
  const Calibration calib = Calibration::loadKalibr(kData / "equidistant2.yaml");
  for (int k = 0; k < calib.size(); ++k) {
    const CameraModel& cam = calib.camera(k);
    std::vector<cv::Point2d> pixels = pixelGrid(cam.resolution, 7);
    // OpenCV's default termination snaps pixels within 1e-8 * f (3e-6 px) of the principal
    // point onto it.
    pixels.emplace_back(cam.cx + 3e-6, cam.cy);
    pixels.emplace_back(cam.cx, cam.cy - 2e-6);
    pixels.emplace_back(cam.cx, cam.cy);
    EXPECT_LT(roundTripError(cam, pixels), 1e-6) << "camera " << k;
    const cv::Point2d near_centre = cam.unproject({{cam.cx + 3e-6, cam.cy}})[0];
    EXPECT_NEAR(near_centre.x, 3e-6 / cam.fx, 1e-12);
  }
  // The corners are about 70 degrees off the axis.
  const CameraModel& cam = calib.camera(0);
  const cv::Point2d corner = cam.unproject({{0, 0}})[0];
  EXPECT_GT(std::atan(std::hypot(corner.x, corner.y)), 65 * CV_PI / 180);
}

TEST(CameraModelProjection, UnreachablePixelsAreNaN) {
  // With k1 = -0.3 alone the distorted radius peaks at 0.70 (626 px at f = 890).
  CameraModel radtan = strongRadtan();
  radtan.distortion = cv::Vec4d(-0.3, 0, 0, 0);
  std::vector<cv::Point2d> rays =
      radtan.unproject({{radtan.cx + 700, radtan.cy}, {radtan.cx + 500, radtan.cy}});
  EXPECT_TRUE(std::isnan(rays[0].x) && std::isnan(rays[0].y)) << rays[0];
  EXPECT_TRUE(std::isfinite(rays[1].x) && std::isfinite(rays[1].y)) << rays[1];
  // Undistorted equidistant: the pixel radius is the angle off the axis; 2 rad is behind.
  CameraModel fisheye;
  fisheye.fx = fisheye.fy = 300;
  fisheye.cx = fisheye.cy = 400;
  fisheye.distortion_model = DistortionModel::kEquidistant;
  rays = fisheye.unproject({{400 + 2.0 * 300, 400}, {400 + 1.4 * 300, 400}});
  EXPECT_TRUE(std::isnan(rays[0].x) && std::isnan(rays[0].y)) << rays[0];
  EXPECT_NEAR(rays[1].x, std::tan(1.4), 1e-9);
  EXPECT_NEAR(rays[1].y, 0, 1e-12);
}

TEST(CameraModelProjection, NormalizedRayMapAgreesWithUnproject) {
  for (const char* name : {"radtan5.yaml", "equidistant2.yaml"}) {
    SCOPED_TRACE(name);
    const CameraModel cam = Calibration::loadKalibr(kData / name).camera(0);
    const cv::Mat map = cam.normalizedRayMap();
    ASSERT_EQ(map.type(), CV_64FC2);
    ASSERT_EQ(map.size(), cam.resolution);
    const int w = cam.resolution.width, h = cam.resolution.height;
    const std::vector<cv::Point2d> pixels = {
        {0, 0}, {w - 1.0, 0}, {0, h - 1.0}, {w - 1.0, h - 1.0}, {w - 20.0, 10}, {123, 321}};
    const std::vector<cv::Point2d> rays = cam.unproject(pixels);
    for (size_t i = 0; i < pixels.size(); ++i) {
      const cv::Vec2d m = map.at<cv::Vec2d>(static_cast<int>(pixels[i].y),   // row = v
                                            static_cast<int>(pixels[i].x));  // column = u
      EXPECT_NEAR(m[0], rays[i].x, 1e-15) << pixels[i];
      EXPECT_NEAR(m[1], rays[i].y, 1e-15) << pixels[i];
    }
    EXPECT_TRUE(cv::checkRange(map)) << "every pixel has a ray";
  }
}

/// Checks the undistortion maps at a grid of undistorted pixels against project().
void checkUndistortMaps(const CameraModel& cam, double scale) {
  const cv::Matx33d K(cam.fx * scale, 0, cam.cx, 0, cam.fy * scale, cam.cy, 0, 0, 1);
  const cv::Size size = cam.resolution;
  cv::Mat map_x, map_y;
  cam.undistortMaps(K, size, map_x, map_y);
  ASSERT_EQ(map_x.type(), CV_32FC1);
  ASSERT_EQ(map_y.type(), CV_32FC1);
  ASSERT_EQ(map_x.size(), size);
  ASSERT_EQ(map_y.size(), size);
  double moved = 0;
  for (const cv::Point2d& q : pixelGrid(size, 31)) {
    const cv::Point3d ray((q.x - K(0, 2)) / K(0, 0), (q.y - K(1, 2)) / K(1, 1), 1);
    const cv::Point2d d = cam.project({ray})[0];
    const int u = static_cast<int>(q.x), v = static_cast<int>(q.y);
    EXPECT_NEAR(map_x.at<float>(v, u), d.x, 1e-3) << q;
    EXPECT_NEAR(map_y.at<float>(v, u), d.y, 1e-3) << q;
    moved = std::max(moved, cv::norm(d - q));
  }
  EXPECT_GT(moved, 5.0) << "the distortion is too weak for this test to mean anything";
}

TEST(UndistortMaps, MapsPointAtProjectedPixels) {
  checkUndistortMaps(Calibration::loadKalibr(kData / "radtan5.yaml").camera(1), 1.0);
  checkUndistortMaps(strongRadtan(), 0.8);
  checkUndistortMaps(Calibration::loadKalibr(kData / "equidistant2.yaml").camera(1), 0.5);
}

/// Centroid of a single-channel float image.
cv::Point2d centroid(const cv::Mat& img) {
  const cv::Moments m = cv::moments(img);
  return {m.m10 / m.m00, m.m01 / m.m00};
}

TEST(UndistortMaps, RemapMovesABlobToItsPinholePosition) {
  for (const char* name : {"radtan5.yaml", "equidistant2.yaml"}) {
    SCOPED_TRACE(name);
    const CameraModel cam = Calibration::loadKalibr(kData / name).camera(0);
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    // A point near the top-left corner of the pinhole image, where the lenses bend most.
    const cv::Point2d q(60.25, 45.75);
    const cv::Point3d ray((q.x - cam.cx) / cam.fx, (q.y - cam.cy) / cam.fy, 1);
    const cv::Point2d d = cam.project({ray})[0];
    ASSERT_GT(cv::norm(d - q), 5.0);
    cv::Mat distorted(cam.resolution, CV_32FC1);
    for (int v = 0; v < distorted.rows; ++v)
      for (int u = 0; u < distorted.cols; ++u)
        distorted.at<float>(v, u) = static_cast<float>(
            std::exp(-((u - d.x) * (u - d.x) + (v - d.y) * (v - d.y)) / (2 * 1.5 * 1.5)));
    cv::Mat map_x, map_y, undistorted;
    cam.undistortMaps(K, cam.resolution, map_x, map_y);
    cv::remap(distorted, undistorted, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    const cv::Point2d c = centroid(undistorted);
    EXPECT_LT(cv::norm(c - q), 0.1) << "blob at " << c << ", pinhole says " << q;
  }
}

// ---------------------------------------------------------------------------------------------
// Bad files

// A good two-camera rig; each bad case edits one thing.
const std::string kGood = R"(cam0:
  camera_model: pinhole
  intrinsics: [890.0, 891.0, 359.5, 269.5]
  distortion_model: radtan
  distortion_coeffs: [-0.1, 0.05, 0.001, -0.002]
  resolution: [720, 540]
  rostopic: /cam0/image_raw
  cam_overlaps: [1]
cam1:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.165]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  intrinsics: [892.0, 893.0, 360.5, 270.5]
  distortion_model: radtan
  distortion_coeffs: [-0.11, 0.06, 0.0011, -0.0021]
  resolution: [720, 540]
  cam_overlaps: [0]
)";

const std::string kTransform1 = R"(  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.165]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
)";

/// kGood with the one occurrence of `from` replaced by `to`.
std::string edit(const std::string& from, const std::string& to, std::string text = kGood) {
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "'" << from << "' is not in the text";
  EXPECT_EQ(text.find(from, pos + 1), std::string::npos) << "'" << from << "' is there twice";
  if (pos == std::string::npos) return text;
  return text.replace(pos, from.size(), to);
}

/// True when parsing `yaml` throws a CalibrationError that reads "bad.yaml: KEY: ..." and
/// contains `reason`.
::testing::AssertionResult rejected(const std::string& yaml, const std::string& key,
                                    const std::string& reason) {
  std::string message;
  try {
    Calibration::parseKalibr(yaml, "bad.yaml");
    return ::testing::AssertionFailure() << "accepted:\n" << yaml;
  } catch (const CalibrationError& e) {
    message = e.what();
  }
  const std::string prefix = "bad.yaml: " + key + ": ";
  if (message.rfind(prefix, 0) != 0 || message.find(reason) == std::string::npos) {
    return ::testing::AssertionFailure() << "message '" << message << "' should start with '"
                                         << prefix << "' and contain '" << reason << "'";
  }
  return ::testing::AssertionSuccess() << message;
}

TEST(KalibrBad, TheGoodFixtureParses) {
  const Calibration calib = Calibration::parseKalibr(kGood, "good.yaml");
  ASSERT_EQ(calib.size(), 2);
  EXPECT_EQ(calib.camera(1).fx, 892.0);
  EXPECT_EQ(calib.transform(1, 0).translation().x(), -0.165);
}

std::string loadError(const fs::path& file) {
  try {
    Calibration::loadKalibr(file);
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(KalibrBad, MissingFile) {
  const fs::path file = kData / "does_not_exist.yaml";
  const std::string message = loadError(file);
  EXPECT_EQ(message, file.string() + ": cannot open the file");
}

TEST(KalibrBad, DirectoryInsteadOfFile) {
  const std::string message = loadError(kData);
  EXPECT_EQ(message, kData.string() + ": cannot read the file: is a directory");
}

TEST(KalibrBad, UnreadableFile) {
  const fs::path file = tempPath("unreadable.yaml");
  std::ofstream(file) << kGood;
  ASSERT_EQ(chmod(file.c_str(), 0), 0);
  const bool readable = static_cast<bool>(std::ifstream(file));
  const std::string message = loadError(file);
  fs::remove(file);
  if (readable) GTEST_SKIP() << "running with the right to read any file (root?)";
  EXPECT_EQ(message, file.string() + ": cannot open the file");
}

TEST(KalibrBad, NotYamlFile) {
  const fs::path file = kData / "not_yaml.yaml";
  const std::string message = loadError(file);
  EXPECT_EQ(message.rfind(file.string() + ": line ", 0), 0u) << message;
  EXPECT_NE(message.find("not valid YAML"), std::string::npos) << message;
}

TEST(KalibrBad, NotYamlText) {
  const std::string message = [] {
    try {
      Calibration::parseKalibr("cam0: [1, 2\ncam1: {", "bad.yaml");
    } catch (const CalibrationError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  }();
  EXPECT_EQ(message.rfind("bad.yaml: line ", 0), 0u) << message;
  EXPECT_NE(message.find("not valid YAML"), std::string::npos) << message;
}

std::string parseError(const std::string& yaml) {
  try {
    Calibration::parseKalibr(yaml, "bad.yaml");
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(KalibrBad, NoCameras) {
  for (const char* text : {"", "# only a comment\n", "{}", "~"}) {
    EXPECT_EQ(parseError(text), "bad.yaml: no cameras (expected keys cam0, cam1, ...)") << text;
  }
  EXPECT_EQ(parseError("- cam0\n- cam1\n"),
            "bad.yaml: the document must be a mapping of keys cam0, cam1, ...");
}

TEST(KalibrBad, GapInCameraNumbers) {
  EXPECT_TRUE(rejected(edit("cam1:", "cam2:"), "cam1", "missing"));
  EXPECT_TRUE(rejected(edit("cam0:", "cam3:"), "cam0", "missing"));
}

TEST(KalibrBad, UnknownTopLevelKey) {
  EXPECT_TRUE(
      rejected(kGood + "calibration_date: 2024-05-01\n", "calibration_date", "unknown key"));
  EXPECT_TRUE(rejected(edit("cam1:", "cam01:"), "cam01", "unknown key"));
  EXPECT_TRUE(rejected(edit("cam1:", "cam_1:"), "cam_1", "unknown key"));
}

TEST(KalibrBad, CameraIsNotAMapping) {
  EXPECT_TRUE(rejected("cam0: [890, 890, 360, 270]\n", "cam0", "expected a mapping"));
}

TEST(KalibrBad, DuplicateKeys) {
  EXPECT_TRUE(rejected(kGood + "cam1:\n  camera_model: pinhole\n", "cam1", "duplicate key"));
  EXPECT_TRUE(rejected(
      edit("  cam_overlaps: [0]\n", "  cam_overlaps: [0]\n  intrinsics: [1.0, 1.0, 1.0, 1.0]\n"),
      "cam1.intrinsics", "duplicate key"));
}

TEST(KalibrBad, MissingRequiredKeys) {
  // {key, text that has cam1's line of it, the same text without the line}
  const std::vector<std::array<std::string, 3>> cases = {
      {"camera_model", "  camera_model: pinhole\n  intrinsics: [892.0", "  intrinsics: [892.0"},
      {"intrinsics", "  intrinsics: [892.0, 893.0, 360.5, 270.5]\n", ""},
      {"distortion_model", "  distortion_model: radtan\n  distortion_coeffs: [-0.11",
       "  distortion_coeffs: [-0.11"},
      {"distortion_coeffs", "  distortion_coeffs: [-0.11, 0.06, 0.0011, -0.0021]\n", ""},
      {"resolution", "  resolution: [720, 540]\n  cam_overlaps: [0]", "  cam_overlaps: [0]"},
      {"T_cn_cnm1", kTransform1, ""}};
  for (const auto& [key, line, without] : cases) {
    EXPECT_TRUE(rejected(edit(line, without), "cam1." + key, "missing (required)"));
  }
}

TEST(KalibrBad, WrongListSizes) {
  EXPECT_EQ(parseError(edit("[892.0, 893.0, 360.5, 270.5]", "[892.0, 893.0, 360.5]")),
            "bad.yaml: cam1.intrinsics: expected 4 numbers, got 3");
  EXPECT_TRUE(rejected(edit("[892.0, 893.0, 360.5, 270.5]", "892.0"), "cam1.intrinsics",
                       "expected a list of 4 numbers"));
  EXPECT_TRUE(rejected(edit("[-0.11, 0.06, 0.0011, -0.0021]", "[-0.11, 0.06, 0.0011, -0.0021, 0]"),
                       "cam1.distortion_coeffs", "expected 4 numbers, got 5"));
  EXPECT_TRUE(
      rejected(edit("[720, 540]\n  cam_overlaps: [0]", "[720, 540, 3]\n  cam_overlaps: [0]"),
               "cam1.resolution", "expected 2 integers, got 3"));
}

TEST(KalibrBad, TransformNot4x4) {
  EXPECT_TRUE(
      rejected(edit("  - [0.0, 0.0, 0.0, 1.0]\n", ""), "cam1.T_cn_cnm1", "expected a 4x4 matrix"));
  EXPECT_TRUE(rejected(
      edit("  - [0.0, 0.0, 0.0, 1.0]\n", "  - [0.0, 0.0, 0.0, 1.0]\n  - [0.0, 0.0, 0.0, 1.0]\n"),
      "cam1.T_cn_cnm1", "got 5 rows"));
  EXPECT_TRUE(rejected(edit("[0.0, 1.0, 0.0, 0.0]", "[0.0, 1.0, 0.0]"), "cam1.T_cn_cnm1[1]",
                       "expected 4 numbers, got 3"));
  EXPECT_TRUE(rejected(edit(kTransform1, "  T_cn_cnm1: [1, 0, 0, 0]\n"), "cam1.T_cn_cnm1",
                       "expected a 4x4 matrix"));
}

TEST(KalibrBad, NonFiniteNumbers) {
  EXPECT_EQ(parseError(edit("893.0, 360.5", "893.0, .nan")),
            "bad.yaml: cam1.intrinsics[2]: must be a finite number, got '.nan'");
  EXPECT_TRUE(rejected(edit("0.06, 0.0011", "0.06, .inf"), "cam1.distortion_coeffs[2]",
                       "must be a finite number"));
  EXPECT_TRUE(rejected(edit("[0.0, 0.0, 1.0, 0.0]", "[0.0, 0.0, 1.0, -.inf]"),
                       "cam1.T_cn_cnm1[2][3]", "must be a finite number"));
  EXPECT_TRUE(
      rejected(edit("[892.0,", "[1e999,"), "cam1.intrinsics[0]", "must be a finite number"));
  EXPECT_TRUE(rejected(edit("[892.0,", "[nan,"), "cam1.intrinsics[0]", "must be a finite number"));
}

TEST(KalibrBad, NonNumericValues) {
  EXPECT_TRUE(
      rejected(edit("[892.0,", "[abc,"), "cam1.intrinsics[0]", "expected a number, got 'abc'"));
  EXPECT_TRUE(rejected(edit("[892.0,", "[[892.0],"), "cam1.intrinsics[0]", "expected a number"));
  EXPECT_TRUE(rejected(edit("[1.0, 0.0, 0.0, -0.165]", "[1.0, 0.0, zero, -0.165]"),
                       "cam1.T_cn_cnm1[0][2]", "expected a number, got 'zero'"));
  EXPECT_TRUE(rejected(edit("[720, 540]\n  cam_overlaps: [0]", "[720.5, 540]\n  cam_overlaps: [0]"),
                       "cam1.resolution[0]", "expected an integer, got '720.5'"));
  EXPECT_TRUE(rejected(edit("[0]\n", "[zero]\n"), "cam1.cam_overlaps[0]", "expected an integer"));
  EXPECT_TRUE(rejected(edit("/cam0/image_raw", "[a, b]"), "cam0.rostopic", "expected a string"));
}

TEST(KalibrBad, NonPositiveFocalLength) {
  EXPECT_TRUE(rejected(edit("[892.0, 893.0", "[0.0, 893.0"), "cam1.intrinsics",
                       "focal lengths must be positive"));
  EXPECT_TRUE(rejected(edit("[892.0, 893.0", "[892.0, -893.0"), "cam1.intrinsics",
                       "focal lengths must be positive"));
}

TEST(KalibrBad, NonPositiveResolution) {
  EXPECT_TRUE(rejected(edit("[720, 540]\n  cam_overlaps: [0]", "[0, 540]\n  cam_overlaps: [0]"),
                       "cam1.resolution", "must be positive"));
  EXPECT_TRUE(rejected(edit("[720, 540]\n  cam_overlaps: [0]", "[720, -540]\n  cam_overlaps: [0]"),
                       "cam1.resolution", "must be positive"));
}

TEST(KalibrBad, PrincipalPointOutsideTheImageIsAllowed) {
  const Calibration calib =
      Calibration::parseKalibr(edit("360.5, 270.5", "-2000.0, 5000.0"), "odd.yaml");
  EXPECT_EQ(calib.camera(1).cx, -2000.0);
  EXPECT_EQ(calib.camera(1).cy, 5000.0);
}

TEST(KalibrBad, NonRigidTransform) {
  EXPECT_TRUE(rejected(edit("[1.0, 0.0, 0.0, -0.165]", "[1.01, 0.0, 0.0, -0.165]"),
                       "cam1.T_cn_cnm1", "not orthonormal"));
  EXPECT_TRUE(rejected(edit("[0.0, 1.0, 0.0, 0.0]", "[0.0001, 1.0, 0.0, 0.0]"), "cam1.T_cn_cnm1",
                       "not orthonormal"));
  EXPECT_TRUE(rejected(edit("[0.0, 0.0, 1.0, 0.0]", "[0.0, 0.0, -1.0, 0.0]"), "cam1.T_cn_cnm1",
                       "determinant"));
  EXPECT_TRUE(rejected(edit("[0.0, 0.0, 0.0, 1.0]", "[0.0, 0.0, 0.0, 2.0]"), "cam1.T_cn_cnm1[3]",
                       "last row must be [0, 0, 0, 1], got [0.0, 0.0, 0.0, 2.0]"));
  EXPECT_TRUE(rejected(edit("[0.0, 0.0, 0.0, 1.0]", "[0.1, 0.0, 0.0, 1.0]"), "cam1.T_cn_cnm1[3]",
                       "last row"));
  // Within the tolerance (rotations written with 7 digits) is fine.
  EXPECT_NO_THROW(Calibration::parseKalibr(
      edit("[0.0, 1.0, 0.0, 0.0]", "[0.000001, 1.0, 0.0, 0.0]"), "rounded.yaml"));
}

TEST(KalibrBad, TransformOnCam0) {
  EXPECT_TRUE(
      rejected(edit("cam0:\n", "cam0:\n" + kTransform1), "cam0.T_cn_cnm1", "not allowed for cam0"));
}

TEST(KalibrBad, UnknownCameraModel) {
  EXPECT_EQ(parseError(edit("  camera_model: pinhole\n  intrinsics: [892.0",
                            "  camera_model: omni\n  intrinsics: [892.0")),
            "bad.yaml: cam1.camera_model: unsupported camera model 'omni' (supported: pinhole)");
}

TEST(KalibrBad, UnknownDistortionModel) {
  const std::string fov =
      edit("radtan\n  distortion_coeffs: [-0.11", "fov\n  distortion_coeffs: [-0.11");
  EXPECT_TRUE(rejected(fov, "cam1.distortion_model", "unsupported distortion model 'fov'"));
  EXPECT_TRUE(rejected(fov, "cam1.distortion_model", "radtan, equidistant"));
}

TEST(KalibrBad, DistortionModelNoneIsRadtanWithoutDistortion) {
  const std::string none = edit("radtan\n  distortion_coeffs: [-0.11, 0.06, 0.0011, -0.0021]",
                                "none\n  distortion_coeffs: []");
  const Calibration calib = Calibration::parseKalibr(none, "none.yaml");
  EXPECT_EQ(calib.camera(1).distortion_model, DistortionModel::kRadTan);
  EXPECT_EQ(calib.camera(1).distortion, cv::Vec4d(0, 0, 0, 0));
  EXPECT_NO_THROW(Calibration::parseKalibr(edit("  distortion_coeffs: []\n", "", none), "a.yaml"));
  EXPECT_TRUE(
      rejected(edit("[]", "[0.1]", none), "cam1.distortion_coeffs", "must be empty or zeros"));
}

TEST(KalibrBad, UnknownCameraKey) {
  EXPECT_TRUE(rejected(edit("  intrinsics: [892.0", "  intrinsic: [892.0"), "cam1.intrinsic",
                       "unknown key"));
  EXPECT_TRUE(rejected(edit("  cam_overlaps: [0]\n", "  cam_overlaps: [0]\n  focal: 5\n"),
                       "cam1.focal", "unknown key (known: "));
}

TEST(KalibrBad, ImuKeysAreAccepted) {
  const std::string T_cam_imu = "  T_cam_imu:\n" + kTransform1.substr(kTransform1.find('\n') + 1);
  const std::string imu = edit("  cam_overlaps: [0]\n", "  cam_overlaps: [0]\n" + T_cam_imu +
                                                            "  timeshift_cam_imu: 0.002\n");
  const Calibration calib = Calibration::parseKalibr(imu, "imu.yaml");
  EXPECT_EQ(calib.size(), 2);
  EXPECT_EQ(calib.transform(1, 0).translation().x(), -0.165);  // T_cam_imu is not taken for it
}

TEST(KalibrBad, OverlapsNameExistingOtherCameras) {
  EXPECT_TRUE(rejected(edit("  cam_overlaps: [0]\n", "  cam_overlaps: [0, 5]\n"),
                       "cam1.cam_overlaps[1]", "camera 5 does not exist"));
  EXPECT_TRUE(rejected(edit("  cam_overlaps: [0]\n", "  cam_overlaps: [1]\n"),
                       "cam1.cam_overlaps[0]", "lists the camera itself"));
}

}  // namespace
}  // namespace lfslam
